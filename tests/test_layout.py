"""The layout the design names: only the apps (and __init__) at the package root, each also a
console script; the one config tree at the top level; the contract names kept through the move."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
APPS = {"train", "evaluate", "record", "table", "view", "probe", "convert", "serve"}


def test_only_the_apps_sit_at_the_package_root():
    modules = {p.stem for p in (REPO / "dabi_exp").glob("*.py")} - {"__init__"}
    assert modules == APPS
    assert not (REPO / "dabi_exp" / "conf").exists() and (REPO / "conf" / "config.yaml").is_file()


def test_every_app_is_a_console_script_of_the_same_function():
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert {name.removeprefix("dabi-") for name in scripts} == APPS
    for name, target in scripts.items():
        assert target == f"dabi_exp.{name.removeprefix('dabi-')}:main"


def test_contract_names_survive_the_move():
    import dabi_exp.formats.recording as formats
    from dabi_exp.recording import RecordingError, load_dataset, load_episode, save_episode
    from dabi_exp.tasks import TaskEnv
    from dabi_exp.tasks.seam import TaskEnv as seam_env

    assert RecordingError is formats.RecordingError and issubclass(RecordingError, ValueError)
    assert (load_episode, load_dataset, save_episode) == (formats.load_episode, formats.load_dataset,
                                                          formats.save_episode)
    assert TaskEnv is seam_env
