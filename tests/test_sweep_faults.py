"""A sweep survives a killed job, writes its tables anyway, and a rerun skips what finished.

Real subprocess sweeps (table2_smoke) on the local joblib launcher; slow.
"""

import json
import os
import textwrap

import pytest

from test_e2e_sweep import read_csv, run_sweep  # noqa: F401 (fixtures below)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


def _killer_augmenter(tmp_path):
    pkg = tmp_path / "userpkg"
    pkg.mkdir()
    (pkg / "killer.py").write_text(textwrap.dedent('''
        import os, signal
        from dabi_exp.augment import Dabi

        class Killer(Dabi):
            """Dies as the OOM killer would take it: SIGKILL, no exception, no cleanup."""
            def plans(self, robot_t, frame_t):
                os.kill(os.getpid(), signal.SIGKILL)
    '''))
    conf = tmp_path / "user_conf" / "augment"
    conf.mkdir(parents=True)
    (conf / "killer.yaml").write_text("_target_: killer.Killer\n")
    return [f"hydra.searchpath=[file://{tmp_path / 'user_conf'}]"], \
        {"PYTHONPATH": f"{pkg}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}


def test_a_killed_job_fails_alone_tables_are_written_and_a_rerun_skips_the_finished(tmp_path, cache_dir):
    overrides, env = _killer_augmenter(tmp_path)
    sweep = tmp_path / "sweep"
    args = (*overrides, "augment=dabi,killer", "eval.objects=[foam_ball]", "hydra.launcher.n_jobs=2", "threads=1")
    proc = run_sweep(sweep, cache_dir, *args, env_extra=env, check=False)
    assert proc.returncode != 0  # the sweep reports the failed job ...
    dabi = next(p for p in sweep.iterdir() if p.name.startswith("dabi_"))
    killer = next(p for p in sweep.iterdir() if p.name.startswith("killer_"))
    assert (dabi / "eval" / "results.json").is_file()  # ... the healthy one finished
    rows = read_csv(sweep / "table2.csv")  # and the table was written
    assert {r["method"] for r in rows} == {"dabi"}
    # naming the killed job (relative to the sweep dir the table sits in) and how it failed
    assert f"- {killer.name} " in (sweep / "table2.md").read_text()
    assert "the job failed: job process" in (sweep / "table2.md").read_text()
    assert "was killed by SIGKILL" in (killer / "train.log").read_text()
    assert "TerminatedWorkerError" not in proc.stdout + proc.stderr
    first = json.loads((dabi / "eval" / "results.json").read_text())

    proc = run_sweep(sweep, cache_dir, *args, env_extra=env, check=False)  # the same command again
    assert "already holds eval/results.json for this config: skipping" in (dabi / "train.log").read_text()
    assert json.loads((dabi / "eval" / "results.json").read_text()) == first


def test_a_job_exception_lands_in_its_own_log(tmp_path, cache_dir):
    sweep = tmp_path / "sweep"
    proc = run_sweep(sweep, cache_dir, "augment=dabi,forward", "eval.objects=[foam_ball]",
                     "window.copies=0", check=False)
    assert proc.returncode != 0
    for job in sweep.iterdir():
        if job.is_dir() and not job.name.startswith("."):
            assert "window.copies must be >= 1" in (job / "train.log").read_text(), job
