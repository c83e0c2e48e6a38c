"""The sweep on a real Slurm scheduler (slurmctld + slurmd, `scripts/local_slurm.sh up`), through
`hydra/launcher=slurm_cpu`: a 2-seed sweep, a requeued job and a timed-out job that resume
bit-exactly, a cancelled job named in the table and finished by a rerun.

Needs a running cluster whose node takes jobs (`.ci/run` starts one); without it every test here
is skipped, saying so. Minutes each, so marked `slow`.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dabi_exp.formats.results import without_wall_clock

REPO = Path(__file__).resolve().parents[1]


def _cluster_state() -> str:
    """Why no test here can run ('' when the local cluster takes jobs)."""
    if shutil.which("sinfo") is None or shutil.which("sbatch") is None:
        return "no Slurm client (sinfo/sbatch) on PATH; `scripts/local_slurm.sh up` installs and starts one"
    try:
        out = subprocess.run(["sinfo", "-h", "-o", "%T"], check=False, capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.SubprocessError) as e:
        return f"sinfo did not answer ({e}); start the cluster with `scripts/local_slurm.sh up`"
    states = set(out.stdout.split())
    if out.returncode != 0 or not states & {"idle", "mixed", "allocated"}:
        why = out.stderr.strip() or f"node state(s): {sorted(states) or 'none'}"
        return f"no Slurm node takes jobs ({why}); start the cluster with `scripts/local_slurm.sh up`"
    return ""


_WHY_SKIP = _cluster_state()
pytestmark = [pytest.mark.slow, pytest.mark.skipif(bool(_WHY_SKIP), reason=_WHY_SKIP)]

# one job at a time, one CPU and one thread each: results do not depend on what else runs
LAUNCHER = ["hydra/launcher=slurm_cpu", "threads=1", "hydra.launcher.cpus_per_task=1",
            "hydra.launcher.mem_gb=1", "hydra.launcher.array_parallelism=1"]
# a training of a few minutes on an idle core, so that a requeue or a time limit lands inside it
# (DABI_SLURM_TEST_STEPS: fewer on a loaded machine, where every step takes longer)
STEPS = int(os.environ.get("DABI_SLURM_TEST_STEPS", "3000"))
LONG = ["augment=dabi", "seed=0", f"trainer.max_steps={STEPS}", "eval.objects=[foam_ball]"]
SUBMITTED = re.compile(r"Submitted (\d+) Slurm job\(s\): (.+)")


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    cache = tmp_path_factory.mktemp("cache")  # the demos are recorded once for the module
    return {**os.environ, "DABI_CACHE": str(cache), "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def sweep_cmd(sweep: Path, *overrides: str, timeout_min: int = 30) -> list[str]:
    return [sys.executable, "-m", "dabi_exp.train", "-m", "experiment=table2_smoke", *LAUNCHER,
            f"hydra.launcher.timeout_min={timeout_min}", f"hydra.sweep.dir={sweep}", *overrides]


def start(cmd: list[str], env: dict, log: Path) -> subprocess.Popen:
    return subprocess.Popen(cmd, cwd=REPO, env=env, stdout=log.open("w"), stderr=subprocess.STDOUT)


def finish(proc: subprocess.Popen, log: Path, timeout: float = 1200) -> str:
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        pytest.fail(f"the sweep did not end within {timeout:.0f} s:\n{log.read_text()[-4000:]}")
    return log.read_text()


def submitted(text: str) -> list[str]:
    """The Slurm job ids the sweep's driver says it submitted (every submission, in order)."""
    return [i.strip() for m in SUBMITTED.finditer(text) for i in m.group(2).split(",")]


def wait_for(what, timeout: float = 900, every: float = 0.5):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        got = what()
        if got:
            return got
        time.sleep(every)
    pytest.fail(f"timed out after {timeout:.0f} s waiting for {what.__doc__ or what}")


def metrics_rows(run: Path) -> int:
    try:
        return max(0, len((run / "metrics.csv").read_text().splitlines()) - 1)
    except OSError:
        return 0


def read_csv(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


def results_of(run: Path):
    """The job's results.json, wall-clock fields aside and its own dir written as RUN."""
    text = (run / "eval" / "results.json").read_text().replace(str(run), "RUN")
    return without_wall_clock(json.loads(text))


def job_log(sweep: Path, job_id: str) -> str:
    return (sweep / ".submitit" / job_id / f"{job_id}_0_log.out").read_text()


def job_state(job_id: str) -> str:
    out = subprocess.run(["scontrol", "show", "job", "-o", job_id], check=False, capture_output=True,
                         text=True)
    m = re.search(r"JobState=(\S+)", out.stdout)
    return m.group(1) if m else ""


@pytest.fixture(scope="module")
def reference(tmp_path_factory, env):
    """The long job, never interrupted: what a requeued or timed-out one must end with."""
    sweep = tmp_path_factory.mktemp("reference")
    log = sweep.parent / "reference.log"
    text = finish(start(sweep_cmd(sweep, *LONG), env, log), log)
    assert "Job completed successfully" in job_log(sweep, submitted(text)[0]), text[-3000:]
    return sweep / "dabi_s0_0"


def test_a_two_seed_sweep_completes_through_submitit(tmp_path, env):
    sweep = tmp_path / "sweep"
    log = tmp_path / "sweep.log"
    text = finish(start(sweep_cmd(sweep, "augment=dabi,replay", "seed=0,1", "eval.objects=[foam_ball]"),
                        env, log), log)
    assert "Traceback" not in text, text[-4000:]
    ids = submitted(text)
    assert len(ids) == 4, text[-3000:]
    for job_id in ids:  # submitit's own log of each Slurm job names it and its end
        out = job_log(sweep, job_id)
        assert f"job_id={job_id}" in out and "Job completed successfully" in out, out[-2000:]
        assert job_state(job_id) == "COMPLETED"
    rows = read_csv(sweep / "table2.csv")
    assert sorted((r["method"], r["object"]) for r in rows) == [("dabi", "foam_ball"), ("replay", "foam_ball")]
    summary = {r["method"]: r for r in read_csv(sweep / "summary.csv")}
    assert {m: (r["seeds"], r["trials"]) for m, r in summary.items()} == {"dabi": ("2", "2"), "replay": ("2", "2")}
    # a rerun of the same command finds every job finished and submits nothing
    again = subprocess.run(sweep_cmd(sweep, "augment=dabi,replay", "seed=0,1", "eval.objects=[foam_ball]"),
                           check=False, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert not submitted(again.stdout + again.stderr)
    assert (again.stdout + again.stderr).count("finished already") == 4


def test_a_requeued_job_resumes_from_its_checkpoint_and_ends_bit_exact(tmp_path, env, reference):
    sweep = tmp_path / "sweep"
    log = tmp_path / "sweep.log"
    proc = start(sweep_cmd(sweep, *LONG), env, log)
    job_id = wait_for(lambda: submitted(log.read_text()), timeout=120)[0]
    run = sweep / "dabi_s0_0"
    total = metrics_rows(reference)

    def mid_training():
        """training under way, far from its end"""
        return metrics_rows(run) >= 3

    wait_for(mid_training)
    assert metrics_rows(run) < total - 5, "the job trained too fast for a requeue to land mid-training"
    subprocess.run(["scontrol", "requeue", job_id], check=True, capture_output=True, timeout=60)
    text = finish(proc, log)
    assert "Traceback" not in text, text[-4000:]
    out = job_log(sweep, job_id)
    assert "was requeued; the requeued job resumes from the checkpoint" in out, out[-3000:]
    train_log = (run / "train.log").read_text()
    assert "Resume: epoch" in train_log, train_log[-3000:]  # started again from last.ckpt, not step 0
    assert job_state(job_id) == "COMPLETED"
    assert (run / "metrics.csv").read_bytes() == (reference / "metrics.csv").read_bytes()
    assert results_of(run) == results_of(reference)
    assert (sweep / "table2.csv").is_file()


def job_field(job_id: str, name: str) -> str:
    out = subprocess.run(["scontrol", "show", "job", "-o", job_id], check=False, capture_output=True,
                         text=True)
    m = re.search(rf"(?:^|\s){name}=(\S+)", out.stdout)
    return m.group(1) if m else ""


def minutes(slurm_time: str) -> int:
    """Whole minutes, rounded up, of a Slurm duration ``[D-]HH:MM:SS``."""
    days, _, hms = slurm_time.rpartition("-")
    h, m, sec = (int(x) for x in hms.split(":"))
    return int(days or 0) * 1440 + h * 60 + m + (sec > 0)


def test_a_job_past_its_time_limit_is_requeued_and_ends_bit_exact(tmp_path, env, reference):
    # Slurm signals a job signal_delay_s before its time limit. Where that lands depends on how
    # fast the job starts, so the test moves the limit itself (as an admin can): once training is
    # under way, the limit becomes 2-3 minutes away, and with signal_delay_s=150 the signal comes
    # within about a minute, inside the training, leaving the job over two minutes to checkpoint
    # and requeue itself (on a loaded machine that took two). Once signalled, the job gets its
    # long limit back, so that neither this run nor the requeued one is cut.
    sweep = tmp_path / "sweep"
    log = tmp_path / "sweep.log"
    proc = start(sweep_cmd(sweep, *LONG, "hydra.launcher.signal_delay_s=150", timeout_min=30), env, log)
    job_id = wait_for(lambda: submitted(log.read_text()), timeout=120)[0]
    run = sweep / "dabi_s0_0"
    wait_for(lambda: metrics_rows(run) >= 2)
    limit = minutes(job_field(job_id, "RunTime")) + 2
    subprocess.run(["scontrol", "update", f"jobid={job_id}", f"TimeLimit={limit}"], check=True, timeout=60)

    def signalled():
        """the time-limit signal (SIGUSR2) in the job's log"""
        return "preempted by SIGUSR2" in (run / "train.log").read_text()

    wait_for(signalled, timeout=300)
    stopped_at = metrics_rows(run)
    subprocess.run(["scontrol", "update", f"jobid={job_id}", "TimeLimit=30"], check=True, timeout=60)
    text = finish(proc, log)
    assert "Traceback" not in text, text[-4000:]
    out = job_log(sweep, job_id)
    assert "Caught signal SIGUSR2" in out and "Exiting gracefully after preemption/timeout" in out, out[-3000:]
    assert 0 < stopped_at < metrics_rows(reference), "the signal did not land inside the training"
    train_log = (run / "train.log").read_text()
    assert "Resume: epoch" in train_log, train_log[-3000:]
    assert job_state(job_id) == "COMPLETED"
    assert (run / "metrics.csv").read_bytes() == (reference / "metrics.csv").read_bytes()
    assert results_of(run) == results_of(reference)


def test_a_cancelled_job_is_named_and_a_rerun_submits_only_it(tmp_path, env):
    sweep = tmp_path / "sweep"
    log = tmp_path / "sweep.log"
    args = ["augment=dabi", "seed=0,1", "trainer.max_steps=600", "eval.objects=[foam_ball]"]
    proc = start(sweep_cmd(sweep, *args), env, log)
    first, second = wait_for(lambda: submitted(log.read_text()), timeout=120)
    wait_for(lambda: metrics_rows(sweep / "dabi_s0_0") >= 2)
    subprocess.run(["scancel", first], check=True, timeout=60)
    text = finish(proc, log)
    assert proc.returncode != 0  # a failed job fails the sweep, as with the local launcher
    assert job_state(first) == "CANCELLED" and job_state(second) == "COMPLETED"
    table = (sweep / "table2.md").read_text()
    assert "dabi_s0_0" in table and f"Slurm job {first}" in table, table
    assert [(r["method"], r["trials"]) for r in read_csv(sweep / "table2.csv")] == [("dabi", "1")]
    # the rerun: seed 1 is finished and not submitted; seed 0 is, and resumes
    log2 = tmp_path / "rerun.log"
    text = finish(start(sweep_cmd(sweep, *args), env, log2), log2)
    assert "Traceback" not in text, text[-4000:]
    assert len(submitted(text)) == 1 and "finished already" in text, text[-3000:]
    assert "Resume: epoch" in (sweep / "dabi_s0_0" / "train.log").read_text()
    summary = {r["method"]: r for r in read_csv(sweep / "summary.csv")}
    assert summary["dabi"]["seeds"] == "2"
    # the table's problems section lists nothing now (it always has the heading)
    problems = (sweep / "table2.md").read_text().split("### Failed or missing jobs, errored trials", 1)[1]
    assert problems.strip() == "None.", problems


def test_a_node_drained_mid_job_lets_it_finish_and_a_rerun_finishes_what_waited(tmp_path, env):
    """`scontrol update state=drain` while the first job of two runs: it finishes, the second
    waits (ReqNodeNotAvail) until it is cancelled, the table names it, and after the node is
    resumed the rerun submits only it."""
    node = subprocess.run(["sinfo", "-h", "-o", "%N"], check=True, capture_output=True, text=True,
                          timeout=20).stdout.split()[0]
    sweep = tmp_path / "sweep"
    log = tmp_path / "sweep.log"
    args = ["augment=dabi", "seed=0,1", "trainer.max_steps=600", "eval.objects=[foam_ball]"]
    proc = start(sweep_cmd(sweep, *args), env, log)
    try:
        first, second = wait_for(lambda: submitted(log.read_text()), timeout=120)
        wait_for(lambda: metrics_rows(sweep / "dabi_s0_0") >= 2)
        subprocess.run(["scontrol", "update", f"nodename={node}", "state=drain", "reason=dabi-test"],
                       check=True, timeout=60)

        def first_done_second_waits():
            """the first job completed and the second waits for a node"""
            out = subprocess.run(["squeue", "-h", "--array", "-j", second, "-o", "%T %r"], capture_output=True,
                                 text=True, timeout=20).stdout.split()
            # squeue's reason: "ReqNodeNotAvail", or spelt out ("Nodes required for job are DOWN, DRAINED ...")
            waits_for_node = out[:1] == ["PENDING"] and any(w in " ".join(out) for w in ("ReqNodeNotAvail", "DRAINED"))
            return job_state(first) == "COMPLETED" and waits_for_node and out

        wait_for(first_done_second_waits, timeout=600)
        subprocess.run(["scancel", second], check=True, timeout=60)
        finish(proc, log)
    finally:
        subprocess.run(["scontrol", "update", f"nodename={node}", "state=resume"], check=False, timeout=60)
    assert proc.returncode != 0
    # it never started, so it has no run dir: the table names it by its overrides
    problems = (sweep / "table2.md").read_text().split("### Failed or missing jobs, errored trials", 1)[1]
    assert "seed=1" in problems and "no job dir (not started" in problems, problems
    log2 = tmp_path / "rerun.log"
    text = finish(start(sweep_cmd(sweep, *args), env, log2), log2)
    assert "Traceback" not in text, text[-4000:]
    assert len(submitted(text)) == 1 and text.count("finished already") == 1, text[-3000:]
    assert {r["method"]: r for r in read_csv(sweep / "summary.csv")}["dabi"]["seeds"] == "2"


def test_run_study_submits_each_seed_to_slurm_and_archives_it(tmp_path, env):
    """scripts/run_study.py with the Slurm launcher: each seed's sweep is submitted and waited
    for, its finished jobs archived, costed from their own records and tabled, as locally."""
    from dabi_exp.util.provenance import code_version

    if code_version().endswith("-dirty"):
        pytest.skip("scripts/run_study.py refuses a checkout with uncommitted changes (commit, then run this)")
    out, sweeps = tmp_path / "study", tmp_path / "sweeps"
    cmd = [sys.executable, "scripts/run_study.py", "table2_smoke", "--seeds", "0", "1", "--methods", "downsample",
           "--out", str(out), "--sweeps", str(sweeps),
           "--set", *LAUNCHER, "hydra.launcher.timeout_min=30", "eval.objects=[foam_ball]"]
    log = tmp_path / "run_study.log"
    text = finish(start(cmd, env, log), log)
    assert "Traceback" not in text, text[-4000:]
    assert len(submitted(text)) == 2, text[-3000:]  # one Slurm job per seed
    cost = read_csv(out / "table2_smoke" / "cost.csv")
    assert [(r["seed"], r["jobs"], r["tabled"], r["returncode"]) for r in cost] == [("0", "1", "1", "0"),
                                                                                ("1", "1", "1", "0")]
    assert all(float(r["cpu_s"]) > 1 for r in cost)  # the jobs' own records, not the submitting process's
    assert (out / "table2_smoke" / "runs" / "seed1" / "downsample_s1_0" / "eval" / "results.json").is_file()
    summary = {r["method"]: r for r in read_csv(out / "table2_smoke" / "summary.csv")}
    assert summary["downsample"]["seeds"] == "2"
