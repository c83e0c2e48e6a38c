"""Scoring real-robot trials (``dabi-evaluate checkpoint=PATH eval=real``) into the same
``eval/results.json`` the sim writes, so ``dabi-table`` makes Table II from real trials unchanged.

The trials are the fixed list of the evaluation (:func:`trial_list`): every object of
``eval.objects`` (default: the task's), ``eval.trials`` trials each, object-major, each with its
placement marker (``eval.markers``: one name per trial number, the marks on the table where the
operator puts the object). Each trial's stages are either

- **typed at the terminal** (no ``eval.sheet``): the app names the trial, the operator runs it on
  the rig (``eval.robot=external``: the rig's own client against a ``dabi-serve``) or the app runs
  it with the task's sim as the robot through a policy server (``eval.robot=sim``: a dry run of
  the protocol), then the operator types the stages reached. Each answer is journaled atomically
  the moment it is typed (``eval/trials/``, temp file + fsync + rename), so after a crash or a
  Ctrl-C the same command resumes at the first unscored trial; or
- **read from a sheet** filled in afterwards (``eval.sheet=FILE``): CSV, header
  ``object,trial,<each stage of the task>``, one row per trial (trial numbers 1 .. eval.trials),
  cells 0 or 1. :func:`read_sheet` validates it and names the row of every problem.

Either way the scores are also written as ``eval/scores.csv`` in the sheet's format (a terminal
session's sheet, to keep or to correct and feed back with ``eval.sheet``).
"""

from __future__ import annotations

import csv
import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from dabi_exp.deploy.client import PolicyClient
from dabi_exp.deploy.limits import CommandLimits
from dabi_exp.deploy.robot_loop import RobotLoop
from dabi_exp.deploy.server_process import ServerProcess
from dabi_exp.deploy.trial_recording import TrialRecorder
from dabi_exp.evaluation.evaluator import make_eval_env
from dabi_exp.evaluation.placements import eval_objects, trial_seed
from dabi_exp.evaluation.trial_journal import open_journal
from dabi_exp.formats.results import write_results
from dabi_exp.util.atomic_io import atomic_write_text

log = logging.getLogger(__name__)
ROBOTS = ("external", "sim")
RECORDINGS = "recordings"  # eval/recordings: each trial run here, as a dataset of the recordings format


class SheetError(ValueError):
    """A scored-trials sheet that cannot be read as this evaluation's trials (names file and row)."""


@dataclass(frozen=True)
class RealTrial:
    index: int  # in the trial list (object-major)
    object_name: str
    trial: int  # 0-based, as the sim's results.json numbers trials
    seed: int  # the fixed evaluation set's seed of this (object, trial): the sim-as-robot's scene
    marker: str
    in_demo_range: bool

    @property
    def number(self) -> int:  # what the operator and the sheet call it
        return self.trial + 1


def _per_trial(value, trials: int, key: str, kind) -> list:
    if value is None:
        return [None] * trials
    if OmegaConf.is_config(value):
        value = OmegaConf.to_container(value, resolve=True)
    if isinstance(value, (list, tuple)):
        if len(value) != trials:
            raise ValueError(f"{key} must have one entry per trial number ({trials}, eval.trials), got {len(value)}")
        items = list(value)
    else:
        items = [value] * trials
    for i, v in enumerate(items):
        if kind is bool and not isinstance(v, bool):
            raise ValueError(f"{key}[{i}] must be true or false, got {v!r}")
        if kind is str and (not isinstance(v, (str, int)) or isinstance(v, bool) or str(v) == ""):
            raise ValueError(f"{key}[{i}] must be a non-empty name, got {v!r}")
    return [str(v) if kind is str else v for v in items]


def check_real_cfg(eval_cfg: DictConfig, task) -> None:
    """Every ``eval=real`` key checked before the first trial (errors name the key)."""
    robot = eval_cfg.get("robot", "external")
    if robot not in ROBOTS:
        raise ValueError(f"eval.robot must be one of {list(ROBOTS)}, got {robot!r}")
    trials = eval_cfg.get("trials")
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ValueError(f"eval.trials must be an integer >= 1, got {trials!r}")
    eval_objects(eval_cfg, task)
    markers = _per_trial(eval_cfg.get("markers"), trials, "eval.markers", str)
    if None not in markers and len(set(markers)) != len(markers):
        raise ValueError(f"eval.markers must name each trial's marker once, got {markers}")
    _per_trial(eval_cfg.get("markers_in_demo_range", True), trials, "eval.markers_in_demo_range", bool)
    sheet = eval_cfg.get("sheet")
    if sheet is not None and not Path(str(sheet)).expanduser().is_file():
        raise ValueError(f"eval.sheet={sheet}: no such file")


def trial_list(eval_cfg: DictConfig, task, seed: int) -> list[RealTrial]:
    """The fixed trial list, object-major (the sim's evaluation set, without its placements)."""
    trials = int(eval_cfg.trials)
    markers = _per_trial(eval_cfg.get("markers"), trials, "eval.markers", str)
    in_range = _per_trial(eval_cfg.get("markers_in_demo_range", True), trials, "eval.markers_in_demo_range", bool)
    out = []
    for name in eval_objects(eval_cfg, task):
        for t in range(trials):
            out.append(RealTrial(len(out), str(name), t, trial_seed(eval_cfg, seed, t, str(name)),
                                 markers[t] if markers[t] is not None else str(t + 1), bool(in_range[t])))
    return out


def cumulative_error(stages: dict[str, bool], order) -> str | None:
    """Why ``stages`` is not a possible outcome: a stage that passes after one that failed."""
    for k, stage in enumerate(order):
        if stages[stage]:
            failed = [s for s in order[:k] if not stages[s]]
            if failed:
                return f"stage {stage!r} passes after {failed[0]!r} failed (a stage counts only after every earlier one)"
    return None


def read_sheet(path: str | Path, task, trials: list[RealTrial]) -> dict[int, dict]:
    """``{trial index: {"stages": {...}, "row": line}}`` for every trial of ``trials``, from a
    scored-trials sheet. :class:`SheetError` names the file and the row (its line number) of an
    unknown object, a bad or missing trial number, a duplicate row, a cell other than 0/1, or a
    stage that passes after one that failed; and the (object, trial) of a trial with no row."""
    path = Path(path)
    order = tuple(task.stages)
    header_want = ["object", "trial", *order]
    try:
        text = path.read_text(encoding="utf-8-sig")  # a spreadsheet's BOM is fine
    except (OSError, UnicodeDecodeError) as e:
        raise SheetError(f"{path}: cannot read the sheet: {e}") from e
    rows = list(csv.reader(text.splitlines()))
    lines = [(n, [c.strip() for c in row]) for n, row in enumerate(rows, start=1) if any(c.strip() for c in row)]
    if not lines:
        raise SheetError(f"{path}: empty; the header is {','.join(header_want)}")
    head_line, header = lines[0]
    if header != header_want:
        bad = next((i for i, (a, b) in enumerate(zip(header, header_want)) if a != b), min(len(header), len(header_want)))
        got = header[bad] if bad < len(header) else "(nothing)"
        want = header_want[bad] if bad < len(header_want) else "(nothing)"
        raise SheetError(f"{path}: row {head_line} (the header): column {bad + 1} is {got!r}, expected {want!r}; "
                         f"the header is {','.join(header_want)}")
    wanted = {(t.object_name, t.number): t for t in trials}
    listed = sorted({t.object_name for t in trials})
    n_trials = max(t.number for t in trials)
    seen: dict[tuple[str, int], int] = {}
    out: dict[int, dict] = {}
    for n, row in lines[1:]:
        where = f"{path}: row {n}"
        if len(row) != len(header_want):
            raise SheetError(f"{where}: {len(row)} cells, the header has {len(header_want)}")
        obj, trial_text = row[0], row[1]
        where = f"{where} ({obj},{trial_text})"
        if obj not in task.objects:
            raise SheetError(f"{where}: unknown object {obj!r}; the task's objects are {list(task.objects)}")
        if obj not in listed:
            raise SheetError(f"{where}: object {obj!r} is not in this evaluation's list (eval.objects): {listed}")
        if trial_text == "":
            raise SheetError(f"{where}: missing trial number (1 .. {n_trials})")
        try:
            number = int(trial_text)
        except ValueError:
            raise SheetError(f"{where}: trial must be a whole number 1 .. {n_trials}, got {trial_text!r}") from None
        if (obj, number) not in wanted:
            raise SheetError(f"{where}: trial {number} is not in the trial list (trials 1 .. {n_trials}, eval.trials)")
        if (obj, number) in seen:
            raise SheetError(f"{where}: trial {number} of {obj} again (first on row {seen[(obj, number)]})")
        seen[(obj, number)] = n
        stages = {}
        for stage, cell in zip(order, row[2:]):
            if cell not in ("0", "1"):
                raise SheetError(f"{where}: column {stage!r} must be 0 or 1, got {cell!r}")
            stages[stage] = cell == "1"
        why = cumulative_error(stages, order)
        if why:
            raise SheetError(f"{where}: {why}")
        out[wanted[(obj, number)].index] = {"stages": stages, "row": n}
    missing = [t for t in trials if t.index not in out]
    if missing:
        names = ", ".join(f"{t.object_name},{t.number}" for t in missing[:5])
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        raise SheetError(f"{path}: no row for trial(s) {names}{more} (object,trial): every trial of the list "
                         f"({len(listed)} objects x {n_trials} trials) needs one")
    return out


def parse_outcome(text: str, order) -> dict[str, bool]:
    """An operator's answer: how many stages passed (``0`` .. ``len(order)``), or one 0/1 per stage
    (``11100``); ValueError saying what is expected."""
    s = text.strip().replace(" ", "").replace(",", "")
    n = len(order)
    if s.isdigit() and len(s) == 1 and n != 1:
        k = int(s)
        if k > n:
            raise ValueError(f"{k} stages passed, but the task has {n}")
        return {stage: i < k for i, stage in enumerate(order)}
    if len(s) == n and set(s) <= {"0", "1"}:
        stages = {stage: c == "1" for stage, c in zip(order, s)}
        why = cumulative_error(stages, order)
        if why:
            raise ValueError(why)
        return stages
    raise ValueError(f"type how many stages passed (0 .. {n}) or one 0/1 per stage ({n} digits), got {text!r}")


def ask_outcome(trial: RealTrial, order, total: int, input_fn: Callable[[str], str],
                print_fn: Callable[[str], None], hint: dict[str, bool] | None = None) -> dict[str, bool]:
    """Ask until the answer is a possible outcome; EOFError (the terminal closed) propagates."""
    seen = f" (the sim's own flags: {''.join('1' if hint[s] else '0' for s in order)})" if hint is not None else ""
    prompt = (f"[{trial.index + 1}/{total}] {trial.object_name}, marker {trial.marker}, trial {trial.number}: "
              f"stages passed of {' '.join(order)}{seen}: ")
    while True:
        answer = input_fn(prompt)
        try:
            return parse_outcome(answer, order)
        except ValueError as e:
            print_fn(f"  not recorded: {e}")


def write_sheet(path: Path, order, trials: list[RealTrial], stages_of: dict[int, dict[str, bool]]) -> None:
    lines = [",".join(["object", "trial", *order])]
    for t in trials:
        lines.append(",".join([t.object_name, str(t.number), *("1" if stages_of[t.index][s] else "0" for s in order)]))
    atomic_write_text(path, "\n".join(lines) + "\n")


class _SimRobot:
    """``eval.robot=sim``: the task's sim as the robot, the policy in a server, a trial at a time
    (the hardware-in-the-loop pieces of :mod:`.hil`)."""

    def __init__(self, checkpoint, source_cfg, eval_cfg, out_dir: Path, method: str, seed: int, task) -> None:
        import torch

        # lazy: loads torch/lightning (dabi_exp.policy); scoring from a sheet or the terminal needs neither
        from dabi_exp.deploy.execution import ExecutionSettings
        from dabi_exp.evaluation.hil import loop_settings, server_start_timeout

        self.eval_cfg, self.task = eval_cfg, task
        settings = loop_settings(eval_cfg)
        limits = CommandLimits.from_cfg((eval_cfg.get("hil") or {}).get("limits"), key="eval.hil.limits")
        execution = ExecutionSettings.from_eval_cfg(eval_cfg)
        self.server = None
        endpoint = eval_cfg.get("server")
        if endpoint is None:
            self.server = ServerProcess(checkpoint, out_dir / "server.log",
                                        [f"threads={torch.get_num_threads()}", *execution.overrides()],
                                        start_timeout_s=server_start_timeout(eval_cfg))
            endpoint = self.server.start()
        self.endpoint = str(endpoint)
        self.client = PolicyClient(self.endpoint, timeout_s=settings.answer_timeout_s)
        spec, _ = self.client.hello(timeout_s=max(30.0, settings.answer_timeout_s))
        self.loop = RobotLoop(self.client, spec, settings, limits, session=f"real-{method}-s{seed}")
        # every trial's streams as a recording (eval/recordings/episode_*), to replay or view a failure
        self.loop.recorder = TrialRecorder(spec.camera_names, spec.camera_hz)
        self.recordings = out_dir / RECORDINGS
        self.env = make_eval_env(task, source_cfg, eval_cfg)
        self.robot_hz = float(source_cfg.robot_hz) if source_cfg.get("robot_hz") is not None else None
        camera_hz = float(self.env.camera_hz)
        self.max_steps = round(float(eval_cfg.max_seconds) * camera_hz)
        stall = eval_cfg.get("stall_seconds")
        self.stall_steps = round(float(stall) * camera_hz) if stall else None

    def run(self, trial: RealTrial):
        # lazy: loads torch/lightning (dabi_exp.policy); scoring from a sheet or the terminal needs neither
        from dabi_exp.evaluation.hil import run_trial_via_server

        outcome, aborted = run_trial_via_server(self.loop, self.env, trial.object_name, trial.seed, self.max_steps,
                                                self.stall_steps, None, self.task.stages, robot_hz=self.robot_hz)
        return outcome, aborted, self.save_recording(trial, outcome, aborted)

    def save_recording(self, trial: RealTrial, outcome, aborted: bool) -> str | None:
        """The trial's recording, written before the operator scores it (so a crash keeps it; a
        rerun of the trial replaces it); its path relative to the evaluation folder."""
        if len(self.loop.recorder) < 2:
            return None
        name = f"episode_{trial.index:04d}"
        obj = self.task.objects[trial.object_name]
        meta = {"object": trial.object_name, "trained": bool(obj.trained), "trial": trial.number,
                "marker": trial.marker, "seed": int(trial.seed), "aborted": bool(aborted),
                "sim_stages": dict(outcome.stages), "sim_reason": outcome.reason}
        self.loop.recorder.save(self.recordings, name, meta, self.task.name)
        return f"{RECORDINGS}/{name}"

    def close(self) -> None:
        self.env.close()
        self.client.close()
        if self.server is not None:
            self.server.stop()


def score_real_trials(checkpoint: str | Path, source_cfg, eval_cfg: DictConfig, out_dir: str | Path, method: str,
                      seed: int, task, input_fn: Callable[[str], str] | None = None,
                      print_fn: Callable[[str], None] | None = None) -> dict:
    """Walk the trial list (module docstring), write ``out_dir/results.json`` and
    ``out_dir/scores.csv``; returns the results dict. ``input_fn``/``print_fn``: the terminal
    (default ``input``/``print``, looked up at call time)."""
    # lazy: loads torch/lightning (dabi_exp.policy); scoring from a sheet or the terminal needs neither
    from dabi_exp.policy.checkpoints import sha256_of, verify_checksum

    t0, cpu0 = time.perf_counter(), os.times()
    input_fn = input_fn or input
    print_fn = print_fn or (lambda text: print(text, flush=True))
    check_real_cfg(eval_cfg, task)
    checkpoint, out_dir = Path(checkpoint), Path(out_dir)
    corrupt = verify_checksum(checkpoint)
    if corrupt:
        raise ValueError(f"{checkpoint}: {corrupt}; its trials are not scored (restore the file)")
    order = tuple(task.stages)
    trials = trial_list(eval_cfg, task, seed)
    sheet = eval_cfg.get("sheet")
    records: dict[int, dict] = {}
    if sheet is not None:
        sheet = Path(str(sheet)).expanduser()
        for index, got in read_sheet(sheet, task, trials).items():
            records[index] = _record(trials[index], got["stages"], f"sheet {sheet.name} row {got['row']}")
        journal = None
    else:
        robot = eval_cfg.get("robot", "external")
        # what the scores depend on: the weights and the trial list (not where a sheet or a server is)
        fingerprint_cfg = {k: v for k, v in OmegaConf.to_container(eval_cfg, resolve=True).items()
                           if k in ("objects", "trials", "markers", "markers_in_demo_range", "robot")}
        journal, done = open_journal(out_dir, {"weights": sha256_of(checkpoint), "method": method, "seed": int(seed),
                                               "task": task.name, "real": True}, {}, fingerprint_cfg, len(trials))
        records = {i: e["record"] for i, e in done.items()}
        todo = [t for t in trials if t.index not in records]
        if records:
            print_fn(f"{len(records)} of {len(trials)} trials already scored in {journal.dir}; "
                     f"{len(todo)} to go")
        sim = _SimRobot(checkpoint, source_cfg, eval_cfg, out_dir, method, seed, task) \
            if robot == "sim" and todo else None
        try:
            for t in todo:
                hint, extra = None, {}
                if sim is not None:
                    outcome, aborted, recording = sim.run(t)
                    if aborted:
                        # lazy: loads torch/lightning (dabi_exp.policy); scoring from a sheet or the terminal needs neither
                        from dabi_exp.evaluation.hil import ServerLost

                        raise ServerLost(f"the policy server at {sim.endpoint} stopped answering in trial "
                                         f"{t.object_name} {t.number} (the robot held; trial aborted, not scored); "
                                         f"{len(records)} trials are journaled in {journal.dir}: rerun to resume")
                    hint = outcome.stages
                    extra = {"robot": {"sim_stages": outcome.stages, "reason": outcome.reason, "steps": outcome.steps,
                                       "sim_seconds": round(outcome.sim_seconds, 3), "recording": recording}}
                else:
                    print_fn(f"Next: {t.object_name} on marker {t.marker}, trial {t.number} of {int(eval_cfg.trials)}: "
                             "run it on the robot, then score it")
                try:
                    stages = ask_outcome(t, order, len(trials), input_fn, print_fn, hint)
                except EOFError:
                    raise ValueError(f"the terminal closed before trial {t.object_name},{t.number} was scored; "
                                     f"{len(records)} of {len(trials)} are journaled in {journal.dir}: rerun the "
                                     "same command to resume") from None
                records[t.index] = {**_record(t, stages, "typed at the terminal"), **extra}
                journal.write(t.index, t.object_name, t.trial, records[t.index], [])
        finally:
            if sim is not None:
                sim.close()
    results = {"method": method, "seed": int(seed), **task.results_fields(), "checkpoint": str(checkpoint),
               "source": "real", "scored_from": str(sheet) if sheet is not None else "terminal", "objects": []}
    for name in dict.fromkeys(t.object_name for t in trials):
        obj = task.objects[name]
        results["objects"].append({"object": name, "trained": obj.trained, "label": obj.label,
                                   "trials": [records[t.index] for t in trials if t.object_name == name]})
    cpu = os.times()
    results["timing"] = {"wall_seconds": round(time.perf_counter() - t0, 2),
                         "cpu_seconds": round(cpu.user + cpu.system - cpu0.user - cpu0.system, 2)}
    write_sheet(out_dir / "scores.csv", order, trials, {t.index: records[t.index]["stages"] for t in trials})
    write_results(results, out_dir / "results.json")
    if journal is not None:
        journal.clear()  # results.json and scores.csv hold every trial now
    full = sum(all(r["stages"].values()) for r in records.values())
    print_fn(f"{len(trials)} trials scored, {full} full task: {out_dir / 'results.json'}")
    return results


def _record(t: RealTrial, stages: dict[str, bool], how: str) -> dict:
    return {"seed": t.seed, "trial": t.trial, "stages": dict(stages), "reason": f"scored: {how}",
            "placement": {"marker": t.marker, "in_demo_range": t.in_demo_range}}
