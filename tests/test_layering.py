"""The layering rule (docs/design.md §2), checked on the import graph of every module of the
package, function-level imports included: no module imports a layer above its own; nothing
below the run loop imports ``dabi_exp.run``; only a task's own package imports it by name (so a
new task is one package and its YAMLs), and the sim engine imports no task."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import dabi_exp

PACKAGE = Path(dabi_exp.__file__).resolve().parent
TASKS = PACKAGE / "tasks"
TASK_PACKAGES = sorted(p.name for p in TASKS.iterdir() if (p / "__init__.py").is_file())

# Bottom to top; a module may import its own layer and the ones below.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("dabi_exp.util", "dabi_exp"),  # "dabi_exp": the package root (its version)
    ("dabi_exp.tasks.seam", "dabi_exp.tasks"),  # what a task is; not any task
    ("dabi_exp.augment",),
    ("dabi_exp.formats",),
    ("dabi_exp.source", "dabi_exp.data"),  # source.sim: the sim engine every task stands on
    tuple(f"dabi_exp.tasks.{name}" for name in TASK_PACKAGES),
    ("dabi_exp.policy",),
    ("dabi_exp.deploy",),
    ("dabi_exp.evaluation",),
    ("dabi_exp.report",),
    ("dabi_exp.study",),  # a study's analysis and archive: stands on report, which never imports it
    ("dabi_exp.run",),
)
APPS = 99  # the entry points at the package root sit on top


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imports_of(path: Path, name: str | None = None) -> set[str]:
    """Every dabi_exp module ``path`` (module ``name``) imports (``from x import y`` counts as x and x.y)."""
    name = name or module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return {m for m in found if m == "dabi_exp" or m.startswith("dabi_exp.")}


def rank(module: str) -> int:
    """The layer of ``module``: the longest prefix any layer names."""
    best, best_len = None, -1
    for i, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = i, len(prefix)
    if best is None or (best_len == len("dabi_exp") and module != "dabi_exp"):
        return APPS  # a module at the package root: an app
    return best


def existing(module: str) -> bool:
    """``from a.b import c`` names a.b.c, which is a module only sometimes."""
    path = PACKAGE.parent.joinpath(*module.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


MODULES = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
GRAPH = {m: {t for t in imports_of(p) if existing(t)} for m, p in MODULES.items()}


def task_package(module: str) -> str | None:
    parts = module.split(".")
    return parts[2] if len(parts) > 2 and parts[1] == "tasks" and parts[2] in TASK_PACKAGES else None


def test_the_graph_is_read():
    assert len(MODULES) > 100
    assert {"put_in_drawer", "wipe"} <= set(TASK_PACKAGES)
    assert "dabi_exp.source.sim.rig" in GRAPH["dabi_exp.tasks.wipe.rig"]
    assert "dabi_exp.tasks.seam" in GRAPH["dabi_exp.evaluation.evaluator"]  # function-level imports too
    assert rank("dabi_exp.train") == APPS and rank("dabi_exp.tasks.wipe.env") > rank("dabi_exp.source.sim.rig")
    assert rank("dabi_exp.report.render") < rank("dabi_exp.study.study_verdict") < rank("dabi_exp.run.pipeline")


def test_no_module_imports_a_layer_above_its_own():
    upward = [f"{m} (layer {rank(m)}) imports {t} (layer {rank(t)})"
              for m, targets in GRAPH.items() for t in sorted(targets) if rank(t) > rank(m)]
    assert upward == []


@pytest.mark.parametrize("layer", ["policy", "evaluation", "source", "augment", "data", "formats", "tasks", "util"])
def test_nothing_below_the_run_loop_imports_it(layer):
    bad = [f"{m} imports {t}" for m, targets in GRAPH.items() if m.startswith(f"dabi_exp.{layer}")
           for t in targets if t == "dabi_exp.run" or t.startswith("dabi_exp.run.")]
    assert bad == []


def test_only_a_task_imports_itself_by_name():
    bad = []
    for m, targets in GRAPH.items():
        own = task_package(m)
        for t in targets:
            other = task_package(t)
            if other is not None and other != own:
                bad.append(f"{m} imports {t}")
    assert bad == []


def test_the_sim_engine_imports_no_task():
    bad = [f"{m} imports {t}" for m, targets in GRAPH.items() if m.startswith("dabi_exp.source.sim")
           for t in targets if task_package(t) is not None]
    assert bad == []


def test_a_checker_that_can_fail(tmp_path):
    """The rank rule flags an upward import (a formats module importing the run loop)."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from dabi_exp.run.pipeline import run_pipeline\n    from ..tasks.wipe import env\n")
    targets = {t for t in imports_of(bad, "dabi_exp.formats.bad") if existing(t)}
    assert {"dabi_exp.run.pipeline", "dabi_exp.tasks.wipe.env"} <= targets  # relative imports resolved
    assert max(rank(t) for t in targets) > rank("dabi_exp.formats.bad")
