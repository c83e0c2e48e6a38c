"""Run a study protocol seed by seed, archive each seed's evidence, and re-make its tables.

For every seed: one Hydra sweep of the experiment's methods (``python -m dabi_exp.train -m
experiment=<protocol> seed=<s>``, in ``<sweeps>/<name>/seed<s>``; a rerun in the same dir skips
finished jobs), then its small records are copied to ``<out>/<name>/runs/seed<s>/`` (results,
training records, configs; no checkpoints or frames), the seed's wall and CPU time are added to
``<out>/<name>/cost.csv``, and ``python -m dabi_exp.table`` re-makes ``summary.csv``,
``comparisons.csv`` (and ``floor_tests.csv`` where a floor ran), ``table2.*`` and the plots in
``<out>/<name>/`` from the archive alone. A seed already in cost.csv with every job tabled is
skipped, so the command can be stopped and rerun; a seed's archived finished jobs are first
restored into its sweep dir wherever they lack results, so in a fresh clone (no ``outputs/``) too
only the unfinished jobs run (not with ``--force``).

A seed can also be run in parts, to fit a session: ``--methods downsample forward`` runs only the
first methods of the protocol's sweep (a prefix, in its order, so every job lands in the dir the
whole sweep gives it). The whole seed run afterwards skips those finished jobs and runs the rest;
each part's wall and CPU time is a row of cost.csv, and a seed's cost is the sum of its rows. A part
cut off or failed keeps its row (non-zero returncode); the rerun that finishes it replaces the row
and adds the unfinished attempts' time to its own, so no CPU spent on the study drops out.

    python scripts/run_study.py table2_act --seeds 0 1 2 3 4 5
    python scripts/run_study.py table2_equal --seeds 0 1 2 3 4 5
    python scripts/run_study.py table2_equal --name timing_drop10 --seeds 0 1 2 \\
        --set source.camera.drop_prob=0.1 "hydra.sweeper.params.augment='nearest,replay'"

(A method list in ``--set`` is quoted inside the override, or Hydra sweeps over it.)

A checkout with uncommitted changes is refused before any job runs, and a job whose results name
uncommitted code is never archived (``dabi_exp.study.archive``): every archived job names the
commit it ran. A job cut off mid-run is resumed bit-exactly by the rerun (exact resume) or, when
its checkpoint is gone, trained again from scratch; it is archived only once it has finished.

CPU seconds are those of the sweep's processes (``getrusage(RUSAGE_CHILDREN)``), so they count
every job's work whatever ran in parallel. On a Slurm cluster (``--set hydra/launcher=slurm_cpu``,
or ``slurm``) the sweep's process only submits and waits: the jobs run under Slurm, and a seed's
CPU is what its jobs' own cost records say they spent (``training.json`` ``cpu_seconds`` plus each
evaluation's ``timing.cpu_seconds``), counting the jobs this run finished.

    python scripts/run_study.py table2_equal --seeds 0 1 --set hydra/launcher=slurm_cpu \
        hydra.launcher.partition=cpu

Two seeds can run side by side, one job at a time each, so that a seed's last long job does not
leave a core idle (``DABI_JOBS=1`` gives each sweep one job; the study's jobs pin one torch thread,
so their results do not depend on it):

    DABI_JOBS=1 python scripts/run_study.py table2_equal --seeds 6 8 10 &
    DABI_JOBS=1 python scripts/run_study.py table2_equal --seeds 7 9 11

Each seed's archive, its cost.csv row and the re-made tables are written under one lock on
``<sweeps>/<name>/`` so that neither run loses or half-reads the other's.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dabi_exp.study.archive import archive_jobs, restore_jobs  # noqa: E402
from dabi_exp.util import provenance  # noqa: E402
from dabi_exp.run.sweep_lock import acquire  # noqa: E402
from dabi_exp.util.atomic_io import atomic_write_text  # noqa: E402

COST_FIELDS = ["seed", "part", "jobs", "tabled", "wall_s", "cpu_s", "returncode", "finished_utc", "overrides"]
WHOLE = "all"  # the part name of a run of the seed's whole sweep


def read_cost(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    for row in rows:  # a cost.csv written before parts existed has no part column: whole seeds
        row["part"] = row.get("part") or WHOLE
    return rows


def write_cost(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COST_FIELDS)
    w.writeheader()
    for row in sorted(rows, key=lambda r: (int(r["seed"]), r["part"] == WHOLE)):
        w.writerow({k: row.get(k, "") for k in COST_FIELDS})
    atomic_write_text(path, buf.getvalue())


def children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def on_slurm(overrides: list[str]) -> bool:
    """Whether the overrides send the sweep's jobs to Slurm (``hydra/launcher=slurm*``)."""
    for o in overrides:
        key, _, value = o.partition("=")
        if key.lstrip("+~") == "hydra/launcher" and value.startswith("slurm"):
            return True
    return False


def jobs_cpu_seconds(sweep_dir: Path, since: float) -> float:
    """CPU seconds the jobs of ``sweep_dir`` record for themselves (training.json ``cpu_seconds``
    and results.json ``timing.cpu_seconds``), for the records written at or after ``since``
    (epoch s): the jobs this run trained or evaluated, not the ones it found finished."""
    total = 0.0
    for path in sorted(Path(sweep_dir).rglob("training.json")) + sorted(Path(sweep_dir).rglob("results.json")):
        if ".submitit" in path.parts or path.stat().st_mtime < since:
            continue
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        cpu = data.get("cpu_seconds") if path.name == "training.json" else (data.get("timing") or {}).get("cpu_seconds")
        if isinstance(cpu, (int, float)):
            total += float(cpu)
    return total


def run_seed(protocol: str, seed: int, sweep_dir: Path, overrides: list[str]) -> tuple[int, float, float]:
    cmd = [sys.executable, "-m", "dabi_exp.train", "-m", f"experiment={protocol}", f"seed={seed}",
           f"hydra.sweep.dir={sweep_dir}", *overrides]
    print(f"\n== {protocol} seed {seed}: {' '.join(cmd[1:])}", flush=True)
    wall0, cpu0 = time.perf_counter(), children_cpu()
    rc = subprocess.call(cmd, cwd=str(ROOT))
    return rc, time.perf_counter() - wall0, children_cpu() - cpu0


def sweep_methods(protocol: str, overrides: list[str]) -> list[str]:
    """The methods (``hydra.sweeper.params.augment``) the protocol sweeps, in order, with the
    ``--set`` overrides applied."""
    from hydra import compose, initialize_config_dir
    from dabi_exp.util.config_dir import CONF_DIR

    with initialize_config_dir(str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=[f"experiment={protocol}", *overrides], return_hydra_config=True)
    params = cfg.hydra.sweeper.get("params") or {}
    if "augment" not in params:
        raise SystemExit(f"--methods: experiment={protocol} sweeps no augment (hydra.sweeper.params.augment)")
    return [m.strip() for m in str(params["augment"]).split(",")]


def part_overrides(protocol: str, methods: list[str], overrides: list[str]) -> list[str]:
    """The overrides that run only ``methods``, which must open the protocol's method list."""
    swept = sweep_methods(protocol, overrides)
    if methods != swept[:len(methods)]:
        raise SystemExit(f"--methods {' '.join(methods)}: a part must be the first methods of the sweep "
                         f"in its order ({', '.join(swept)}), so its jobs land where the whole seed's do")
    kept = [o for o in overrides if not o.startswith("hydra.sweeper.params.augment=")]
    # quoted: an unquoted comma list would make Hydra sweep over the sweeper's own setting
    return [*kept, "hydra.sweeper.params.augment='" + ",".join(methods) + "'"]


def make_tables(runs_dir: Path, out_dir: Path) -> int:
    return subprocess.call([sys.executable, "-m", "dabi_exp.table", str(runs_dir), "--out", str(out_dir)],
                           cwd=str(ROOT), stdout=subprocess.DEVNULL)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("protocol", help="an experiment config: table2_act, table2_equal, ...")
    ap.add_argument("--seeds", type=int, nargs="+", required=True)
    ap.add_argument("--name", default=None, help="study sub-dir (default: the protocol)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "results" / "study")
    ap.add_argument("--sweeps", type=Path, default=ROOT / "outputs" / "study",
                    help="where the sweeps (with checkpoints) run")
    ap.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="extra Hydra overrides")
    ap.add_argument("--force", action="store_true", help="rerun seeds already archived")
    ap.add_argument("--methods", nargs="+", default=None,
                    help="run only these first methods of the sweep (a part of each seed)")
    args = ap.parse_args(argv)
    version = provenance.code_version()
    if version.endswith("-dirty"):  # refused before any job, not after hours of them
        raise SystemExit(f"run_study: this checkout has uncommitted changes ({version}); the study archives "
                         f"only jobs whose code is a commit. Commit first, or run from a clean worktree and "
                         f"archive back here (git worktree add --detach ../study-run HEAD, then in it "
                         f"run_study.py ... --out {ROOT / 'docs' / 'results' / 'study'})")
    name = args.name or args.protocol
    study = args.out / name
    runs = study / "runs"
    cost_path = study / "cost.csv"
    part = " ".join(args.methods) if args.methods else WHOLE
    overrides = part_overrides(args.protocol, args.methods, args.set) if args.methods else args.set
    for seed in args.seeds:
        rows = read_cost(cost_path)
        done = [r for r in rows if int(r["seed"]) == seed and r["returncode"] == "0"
                and r["jobs"] == r["tabled"] and r["part"] in (WHOLE, part)]
        if done and not args.force:
            print(f"seed {seed}: archived already ({cost_path}); --force reruns it")
            continue
        sweep_dir = (args.sweeps / name / f"seed{seed}").resolve()
        archived = runs / f"seed{seed}"
        if archived.is_dir() and not args.force:
            # a fresh clone has the archive but no sweep dir: put the finished jobs back, so the
            # sweep skips them instead of training them again
            restored = restore_jobs(archived, sweep_dir)
            if restored:
                print(f"seed {seed}: {len(restored)} finished job(s) restored from {archived} "
                      f"({', '.join(p.name for p in restored)}); the sweep skips them", flush=True)
        started = time.time()
        rc, wall, cpu = run_seed(args.protocol, seed, sweep_dir, overrides)
        if on_slurm(overrides):  # the jobs ran under Slurm, not as this process's children
            cpu = jobs_cpu_seconds(sweep_dir, started)
        # the study's archive lock (a flock on <sweeps>/<name>/.sweep.lock, waited for): another
        # run_study of the same study, on other seeds, archives only after this one
        with contextlib.closing(acquire(args.sweeps / name, wait_s=3600.0)):
            tabled, n_jobs, wall, cpu = archive_seed(seed, part, rc, wall, cpu, sweep_dir, study, args.set)
        print(f"seed {seed}: rc {rc}, {tabled}/{n_jobs} jobs tabled, {wall / 60:.1f} min wall, "
              f"{cpu / 3600:.2f} CPU h; tables in {study}", flush=True)
    rows = read_cost(cost_path)
    if rows:
        print(f"{name}: {len({r['seed'] for r in rows})} seed(s), {sum(float(r['wall_s']) for r in rows) / 3600:.2f} h wall, "
              f"{sum(float(r['cpu_s']) for r in rows) / 3600:.2f} CPU h ({cost_path})")
    return 0


def archive_seed(seed: int, part: str, rc: int, wall: float, cpu: float, sweep_dir: Path, study: Path,
                 extra: list[str]) -> tuple[int, int, float, float]:
    """Copy the seed's finished jobs to ``study/runs``, write its cost.csv row and re-make the
    tables; returns (jobs tabled, jobs, the row's wall s, the row's CPU s)."""
    runs, cost_path = study / "runs", study / "cost.csv"
    jobs = archive_jobs(sweep_dir, runs / f"seed{seed}") if sweep_dir.is_dir() else []
    tabled = sum(j.has_results for j in jobs)
    # a rerun of the same part replaces its row; other parts' rows keep their cost. An attempt
    # that did not finish (cut off, failed) spent its CPU too, and the rerun resumes its jobs:
    # its wall and CPU time carry into the row that replaces it.
    rows, mine = [], []
    for r in read_cost(cost_path):
        (mine if int(r["seed"]) == seed and r["part"] == part else rows).append(r)
    wall += sum(float(r["wall_s"]) for r in mine if r["returncode"] != "0")
    cpu += sum(float(r["cpu_s"]) for r in mine if r["returncode"] != "0")
    rows.append({"seed": seed, "part": part, "jobs": len(jobs), "tabled": tabled,
                 "wall_s": f"{wall:.0f}", "cpu_s": f"{cpu:.0f}", "returncode": rc,
                 "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                 "overrides": " ".join(extra)})
    write_cost(cost_path, rows)
    if runs.is_dir():
        make_tables(runs, study)
    return tabled, len(jobs), wall, cpu


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
