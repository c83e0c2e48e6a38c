"""Builders for hand-made results.json files and run / sweep dirs (shared by test_report_*)."""

from __future__ import annotations

import json
from pathlib import Path

from dabi_exp.tasks.put_in_drawer.objects import OBJECTS, STAGES
from dabi_exp.formats.results import write_results


# how far a trial got: 0 = nothing, 1 = open, ..., 5 = close (full task)
def trial(reached: int, seed: int = 0) -> dict:
    return {"seed": seed, "stages": {s: i < reached for i, s in enumerate(STAGES)}}


def results(method: str, seed: int, per_object: dict[str, list[int]]) -> dict:
    """``per_object``: object -> list of 'stages reached' per trial."""
    return {
        "method": method,
        "seed": seed,
        "objects": [
            {
                "object": obj,
                "trained": OBJECTS[obj].trained,
                "trials": [trial(r, seed=1000 + k) for k, r in enumerate(reached)],
            }
            for obj, reached in per_object.items()
        ],
    }


def make_job(sweep: Path, name: str, overrides: list[str], data: dict | None = None,
             raw: str | None = None) -> Path:
    """A Hydra job dir with .hydra/ and, optionally, eval/results.json (``raw`` written as is)."""
    job = sweep / name
    (job / ".hydra").mkdir(parents=True, exist_ok=True)
    (job / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    (job / ".hydra" / "config.yaml").write_text("seed: 0\n")
    if data is not None:
        write_results(data, job / "eval" / "results.json")
    if raw is not None:
        (job / "eval").mkdir(exist_ok=True)
        (job / "eval" / "results.json").write_text(raw)
    return job


def write_multirun_yaml(sweep: Path, task_overrides: list[str]) -> None:
    sweep.mkdir(parents=True, exist_ok=True)
    lines = [
        "hydra:",
        "  sweeper:",
        "    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper",
        "    max_batch_size: null",
        "    params: null",
        "  overrides:",
        "    task:",
        *[f"    - {json.dumps(o)}" for o in task_overrides],
    ]
    (sweep / "multirun.yaml").write_text("\n".join(lines) + "\n")


def make_sweep(root: Path) -> Path:
    """dabi × seeds 0,1, my_aug seed 0 (good), my_aug seed 1 (crashed: .hydra only),
    downsample seed 0 (invalid results.json), downsample seed 1 (no job dir at all)."""
    sweep = root / "sweep"
    write_multirun_yaml(sweep, ["augment=dabi,my_aug,downsample", "seed=0,1"])
    make_job(sweep, "dabi_s0_0", ["augment=dabi", "seed=0"],
             results("dabi", 0, {"foam_ball": [5, 5, 5, 5, 3], "bottle_cap": [5, 5, 1, 0, 5]}))
    make_job(sweep, "dabi_s1_1", ["augment=dabi", "seed=1"],
             results("dabi", 1, {"foam_ball": [5, 5, 2, 2, 2], "bottle_cap": [5, 5, 5, 5, 5]}))
    make_job(sweep, "my_aug_s0_2", ["augment=my_aug", "seed=0"],
             results("my_aug", 0, {"red_bouncy": [5, 4, 3, 2, 1]}))
    make_job(sweep, "my_aug_s1_3", ["augment=my_aug", "seed=1"])
    make_job(sweep, "downsample_s0_4", ["augment=downsample", "seed=0"],
             raw='{"method": "downsample", "seed": 0, "objects": [{"object": "teapot"}]}')
    return sweep
