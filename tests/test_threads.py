"""threads=auto: a job's share of the cores, never more (one thread per job when jobs >= cores)."""

import pytest

from dabi_exp.util.threads import job_threads, joblib_jobs


@pytest.mark.parametrize("jobs,cores,want", [
    (None, 2, 2), (1, 2, 2), (2, 2, 1), (3, 2, 1), (8, 2, 1),
    (2, 8, 4), (3, 8, 2), (8, 8, 1), (16, 8, 1), (None, 1, 1), (3, 16, 5),
])
def test_auto_shares_cores_and_never_oversubscribes(jobs, cores, want):
    n = job_threads("auto", jobs, cores=cores)
    assert n == want
    assert n * (jobs or 1) <= max(cores, jobs or 1)  # never more threads than cores overall


def test_explicit_threads_and_bad_values():
    assert job_threads(3, 8, cores=2) == 3  # an explicit count is taken as given
    for bad in (0, -1, "two", 1.5):
        with pytest.raises(ValueError, match="threads must be"):
            job_threads(bad, None, cores=2)


def test_joblib_negative_n_jobs():
    assert joblib_jobs(-1, cores=4) == 4
    assert joblib_jobs(-2, cores=4) == 3
    assert joblib_jobs(-8, cores=4) == 1
    assert joblib_jobs(3, cores=4) == 3
