"""End to end, as a user runs it: the smoke sweep, and a user's own augmenter beside dabi.

Subprocesses of the real apps on real sim rollouts; slow (minutes), so marked `slow` (CI runs them).
"""

import csv
import itertools
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")  # the demos are recorded once for both sweeps


def run_sweep(sweep_dir, cache_dir, *overrides, env_extra=None, check=True):
    env = {**os.environ, "DABI_CACHE": str(cache_dir), **(env_extra or {})}
    cmd = [sys.executable, "-m", "dabi_exp.train", "-m", "experiment=table2_smoke",
           f"hydra.sweep.dir={sweep_dir}", *overrides]
    proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    if check:
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return proc


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_smoke_sweep_produces_table2_from_real_rollouts(tmp_path, cache_dir):
    sweep = tmp_path / "sweep"
    run_sweep(sweep, cache_dir)
    for ext in ("md", "csv", "tex", "png"):
        assert (sweep / f"table2.{ext}").stat().st_size > 0
    rows = read_csv(sweep / "table2.csv")
    assert list(rows[0]) == ["method", "object", "trained", "open", "pick", "move", "place", "close",
                             "total", "trials"]
    assert {r["method"] for r in rows} == {"downsample", "forward", "dabi", "replay"}
    assert {r["object"] for r in rows} == {"foam_ball", "bottle_cap"}
    # the seed-level statistics and the per-seed plot beside table2.*
    summary = read_csv(sweep / "summary.csv")
    assert list(summary[0]) == ["method", "seeds", "trials", "total", "ci_low", "ci_high"]
    methods = ["downsample", "forward", "dabi", "replay"]  # the replay floor is compared like a method
    assert [(r["method"], r["seeds"], r["trials"]) for r in summary] == [(m, "1", "2") for m in methods]
    comparisons = read_csv(sweep / "comparisons.csv")
    assert [(r["method_a"], r["method_b"], r["seeds"], r["p_value"]) for r in comparisons] == [
        (a, b, "1", "1") for a, b in itertools.combinations(methods, 2)]  # one seed: no test can say anything
    assert (sweep / "seeds.png").read_bytes()[:4] == b"\x89PNG"
    jobs = sorted(p for p in sweep.iterdir() if (p / "eval" / "results.json").is_file())
    assert len(jobs) == 4
    placements = []
    for job in jobs:
        results = json.loads((job / "eval" / "results.json").read_text())
        trained = results["method"] != "replay"  # the blind floor trains nothing
        for name in ("config_resolved.yaml", "checkpoints/last.ckpt", "metrics.csv"):
            assert (job / name).is_file() == (trained or name == "config_resolved.yaml"), f"{job}/{name}"
        trial = results["objects"][0]["trials"][0]
        assert trial["steps"] > 0 and trial["reason"]  # a real rollout ran
        placements.append([t["placement"] for o in results["objects"] for t in o["trials"]])
    assert all(p == placements[0] for p in placements)  # one evaluation set for every method
    # every job trained on the same demonstrations: exactly one recording in the cache
    assert len([p for p in (cache_dir / "recordings").iterdir() if p.is_dir()]) == 1


def test_user_augmenter_from_own_package_and_config_dir(tmp_path, cache_dir):
    pkg = tmp_path / "userpkg"
    pkg.mkdir()
    (pkg / "my_augmenters.py").write_text(textwrap.dedent('''
        import numpy as np
        from dabi_exp.augment import Augmenter
        from dabi_exp.augment.index_window import nearest_index

        class Backward(Augmenter):
            """R copies from the previous frame up to this one: offsets -(R-1) .. 0."""
            def plans(self, robot_t, frame_t):
                ratio = int(self.resolve_ratio(robot_t, frame_t))
                a0 = int(nearest_index(robot_t, frame_t[:1])[0])
                anchors = a0 + ratio * np.arange(len(frame_t))
                out = []
                for j in range(-(self.n_copies(ratio) - 1), 1):
                    idx = anchors + j
                    out.append(np.where((idx >= 0) & (idx < len(robot_t)), idx, -1))
                return out
    '''))
    conf = tmp_path / "user_conf" / "augment"
    conf.mkdir(parents=True)
    (conf / "backward.yaml").write_text("_target_: my_augmenters.Backward\nratio: ${window.ratio}\n"
                                        "copies: ${window.copies}\n")
    sweep = tmp_path / "sweep"
    run_sweep(sweep, cache_dir, f"hydra.searchpath=[file://{tmp_path / 'user_conf'}]",
              "augment=dabi,backward", "eval.objects=[foam_ball]",
              env_extra={"PYTHONPATH": f"{pkg}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"})
    methods = {r["method"] for r in read_csv(sweep / "table2.csv")}
    assert methods == {"dabi", "backward"}


def test_submitit_local_launcher_runs_the_same_sweep(tmp_path, cache_dir):
    # the cluster path without a cluster: Hydra's submitit launcher, local executor
    sweep = tmp_path / "sweep"
    run_sweep(sweep, cache_dir, "hydra/launcher=submitit_local", "augment=dabi", "eval.objects=[foam_ball]",
              "hydra.launcher.timeout_min=20")
    rows = read_csv(sweep / "table2.csv")
    assert [(r["method"], r["object"]) for r in rows] == [("dabi", "foam_ball")]
