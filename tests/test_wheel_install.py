"""The built wheel carries the one config tree (the top-level conf/) and runs the apps from an
empty directory, as `python -m dabi_exp.<app>` and as the `dabi-*` console scripts."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"  # a clean copy: no build/ or egg-info of earlier builds can leak into the wheel
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info", "build", ".pytest_cache")
    for name in ("dabi_exp", "conf"):
        shutil.copytree(REPO / name, src / name, ignore=skip)
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy2(REPO / name, src / name)
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                            "-w", str(tmp / "dist"), str(src)], capture_output=True, text=True, timeout=600)
    if build.returncode != 0:
        pytest.fail(build.stderr[-3000:])
    wheel = next((tmp / "dist").glob("dabi_exp-*.whl"))
    target = tmp / "site"
    inst = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target),
                           str(wheel)], capture_output=True, text=True, timeout=600)
    if inst.returncode != 0:
        pytest.fail(inst.stderr[-3000:])
    empty = tmp / "empty"
    empty.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}  # before this checkout's (editable) install
    return target, empty, env


def test_the_wheel_holds_every_config_of_the_tree(installed):
    target, _, _ = installed
    tree = sorted(p.relative_to(REPO / "conf").as_posix() for p in (REPO / "conf").rglob("*.yaml"))
    shipped = sorted(p.relative_to(target / "dabi_exp" / "conf").as_posix()
                     for p in (target / "dabi_exp" / "conf").rglob("*.yaml"))
    assert shipped == tree and "config.yaml" in tree


@pytest.mark.parametrize("command", [[sys.executable, "-m", "dabi_exp.train"], ["dabi-train"]])
def test_train_composes_from_an_empty_directory(installed, command):
    target, empty, env = installed
    if command[0] == "dabi-train":
        command = [str(target / "bin" / "dabi-train")]
    run = subprocess.run([*command, "--cfg", "job", "experiment=table2_smoke"], cwd=empty, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "max_steps" in run.stdout and "put_in_drawer" in run.stdout
    where = subprocess.run([sys.executable, "-c", "import dabi_exp, dabi_exp.util.config_dir as c; "
                            "print(dabi_exp.__file__); print(c.CONF_DIR)"], cwd=empty, env=env,
                           capture_output=True, text=True, timeout=120)
    module, conf = where.stdout.split()
    assert module.startswith(str(target)) and conf == str(target / "dabi_exp" / "conf")
    assert list(empty.iterdir()) == []  # --cfg job writes nothing
