"""A run dir that already holds a run: skipped, resumed or refused (naming the keys)."""

import json

import pytest
from omegaconf import OmegaConf

from dabi_exp.run.pipeline import write_resolved_config
from dabi_exp.run.run_state import FRESH, RESUME, SKIP, config_differences, plan_run

from test_configs import make_cfg


def _job(overrides=()):
    cfg = make_cfg(["augment=dabi", *overrides])
    OmegaConf.update(cfg, "cache_dir", "/tmp/cache")  # ${hydra:runtime.cwd} needs a running app
    cfg = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    del cfg["hydra"]
    cfg.method = "dabi" if "augment=forward" not in overrides else "forward"
    return cfg


def _finish(run):
    (run / "eval").mkdir(parents=True)
    (run / "eval" / "results.json").write_text(json.dumps({"method": "dabi", "seed": 0, "objects": []}))


def test_an_empty_dir_starts_fresh(tmp_path):
    assert plan_run(_job(), tmp_path) == FRESH


def test_same_config_with_results_is_skipped_and_without_is_resumed(tmp_path):
    write_resolved_config(_job(), tmp_path)
    assert plan_run(_job(), tmp_path) == RESUME
    _finish(tmp_path)
    assert plan_run(_job(), tmp_path) == SKIP
    assert plan_run(_job(["threads=1", "data.num_workers=0"]), tmp_path) == SKIP  # how, not what


def test_longer_training_or_other_eval_resumes_instead_of_skipping(tmp_path):
    write_resolved_config(_job(), tmp_path)
    _finish(tmp_path)
    assert plan_run(_job(["trainer.max_steps=4000"]), tmp_path) == RESUME
    assert plan_run(_job(["eval.trials=2"]), tmp_path) == RESUME


def test_resume_with_another_method_is_refused_naming_the_keys(tmp_path):
    write_resolved_config(_job(), tmp_path)
    with pytest.raises(ValueError, match=r"holds another experiment: .*augment._target_: "
                                         r"'dabi_exp.augment.Dabi' -> 'dabi_exp.augment.Forward'.*method: 'dabi' -> 'forward'"):
        plan_run(_job(["augment=forward", "resume=true"]), tmp_path)
    with pytest.raises(ValueError, match=r"seed: 0 -> 3"):
        plan_run(_job(["seed=3"]), tmp_path)


def test_resume_false_always_starts_fresh(tmp_path):
    write_resolved_config(_job(), tmp_path)
    _finish(tmp_path)
    assert plan_run(_job(["resume=false", "seed=3"]), tmp_path) == FRESH


def test_bad_resume_value_names_the_key(tmp_path):
    with pytest.raises(ValueError, match="resume must be auto, true or false, got 'maybe'"):
        plan_run(_job(["resume=maybe"]), tmp_path)


def test_keys_added_by_a_code_update_are_said_not_refused(tmp_path, caplog):
    import logging

    import yaml

    write_resolved_config(_job(), tmp_path)
    saved = yaml.safe_load((tmp_path / "config_resolved.yaml").read_text())
    del saved["data"]["split_seed"]  # as if the run predates that option
    (tmp_path / "config_resolved.yaml").write_text(yaml.safe_dump(saved))
    with caplog.at_level(logging.WARNING):
        assert plan_run(_job(), tmp_path) == RESUME
    assert "data.split_seed: (absent) -> 1234" in caplog.text


def test_differences_name_added_and_removed_keys():
    assert config_differences({"a": {"b": 1}}, {"a": {"b": 1, "c": 2}}) == ["a.c: (absent) -> 2"]
    assert config_differences({"a": 1, "x": 1}, {"a": 1}, ignore=("x",)) == []


def test_the_training_record_in_config_resolved_is_not_configuration(tmp_path):
    import yaml

    write_resolved_config(_job(), tmp_path)
    saved = yaml.safe_load((tmp_path / "config_resolved.yaml").read_text())
    saved["training_run"] = {"optimizer_steps": 2000, "epochs_run": 1}  # as record_training_run adds
    (tmp_path / "config_resolved.yaml").write_text(yaml.safe_dump(saved))
    assert plan_run(_job(), tmp_path) == RESUME
    _finish(tmp_path)
    assert plan_run(_job(), tmp_path) == SKIP
    assert plan_run(_job(["trainer.epochs=5"]), tmp_path) == RESUME  # more epochs: train on
    with pytest.raises(ValueError, match=r"trainer.budget: 'steps' -> 'epochs'"):
        plan_run(_job(["trainer.budget=epochs", "trainer.epochs=5"]), tmp_path)


def test_a_job_restored_from_the_study_archive_is_skipped(tmp_path):
    """A fresh clone has the study archive, not outputs/: the archived records of a finished job,
    put back by restore_jobs, are enough for the rerun sweep to skip it."""
    from dabi_exp.study.archive import archive_jobs, restore_jobs

    cfg = _job()
    run = tmp_path / "sweep" / "dabi_s0_2"
    write_resolved_config(cfg, run)
    _finish(run)
    (run / "checkpoints").mkdir()
    (run / "checkpoints" / "last.ckpt").write_bytes(b"\0" * 64)
    (run / ".hydra").mkdir()
    (run / ".hydra" / "overrides.yaml").write_text("- augment=dabi\n")
    archive_jobs(tmp_path / "sweep", tmp_path / "archive")
    fresh = tmp_path / "fresh_sweep"
    assert plan_run(cfg, fresh / "dabi_s0_2") == FRESH
    restore_jobs(tmp_path / "archive", fresh)
    assert plan_run(cfg, fresh / "dabi_s0_2") == SKIP
    # a job of another experiment restored under the same name is still refused, not skipped
    with pytest.raises(ValueError, match="holds another experiment"):
        plan_run(_job(["augment=forward"]), fresh / "dabi_s0_2")


def test_the_checkpoint_cadence_is_how_not_what(tmp_path):
    # resume is bit-exact, so a rerun may checkpoint more or less often and still skip or resume
    write_resolved_config(_job(), tmp_path)
    _finish(tmp_path)
    assert plan_run(_job(["trainer.checkpoint_every_n_steps=100"]), tmp_path) == SKIP


def test_a_run_dir_from_before_put_in_drawer_moved_still_resumes(tmp_path):
    """Its saved config names the task's old paths (dabi_exp.source.sim.*): the same experiment."""
    import yaml

    from dabi_exp.run.run_state import CONFIG_NAME
    from dabi_exp.tasks.seam import MOVED_PATHS

    cfg = _job()
    older = OmegaConf.to_container(cfg, resolve=True)
    old_paths = {new: old for old, new in MOVED_PATHS.items()}
    older["task"]["env"]["_target_"] = old_paths[older["task"]["env"]["_target_"]]
    older["task"]["sim"] = {k: old_paths[v] for k, v in older["task"]["sim"].items()}
    (tmp_path / CONFIG_NAME).write_text(yaml.safe_dump(older))
    assert plan_run(cfg, tmp_path) == RESUME
    older["task"]["env"]["_target_"] = "my_pkg.OtherEnv"  # a real difference is still one
    (tmp_path / CONFIG_NAME).write_text(yaml.safe_dump(older))
    with pytest.raises(ValueError, match="task.env._target_"):
        plan_run(cfg, tmp_path)
