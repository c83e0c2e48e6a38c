"""Where one study job's CPU goes: record -> train (data / forward / backward / optimizer / logging)
-> evaluate (inference / physics / render / control) -> table, as a printed table.

Runs one job of the study with the given overrides, shortened (``--steps`` training steps,
``--trials`` trials on ``--objects`` objects), times every section in CPU seconds of the main
thread (``time.thread_time``: with one torch thread all of a job's work runs there, and CPU
seconds are far less disturbed than wall seconds by the other processes of a shared machine) and
extrapolates to the full job (``trainer.max_steps`` steps, ``eval.objects x eval.trials`` trials at
the measured camera steps per trial).

    python benchmarks/study_profile.py                                  # this checkout only
    python benchmarks/study_profile.py --baseline f612ed0               # side by side with a commit
    python benchmarks/study_profile.py --overrides experiment=table2_quick augment=dabi --steps 300
    python benchmarks/study_profile.py --baseline f612ed0 --this trainer.fused_optimizer=true eval.envs=8

``--baseline REV`` exports REV with ``git archive`` into a temporary directory and runs the same
profile there in a subprocess (its own code and configs), then prints both columns and their
ratio. The two runs alternate ``--repeats`` times; the lower CPU of each section is kept (another
process can only slow a run down). Threads are pinned (``--threads``, default 1).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OVERRIDES = ["experiment=table2_quick", "augment=dabi"]

# Sections of the printed table, in order: (key, label)
SECTIONS = [
    ("record", "record (demos, once per sweep)"),
    ("train.data", "train: data (fetch + collate)"),
    ("train.forward", "train: forward + loss"),
    ("train.backward", "train: backward"),
    ("train.optimizer", "train: optimizer (+ clip, zero_grad)"),
    ("train.logging", "train: logging + progress + callbacks"),
    ("train.other", "train: loop overhead (rest)"),
    ("eval.inference", "eval: inference (policy + ensembling)"),
    ("eval.physics", "eval: physics (stepSimulation)"),
    ("eval.render", "eval: render (2 cameras)"),
    ("eval.control", "eval: control (controller, sensing, stages)"),
    ("eval.reset", "eval: reset (world rebuild)"),
    ("eval.other", "eval: loop overhead (rest)"),
    ("table", "table"),
]


class CPUClock:
    """Accumulates CPU (thread) and wall seconds per named section; sections may nest, and a
    section's own time excludes the sections opened inside it (so the table adds up)."""

    def __init__(self) -> None:
        self.cpu: dict[str, float] = {}
        self.wall: dict[str, float] = {}
        self.count: dict[str, int] = {}
        self._stack: list[list] = []  # [name, cpu0, wall0, child_cpu, child_wall]

    def start(self, name: str) -> None:
        self._stack.append([name, time.thread_time(), time.perf_counter(), 0.0, 0.0])

    def stop(self, name: str) -> None:
        # Lightning may stop a section that was never opened (profiler contexts across hooks)
        idx = next((i for i in range(len(self._stack) - 1, -1, -1) if self._stack[i][0] == name), None)
        if idx is None:
            return
        while len(self._stack) > idx + 1:  # close sections left open inside (should not happen)
            self.stop(self._stack[-1][0])
        n, c0, w0, cc, cw = self._stack.pop()
        dc, dw = time.thread_time() - c0, time.perf_counter() - w0
        self.cpu[n] = self.cpu.get(n, 0.0) + dc - cc
        self.wall[n] = self.wall.get(n, 0.0) + dw - cw
        self.count[n] = self.count.get(n, 0) + 1
        if self._stack:
            self._stack[-1][3] += dc
            self._stack[-1][4] += dw

    @contextmanager
    def section(self, name: str):
        self.start(name)
        try:
            yield
        finally:
            self.stop(name)


CLOCK = CPUClock()


def wrap_method(cls, attr: str, section: str) -> bool:
    """Time every call of ``cls.attr`` under ``section``; False when the class has no such method
    (other commits may name things differently; the section then shows up under "rest")."""
    fn = getattr(cls, attr, None)
    if fn is None:
        return False

    def timed(*args, **kwargs):
        CLOCK.start(section)
        try:
            return fn(*args, **kwargs)
        finally:
            CLOCK.stop(section)

    setattr(cls, attr, timed)
    return True


def lightning_section(action: str) -> str | None:
    """Map a Lightning profiler action to a table section."""
    if action.endswith("train_dataloader_next") or "batch_to_device" in action:
        return "train.data"
    if action.endswith(".training_step"):
        return "train.forward"
    if action.endswith(".backward"):
        return "train.backward"
    if action.endswith("optimizer_step") or action.endswith(".optimizer_zero_grad") \
            or "configure_gradient_clipping" in action or "clip_gradients" in action:
        return "train.optimizer"
    if action.startswith("[Callback]") or "log" in action.lower() or action.startswith("[LightningModule]") \
            and ("on_train_batch" in action or "on_before" in action or "on_after" in action):
        return "train.logging"
    if action == "run_training_batch" or action.startswith("[_TrainingEpochLoop]"):
        return "train.other"
    return None


def install_lightning_profiler() -> None:
    """Every Trainer built from now on reports its profiler actions to CLOCK."""
    import lightning.pytorch as pl
    from lightning.pytorch.profilers import Profiler

    class ClockProfiler(Profiler):
        def start(self, action_name: str) -> None:
            sec = lightning_section(action_name)
            if sec is not None and TRAINING[0]:
                CLOCK.start(f"{sec}|{action_name}")

        def stop(self, action_name: str) -> None:
            sec = lightning_section(action_name)
            if sec is not None and TRAINING[0]:
                CLOCK.stop(f"{sec}|{action_name}")

        def summary(self) -> str:
            return ""

    init = pl.Trainer.__init__

    def patched(self, *args, **kwargs):
        kwargs["profiler"] = ClockProfiler()
        init(self, *args, **kwargs)

    pl.Trainer.__init__ = patched


TRAINING = [False]


def compose(overrides: list[str], root: Path = ROOT):
    from hydra import compose as hydra_compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    conf = next(p for p in (root / "dabi_exp" / "conf", root / "conf") if (p / "config.yaml").is_file())
    GlobalHydra.instance().clear()
    with initialize_config_dir(str(conf), version_base=None):
        return hydra_compose("config", overrides=overrides, return_hydra_config=True)


def profile_here(overrides: list[str], steps: int, trials: int, objects: int, threads: int,
                 cache: Path | None = None, code_root: Path = ROOT) -> dict:
    """Profile one shortened job of THIS checkout's code; returns per-section CPU/wall seconds
    and the full job's sizes for the extrapolation."""
    import logging
    import warnings

    import torch
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    warnings.filterwarnings("ignore")
    logging.basicConfig(level=logging.WARNING)
    for name in ("lightning", "lightning.pytorch", "dabi_exp"):
        logging.getLogger(name).setLevel(logging.ERROR)
    torch.set_num_threads(threads)
    os.environ["DABI_JOBS"] = "1"
    cfg = compose(overrides + [f"threads={threads}"], code_root)  # the profiled tree's own configs
    HydraConfig.instance().set_config(cfg)
    full_steps = int(cfg.trainer.max_steps)
    # eval.objects: null means every object of the task (newer configs); older ones list them
    all_objects = cfg.eval.objects if cfg.eval.get("objects") is not None else list(
        cfg.task.objects)
    full_trials = len(all_objects) * int(cfg.eval.trials)
    with open_dict(cfg):
        cfg.trainer.max_steps = steps
        cfg.trainer.val_check_interval = min(int(cfg.trainer.get("val_check_interval") or steps), steps)
        cfg.eval.objects = list(all_objects)[:objects]
        cfg.eval.trials = trials
        del cfg.hydra
    install_lightning_profiler()

    from dabi_exp.data import DabiDataModule
    from dabi_exp.policy.inference import BiActPolicy, TemporalEnsembler
    # A --baseline revision may predate dabi_exp/run and dabi_exp/formats (e.g. 45ae879). Decide by
    # its files, not by ImportError: the editable install of this checkout would otherwise supply
    # the missing subpackages and mix two code versions in one profile.
    import importlib
    new_layout = (Path(code_root) / "dabi_exp" / "run").is_dir()
    pipeline = importlib.import_module("dabi_exp.run.pipeline" if new_layout else "dabi_exp.pipeline")
    load_dataset = importlib.import_module("dabi_exp.formats.recording" if new_layout
                                           else "dabi_exp.recording").load_dataset
    from dabi_exp.source import prepare_recordings
    # likewise the sim: Put-in-Drawer became a task package (tasks/put_in_drawer, the scene
    # source/sim/arm_scene.ArmScene) after 1c426de; before, source/sim/env and scene.Scene
    task_package = (Path(code_root) / "dabi_exp" / "tasks" / "put_in_drawer" / "env.py").is_file()
    scene_mod = importlib.import_module("dabi_exp.source.sim.arm_scene" if task_package else "dabi_exp.source.sim.scene")
    env_mod = importlib.import_module("dabi_exp.tasks.put_in_drawer.env" if task_package else "dabi_exp.source.sim.env")
    scene_cls = scene_mod.ArmScene if task_package else scene_mod.Scene

    wrap_method(BiActPolicy, "__call__", "eval.inference")
    wrap_method(BiActPolicy, "predict_batch", "eval.inference")  # batched evaluation, where it exists
    wrap_method(TemporalEnsembler, "update", "eval.inference")
    wrap_method(scene_cls, "step", "eval.physics")
    wrap_method(scene_cls, "render", "eval.render")
    wrap_method(env_mod.PutInDrawerEnv, "step", "eval.control")  # minus physics/render inside
    wrap_method(env_mod.PutInDrawerEnv, "reset", "eval.reset")

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        with CLOCK.section("record"):
            root = prepare_recordings(cfg.source, cache or (tmp / "cache"), progress=False)
        run_dir = tmp / "run"
        run_dir.mkdir()
        from dabi_exp.policy import training as training_mod
        from dabi_exp.policy.training import train_policy

        with CLOCK.section("train.setup"):
            episodes = load_dataset(root)
            # the job's own data module (sampling, seed, the labels an aux head trains on), where the
            # revision has one
            build_datamodule = getattr(pipeline, "build_datamodule", None)
            parse_run = getattr(pipeline, "parse_run", None)
            if build_datamodule is None:  # a --baseline revision older than build_datamodule
                dm = DabiDataModule(episodes, pipeline.build_augmenter(cfg.augment),
                                    chunk_size=cfg.data.chunk_size, batch_size=cfg.data.batch_size,
                                    val_fraction=cfg.data.val_fraction, split_seed=cfg.data.split_seed,
                                    num_workers=0)
            else:
                with open_dict(cfg):
                    cfg.data.num_workers = 0
                import inspect

                # (plan, episodes) since the data settings joined the plan; (cfg, plan, episodes) before
                takes_cfg = len(inspect.signature(build_datamodule).parameters) == 3
                dm = build_datamodule(cfg, parse_run(cfg), episodes) if takes_cfg else \
                    build_datamodule(parse_run(cfg), episodes)
            dm.setup()
        TRAINING[0] = True
        with CLOCK.section("train.other"):
            # a TrainingPlan where the revision has one (train_policy takes only a plan now)
            plan = training_mod.TrainingPlan.from_cfg(cfg) if hasattr(training_mod, "TrainingPlan") else cfg
            ckpt = train_policy(plan, dm, run_dir)
        TRAINING[0] = False
        from dabi_exp.evaluation.evaluator import evaluate_checkpoint

        with CLOCK.section("eval.other"):
            results = evaluate_checkpoint(ckpt, cfg.source, cfg.eval, run_dir / "eval", method="dabi", seed=0)
        from dabi_exp.report import run_table

        with CLOCK.section("table"):
            run_table(run_dir)
    eval_steps = sum(t["steps"] for o in results["objects"] for t in o["trials"])
    cpu: dict[str, float] = {}
    wall: dict[str, float] = {}
    for name in CLOCK.cpu:
        key = name.split("|")[0]
        cpu[key] = cpu.get(key, 0.0) + CLOCK.cpu[name]
        wall[key] = wall.get(key, 0.0) + CLOCK.wall[name]
    return {"cpu": cpu, "wall": wall, "steps": steps, "trials": trials * min(objects, len(cfg.eval.objects)),
            "eval_steps": eval_steps, "full_steps": full_steps, "full_trials": full_trials,
            "inference_ms_p95": results.get("timing", {}).get("inference_ms_p95"),
            "actions": {k: [round(v, 4), CLOCK.count[k]] for k, v in CLOCK.cpu.items()}}


def full_job(p: dict, eval_steps_per_trial: float) -> dict[str, float]:
    """Extrapolate the shortened profile to the full job: training sections scale with steps,
    evaluation sections with camera steps (the same steps per trial for both columns)."""
    out = {}
    scale_train = p["full_steps"] / p["steps"]
    scale_eval = p["full_trials"] * eval_steps_per_trial / max(p["eval_steps"], 1)
    for key in p["cpu"]:
        if key.startswith("train.") and key != "train.setup":
            out[key] = p["cpu"][key] * scale_train
        elif key.startswith("eval."):
            out[key] = p["cpu"][key] * scale_eval
        else:
            out[key] = p["cpu"][key]
    return out


def run_child(code_root: Path, args, extra: list[str] | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(code_root), OMP_NUM_THREADS=str(args.threads),
               MKL_NUM_THREADS=str(args.threads))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(code_root), "--steps", str(args.steps),
           "--trials", str(args.trials), "--objects", str(args.objects), "--threads", str(args.threads),
           *(["--cache", str(Path(args.cache).resolve())] if args.cache else []), "--overrides", *args.overrides, *(extra or [])]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=str(code_root))
    if proc.returncode != 0:
        sys.exit(f"profile of {code_root} failed:\n{proc.stderr[-4000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def export_commit(rev: str, dest: Path) -> Path:
    """``git archive REV`` into dest (no worktree metadata is touched)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return dest


def best_of(runs: list[dict]) -> dict:
    """Per section the lowest CPU over repeats (other processes only ever add time)."""
    best = dict(runs[0])
    best["cpu"] = {k: min(r["cpu"].get(k, 0.0) for r in runs) for k in set().union(*(r["cpu"] for r in runs))}
    best["eval_steps"] = runs[0]["eval_steps"]
    return best


def print_table(columns: dict[str, dict]) -> None:
    names = list(columns)
    # Evaluation work depends on how long trials run (policy quality): extrapolate every column at
    # the first column's measured camera steps per trial, so they compare the same work.
    ref = columns[names[0]]
    steps_per_trial = ref["eval_steps"] / max(ref["trials"], 1)
    full = {n: full_job(c, steps_per_trial) for n, c in columns.items()}
    print(f"full job: {ref['full_steps']} training steps, {ref['full_trials']} trials x "
          f"{steps_per_trial:.0f} camera steps (measured: {ref['steps']} steps, {ref['trials']} trials)")
    head = f"{'section':<44}" + "".join(f"{n + ' ms/unit':>18}{n + ' s/job':>14}" for n in names)
    if len(names) == 2:
        head += f"{'ratio':>8}"
    print(head)
    for key, label in SECTIONS + [("train.setup", "train: setup (load, plans, stats)")]:
        if not any(key in c["cpu"] for c in columns.values()):
            continue
        row = f"{label:<44}"
        for n in names:
            c = columns[n]
            unit = c["steps"] if key.startswith("train.") and key != "train.setup" else \
                (c["eval_steps"] if key.startswith("eval.") else 1)
            row += f"{1e3 * c['cpu'].get(key, 0.0) / max(unit, 1):18.3f}{full[n].get(key, 0.0):14.1f}"
        if len(names) == 2:
            a, b = (full[n].get(key, 0.0) for n in names)
            row += f"{(a / b if b > 0 else float('nan')):8.2f}"
        print(row)
    tot = {n: sum(full[n].values()) for n in names}
    totals = {n: {"train": sum(v for k, v in full[n].items() if k.startswith("train.")),
                  "eval": sum(v for k, v in full[n].items() if k.startswith("eval."))} for n in names}
    for part in ("train", "eval"):
        row = f"{'total ' + part:<44}" + "".join(f"{'':>18}{totals[n][part]:14.1f}" for n in names)
        if len(names) == 2:
            row += f"{totals[names[0]][part] / max(totals[names[1]][part], 1e-9):8.2f}"
        print(row)
    row = f"{'TOTAL CPU s per job':<44}" + "".join(f"{'':>18}{tot[n]:14.1f}" for n in names)
    if len(names) == 2:
        row += f"{tot[names[0]] / tot[names[1]]:8.2f}"
    print(row)
    for n in names:
        print(f"{n}: eval inference p95 {columns[n].get('inference_ms_p95')} ms per camera step")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--overrides", nargs="*", default=DEFAULT_OVERRIDES)
    ap.add_argument("--steps", type=int, default=200, help="training steps measured")
    ap.add_argument("--trials", type=int, default=1, help="trials per object measured")
    ap.add_argument("--objects", type=int, default=2, help="objects measured")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--this", nargs="*", default=[],
                    help="overrides for this checkout only (options the baseline lacks), e.g. "
                         "trainer.fused_optimizer=true eval.envs=8")
    ap.add_argument("--baseline", default=None, help="a git revision to profile side by side (e.g. f612ed0)")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--json", action="store_true", help="print the raw profile as JSON too")
    ap.add_argument("--cache", default=None, help="reuse recordings cached in this directory (record then "
                                                  "costs ~0; for iterating on train/eval only)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        import dabi_exp

        if not Path(dabi_exp.__file__).resolve().is_relative_to(Path(args.child).resolve()):
            sys.exit(f"profile child imports dabi_exp from {dabi_exp.__file__}, not from {args.child}")
        cache = Path(args.cache) if args.cache else None
        print(json.dumps(profile_here(args.overrides, args.steps, args.trials, args.objects, args.threads, cache,
                                      Path(args.child))))
        return
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"study profile: overrides {' '.join(args.overrides)}"
          + (f" (this checkout also: {' '.join(args.this)})" if args.this else "")
          + f"; {args.threads} torch thread(s); "
          f"{os.cpu_count()} cores, load average {load:.2f} at start; CPU seconds of the main thread")
    with tempfile.TemporaryDirectory() as tmp:
        trees = {}
        if args.baseline:
            trees[args.baseline] = export_commit(args.baseline, Path(tmp))
        trees["this"] = ROOT
        runs: dict[str, list] = {n: [] for n in trees}
        for _ in range(args.repeats):
            for name, tree in trees.items():
                runs[name].append(run_child(tree, args, args.this if name == "this" else None))
        columns = {n: best_of(r) for n, r in runs.items()}
    print_table(columns)
    if args.json:
        print(json.dumps(columns, indent=1))


if __name__ == "__main__":
    main()
