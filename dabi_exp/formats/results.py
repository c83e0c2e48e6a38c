"""``eval/results.json``: the per-run evaluation results, a contract between evaluation (which
writes it) and report (which reads it), so it lives beside :mod:`dabi_exp.formats.recording`.

Schema::

    {"method": str, "seed": int,
     "objects": [{"object": str, "trained": bool,
                  "trials": [{"seed": int,
                              "stages": {"open": bool, "pick": bool, "move": bool,
                                         "place": bool, "close": bool}}]}]}

Extra fields anywhere are kept (e.g. per-trial ``reason``, ``steps``, ``duration_s``). Stage flags
are cumulative as in the paper's Table II: a stage counts only if every earlier stage did.

Optional top-level fields read by the report (:mod:`dabi_exp.report.checkpoints`): ``steps``
and ``checkpoint_step`` (optimizer steps behind the evaluated weights; the run's total is
``training.optimizer_steps``). ``eval/results.json`` is the primary endpoint; further checkpoints of the
same run live in ``eval/<name>/results.json`` and feed only the budget curve.

A task's results also name it: ``"task": str, "stages": [str, ...]`` (the stage keys, in order)
and ``"paper_table"`` (a dotted path or null), and each object may carry a ``"label"``; without
``"stages"`` a file is the Put-in-Drawer task's (the five stages above, Table I's objects).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from dabi_exp.util.atomic_io import atomic_write_text

# The stages of a results file that names none: the first format, written before tasks, when every
# result was Put-in-Drawer's (tests check this is still that task's list).
STAGES: tuple[str, ...] = ("open", "pick", "move", "place", "close")
RESULTS_RELPATH = Path("eval") / "results.json"
# Fields that measure the machine (wall-clock timings) or name where the run was (paths), not the
# experiment: two runs of the same command, seed and thread count differ only in these.
WALL_CLOCK_FIELDS: tuple[str, ...] = ("timing", "wall_seconds", "cpu_seconds", "inference_ms_mean", "checkpoint")


def without_wall_clock(node):
    """``node`` (a results dict, or any part of one) without the WALL_CLOCK_FIELDS at any depth:
    what two identical runs must agree on."""
    if isinstance(node, dict):
        return {k: without_wall_clock(v) for k, v in node.items() if k not in WALL_CLOCK_FIELDS}
    if isinstance(node, list):
        return [without_wall_clock(v) for v in node]
    return node


def make_cumulative(stages: Mapping[str, Any], order: Sequence[str] = STAGES) -> dict[str, bool]:
    """Return ``{stage: bool}`` for every stage of ``order``, where a stage counts only if all
    earlier stages did (a missing stage counts as not reached). Unknown stage names raise ValueError."""
    unknown = [k for k in stages if k not in order]
    if unknown:
        raise ValueError(f"unknown stage name(s) {unknown}; stages are {list(order)}")
    out: dict[str, bool] = {}
    reached = True
    for stage in order:
        reached = reached and bool(stages.get(stage, False))
        out[stage] = reached
    return out


def _type_name(value: Any) -> str:
    return type(value).__name__


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _require(mapping: Mapping, key: str, kind, where: str, field: str):
    if key not in mapping:
        raise ValueError(f"{where}: missing key '{field}'")
    value = mapping[key]
    if kind is int:
        ok = _is_int(value)
        expected = "an integer"
    elif kind is bool:
        ok = isinstance(value, bool)
        expected = "true/false"
    elif kind is str:
        ok = isinstance(value, str) and value != ""
        expected = "a non-empty string"
    elif kind is list:
        ok = isinstance(value, list)
        expected = "a list"
    elif kind is dict:
        ok = isinstance(value, dict)
        expected = "an object (mapping)"
    else:  # pragma: no cover - internal misuse
        raise TypeError(kind)
    if not ok:
        raise ValueError(f"{where}: '{field}' must be {expected}, got {_type_name(value)} {value!r}")
    return value


def _legacy_objects() -> list[str]:
    from dabi_exp.tasks.seam import LEGACY_TASK, packaged_task

    return packaged_task(LEGACY_TASK).object_names


def result_stages(data: Mapping, where: str = "results") -> tuple[str, ...]:
    """The stage keys of a results dict in order: its ``"stages"`` list, else Put-in-Drawer's."""
    if "stages" not in data:
        return STAGES
    order = data["stages"]
    if (not isinstance(order, list) or not order or len(set(order)) != len(order)
            or not all(isinstance(s, str) and s for s in order)):
        raise ValueError(f"{where}: 'stages' must be a non-empty list of distinct stage names, got {order!r}")
    return tuple(order)


def validate_results(data: Any, where: str) -> dict:
    """Check ``data`` against the results.json schema and return it (unchanged).

    Raises ValueError whose message starts with ``where`` (usually the file path) and names the
    field and what is wrong: missing key, wrong type, unknown object, duplicate object, empty
    trial list, unknown stage, or non-cumulative stage flags (e.g. pick true with open false).
    """
    if not isinstance(data, dict):
        raise ValueError(  # noqa: TRY004 - one error type for every schema problem
            f"{where}: top level must be an object (mapping), got {_type_name(data)}"
        )
    _require(data, "method", str, where, "method")
    _require(data, "seed", int, where, "seed")
    order = result_stages(data, where)
    # a task's results name their objects themselves; a file of the first format is the legacy
    # task's (Put-in-Drawer: Table I's objects)
    known_objects = _legacy_objects() if "stages" not in data else None
    objects = _require(data, "objects", list, where, "objects")
    seen: set[str] = set()
    for i, entry in enumerate(objects):
        at = f"objects[{i}]"
        if not isinstance(entry, dict):
            raise ValueError(  # noqa: TRY004
                f"{where}: '{at}' must be an object (mapping), got {_type_name(entry)}"
            )
        name = _require(entry, "object", str, where, f"{at}.object")
        if known_objects is not None and name not in known_objects:
            raise ValueError(
                f"{where}: '{at}.object' is unknown object {name!r}; known objects are "
                f"{list(known_objects)}"
            )
        if name in seen:
            raise ValueError(f"{where}: '{at}.object' {name!r} appears more than once")
        seen.add(name)
        _require(entry, "trained", bool, where, f"{at}.trained")
        if "label" in entry:
            _require(entry, "label", str, where, f"{at}.label")
        trials = _require(entry, "trials", list, where, f"{at}.trials")
        if not trials:
            raise ValueError(f"{where}: '{at}.trials' ({name}) is empty; need at least one trial")
        for j, trial in enumerate(trials):
            tat = f"{at}.trials[{j}]"
            if not isinstance(trial, dict):
                raise ValueError(  # noqa: TRY004
                    f"{where}: '{tat}' must be an object (mapping), got {_type_name(trial)}"
                )
            _require(trial, "seed", int, where, f"{tat}.seed")
            stages = _require(trial, "stages", dict, where, f"{tat}.stages")
            unknown = [k for k in stages if k not in order]
            if unknown:
                raise ValueError(
                    f"{where}: '{tat}.stages' has unknown stage(s) {unknown}; stages are "
                    f"{list(order)}"
                )
            for stage in order:
                _require(stages, stage, bool, where, f"{tat}.stages.{stage}")
            for k, later in enumerate(order[1:], start=1):
                missed = [s for s in order[:k] if not stages[s]]
                if stages[later] and missed:
                    raise ValueError(
                        f"{where}: '{tat}.stages' ({name}) is not cumulative: '{later}' is true "
                        f"but earlier stage '{missed[0]}' is false (use make_cumulative)"
                    )
    return data


def write_results(results: dict, path) -> Path:
    """Validate ``results`` and write it as JSON to ``path`` atomically (tmp file + os.replace),
    creating parent directories. Returns the path."""
    path = Path(path)
    validate_results(results, where=str(path))
    text = json.dumps(results, indent=2, sort_keys=False) + "\n"
    atomic_write_text(path, text)
    return path


def load_results(path, where: str | None = None) -> dict:
    """Read and validate a results.json. Raises ValueError naming the file (as ``where`` when
    given, e.g. relative to a table's folder) on any problem (unreadable, not JSON, schema),
    FileNotFoundError if it does not exist."""
    path = Path(path)
    where = str(path) if where is None else where
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{where}: cannot read: {e}") from e
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{where}: not valid JSON: {e}") from e
    return validate_results(data, where=where)
