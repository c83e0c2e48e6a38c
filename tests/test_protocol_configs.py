"""table2_act / table2_equal compose into the protocols they claim, and bad protocol keys fail at start."""

import pytest

from dabi_exp.run.pipeline import check_config

from test_configs import make_cfg  # the real configs, composed as the app does


def test_table2_act_is_acts_protocol():
    cfg = make_cfg(["experiment=table2_act"])
    assert cfg.data.split == "copies" and cfg.data.val_fraction == 0.2 and cfg.data.sampling == "episodes"
    assert cfg.trainer.budget == "epochs" and cfg.trainer.epochs >= 1
    assert cfg.trainer.check_val_every_n_epoch == 1 and cfg.trainer.val_check_interval is None
    assert cfg.eval.checkpoint == "best_val" and cfg.schedule.name == "constant"
    assert cfg.trainer.epochs == 300  # 320 copies of 40 demos, 40 steps an epoch: 12000 steps (PLAN.md)
    check_config(cfg)


def test_table2_equal_is_the_clean_protocol():
    cfg = make_cfg(["experiment=table2_equal"])
    assert cfg.data.val_fraction == 0.0 and cfg.data.split == "episodes" and cfg.data.sampling == "frames"
    assert cfg.trainer.budget == "steps" and cfg.eval.checkpoint == "last"
    assert cfg.trainer.max_steps == 12000 and list(cfg.eval.curve_steps) == []
    check_config(cfg)


@pytest.mark.parametrize("protocol", ["table2_act", "table2_equal"])
def test_both_protocols_run_the_second_studys_plan(protocol):
    """docs/results/study/PLAN.md: the calibrated setting, 72 trials, the primary three methods
    first (a seed's part --methods downsample forward dabi replay leaves only noise out)."""
    cfg = make_cfg([f"experiment={protocol}"])
    assert cfg.source.scene.gripper_cam_tilt_deg == 20.0 and cfg.source.image.height == 48
    assert cfg.model.image_tokens == "keypoints" and cfg.eval.trials == 9  # 8 objects x 9 = 72 trials
    assert cfg.hydra.sweeper.params.augment.split(",") == ["downsample", "forward", "dabi", "replay", "noise"]


@pytest.mark.parametrize("override, key", [
    ("trainer.budget=flops", "trainer.budget"),
    ("+trainer.epochs=0", "trainer.epochs"),
    ("data.sampling=copies", "data.sampling"),
    ("data.split=frames", "data.split"),
    ("schedule.name=linear", "schedule.name"),
    ("eval.checkpoint=best", "eval.checkpoint"),
    ("eval.curve_steps=[0]", "eval.curve_steps"),
])
def test_bad_protocol_keys_fail_at_start(override, key):
    cfg = make_cfg([override.replace("+trainer.epochs", "trainer.epochs")])
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        check_config(cfg)


def test_best_val_without_validation_fails_at_start():
    with pytest.raises(ValueError, match="best_val needs a validation set"):
        check_config(make_cfg(["eval.checkpoint=best_val", "data.val_fraction=0"]))


def test_budget_keys_recorded_in_the_noise_and_schedule_choices():
    cfg = make_cfg(["augment=noise", "schedule=warmup_cosine", "schedule.ema_decay=0.999"])
    assert cfg.augment._target_ == "dabi_exp.augment.Noise" and cfg.augment.seed == cfg.seed
    assert cfg.schedule.warmup_steps > 0
    check_config(cfg)
