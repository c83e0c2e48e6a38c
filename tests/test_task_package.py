"""Put-in-Drawer as a task package: run dirs written before the move still name the old paths and
still build, its demos keep their cache key, and the default task comes from the config."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from dabi_exp.source.prepare import source_hash
from dabi_exp.tasks.seam import MOVED_PATHS, Task, default_task, import_dotted, load_task
from dabi_exp.util.config_dir import CONF_DIR


def test_old_paths_in_saved_task_configs_resolve_to_the_package():
    from dabi_exp.tasks.put_in_drawer.env import PutInDrawerEnv
    from dabi_exp.tasks.put_in_drawer.recorder import record_sim_dataset

    assert import_dotted("dabi_exp.source.sim.env.PutInDrawerEnv", "task.env._target_") is PutInDrawerEnv
    assert import_dotted("dabi_exp.source.sim.recorder.record_sim_dataset", "task.sim.recorder") is record_sim_dataset
    for new in MOVED_PATHS.values():
        assert import_dotted(new, "x") is not None
    saved = OmegaConf.load(CONF_DIR / "task" / "put_in_drawer.yaml")  # as a run dir of last month saved it
    saved.env._target_ = "dabi_exp.source.sim.env.PutInDrawerEnv"
    saved.sim = {k: v.replace("dabi_exp.tasks.put_in_drawer.", "dabi_exp.source.sim.") for k, v in saved.sim.items()}
    task = Task.from_cfg(saved)
    assert task.env_class() is PutInDrawerEnv
    assert task.sim_hook("recorder") is record_sim_dataset


def test_put_in_drawer_demos_keep_their_cache_key_and_other_tasks_key_their_recorder():
    pid, wipe = load_task("put_in_drawer"), load_task("wipe")
    assert pid.recorder_cache_key is None
    saved = OmegaConf.load(CONF_DIR / "task" / "put_in_drawer.yaml")
    saved.sim.recorder = "dabi_exp.source.sim.recorder.record_sim_dataset"
    assert Task.from_cfg(saved).recorder_cache_key is None  # the path it had: the same key
    assert wipe.recorder_cache_key == "dabi_exp.tasks.wipe.recorder.record_wipe_dataset"
    source = OmegaConf.create({"kind": "sim", "seed": 0})
    assert source_hash(source, pid.recorder_cache_key) == source_hash(source)
    assert source_hash(source, wipe.recorder_cache_key) != source_hash(source)


def test_the_default_task_is_the_one_the_config_chooses(tmp_path, monkeypatch):
    assert default_task().name == "put_in_drawer"
    conf = tmp_path / "conf"
    (conf / "task").mkdir(parents=True)
    for name in ("put_in_drawer", "wipe"):
        (conf / "task" / f"{name}.yaml").write_text((CONF_DIR / "task" / f"{name}.yaml").read_text())
    (conf / "config.yaml").write_text("defaults:\n  - task: wipe\n  - _self_\n")
    monkeypatch.setattr("dabi_exp.util.config_dir.CONF_DIR", conf)
    assert default_task().name == "wipe"
    (conf / "config.yaml").write_text("defaults:\n  - _self_\n")
    with pytest.raises(ValueError, match="config.yaml: its defaults list chooses no task"):
        default_task()


def test_legacy_results_stages_are_put_in_drawer_s():
    from dabi_exp.formats.results import STAGES

    assert STAGES == load_task("put_in_drawer").stages



def test_the_packaged_config_names_the_package():
    saved_now = OmegaConf.load(CONF_DIR / "task" / "put_in_drawer.yaml")
    assert saved_now.env._target_ == "dabi_exp.tasks.put_in_drawer.env.PutInDrawerEnv"
    assert all(path.startswith("dabi_exp.tasks.put_in_drawer.") for path in saved_now.sim.values())
