"""The real configs compose, with CPU-sized overrides, and bad choices fail at start."""


import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.run.pipeline import build_augmenter, check_config

CONF = str(CONF_DIR)


def make_cfg(overrides=(), name="config"):
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(name, overrides=list(overrides), return_hydra_config=True)
    OmegaConf.set_readonly(cfg.hydra, False)
    return cfg


@pytest.mark.parametrize("method,cls", [("downsample", "Downsample"), ("forward", "Forward"),
                                        ("dabi", "Dabi"), ("nearest", "Nearest"),
                                        ("replay", "BlindReplay")])
def test_every_augment_choice_builds(method, cls):
    cfg = make_cfg([f"augment={method}"])
    assert type(build_augmenter(cfg.augment)).__name__ == cls


@pytest.mark.parametrize("experiment, methods", [
    ("table2_smoke", "downsample,forward,dabi,replay"),
    ("table2_quick", "downsample,dabi,replay"),  # 2 cores, under 30 min: the baseline and DABI
    ("table2_paper", "downsample,forward,dabi,replay"),
])
def test_experiments_compose(experiment, methods):
    cfg = make_cfg([f"experiment={experiment}"])
    assert cfg.trainer.max_steps > 0 and cfg.eval.trials >= 1
    # every sweep yields the blind-replay floor beside the methods
    assert cfg.hydra.sweeper.params.augment == methods
    assert cfg.data.chunk_size == cfg.model.chunk_size


def test_window_parameters_flow_into_the_augmenter():
    aug = build_augmenter(make_cfg(["augment=dabi", "window.copies=5", "window.stride=2",
                                    "window.extra=before"]).augment)
    assert (aug.copies, aug.stride, aug.extra) == (5, 2, "before")


@pytest.mark.parametrize("overrides,match", [
    (["window.copies=0"], "window.copies must be >= 1"),
    (["window.ratio=2.5"], "augment=nearest"),
    (["window.extra=middle"], "window.extra"),
    (["eval.objects=[foam_ball,teapot]"], "eval.objects: unknown object"),
    (["eval.trials=0"], "eval.trials"),
    (["eval.placement_seed=-1"], "eval.placement_seed"),
    (["eval.placement_range=0"], "eval.placement_range"),
    (["source.kind=video"], "source.kind"),
    (["model.chunk_size=0"], "model.chunk_size"),
    (["model.backbone.name=vgg"], "model.backbone.name"),
    (["model.backbone.name=resnet18", "model.backbone.weights=/no/such/resnet18.pth"], "model.backbone.weights"),
    (["+trainer.callbacks=[]"], "trainer.callbacks"),
    (["trainer.val_check_interval=0"], r"trainer.val_check_interval must be an integer >= 1, got 0"),
    (["trainer.val_check_interval=1.5"], r"trainer.val_check_interval must be a number in \(0.0, 1.0\]"),
    (["+trainer.max_step=10"], r"unknown trainer config key\(s\): trainer.max_step \(did you mean trainer.max_steps\?\)"),
    (["trainer.log_every_n_steps=0"], "trainer.log_every_n_steps"),
    (["trainer._target_=builtins.dict"], "trainer._target_='builtins.dict' is a class builtins.dict, not a subclass"),
    (["seed=abc"], "seed must be an integer in .*got 'abc'"),
    (["seed=-1"], "seed must be an integer in"),
    (["threads=abc"], "threads must be an integer >= 1 or 'auto', got 'abc'"),
    (["threads=0"], "threads must be"),
    (["window.stride=100"], r"window.stride=100 with window.copies=auto .* one camera period"),
    (["augment=forward", "window.copies=5", "window.stride=3"], r"window.stride <= 2"),
])
def test_bad_config_fails_before_any_work(overrides, match):  # each message names the key
    with pytest.raises(ValueError, match=match):
        check_config(make_cfg(overrides))


def test_unknown_method_is_a_hydra_error_listing_the_options():
    from hydra.errors import MissingConfigException

    with pytest.raises(MissingConfigException, match="augment"):
        make_cfg(["augment=bogus"])


def test_replay_choice_trains_nothing_and_methods_do():
    assert build_augmenter(make_cfg(["augment=replay"]).augment).trains_policy is False
    assert getattr(build_augmenter(make_cfg(["augment=dabi"]).augment), "trains_policy", True)


def test_sim_fixed_is_the_scene_before_variation():
    fixed, varied = make_cfg(["source=sim_fixed"]).source, make_cfg([]).source
    assert fixed.scene.cabinet_jitter == 0 and fixed.scene.object_jitter == 0.01
    assert dict(fixed.camera) == {"latency_s": 0.0, "jitter_s": 0.0, "drop_prob": 0.0}
    assert fixed.operator.pause_prob == 0 and list(fixed.operator.speed_range) == [1.0, 1.0]
    assert varied.scene.cabinet_jitter > 0 and varied.camera.latency_s > 0
    # everything else is the same sim
    assert fixed.control == varied.control and fixed.image == varied.image and fixed.kind == "sim"


@pytest.mark.parametrize("experiment", ["table2_smoke", "table2_quick", "table2_equal", "table2_act",
                                        "calibrate_see", "wipe_see"])
def test_dabi_jobs_sets_the_parallel_jobs_of_every_local_experiment(experiment, monkeypatch):
    monkeypatch.delenv("DABI_JOBS", raising=False)
    assert make_cfg([f"experiment={experiment}"]).hydra.launcher.n_jobs == 2  # one job per core here
    monkeypatch.setenv("DABI_JOBS", "1")  # run_study seeds side by side, one job each
    assert make_cfg([f"experiment={experiment}"]).hydra.launcher.n_jobs == 1
