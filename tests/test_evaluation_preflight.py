"""A checkpoint that does not fit the env fails before the first rollout, naming what differs."""

from types import SimpleNamespace

import numpy as np
import pytest

from dabi_exp.evaluation.preflight import EvaluationSetupError, preflight


class Env:
    camera_names = ("overhead", "gripper")
    joint_limits = (-np.ones(5), np.ones(5))

    def __init__(self, shape=(48, 64), state_dim=15):
        self.shape, self.state_dim, self.resets = shape, state_dim, 0

    def reset(self, object_name, seed):
        self.resets += 1
        return SimpleNamespace(images={c: np.zeros((*self.shape, 3), np.uint8) for c in self.camera_names},
                               state=np.zeros(self.state_dim, np.float32), t=0.0)


class Policy:
    def __init__(self, cams=("overhead", "gripper"), shape=(48, 64), state_dim=15, action_dim=15, out=None):
        self.camera_names, self.image_shape, self.chunk_size = list(cams), shape, 4
        self.config = SimpleNamespace(state_dim=state_dim, action_dim=action_dim)
        self.out = out

    def __call__(self, images, state):
        return self.out if self.out is not None else np.zeros((4, 15), np.float32)


def test_a_fitting_checkpoint_passes():
    env = Env()
    preflight(env, Policy(), "foam_ball", 0)
    assert env.resets == 1


@pytest.mark.parametrize("env,policy,match", [
    (Env(shape=(96, 128)), Policy(), r"trained on 48x64 .* renders camera 'overhead' at 96x128: "
                                     r"set source.image.height=48 source.image.width=64"),
    (Env(), Policy(cams=("overhead", "wrist")), r"camera\(s\) \['wrist'\] missing"),
    (Env(), Policy(state_dim=14), "model.state_dim=14"),
    (Env(), Policy(action_dim=16), "model.action_dim=16"),
    (Env(state_dim=14), Policy(), r"state has shape \[14\]"),
    (Env(), Policy(out=np.zeros((4, 7), np.float32)), r"chunks of shape \[4, 7\]"),
])
def test_a_mismatch_fails_naming_it(env, policy, match):
    with pytest.raises(EvaluationSetupError, match=match):
        preflight(env, policy, "foam_ball", 0, checkpoint="ckpt")


def test_evaluate_checkpoint_refuses_frames_of_another_size(tmp_path):
    # the probe: a 24x32 checkpoint against a sim rendering 48x64 used to give 0 % and exit 0
    import lightning.pytorch as pl
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from dabi_exp.util.config_dir import CONF_DIR
    from dabi_exp.evaluation.evaluator import evaluate_checkpoint
    from dabi_exp.policy import BiActLightningModule
    from dabi_exp.policy.synthetic import SyntheticDataModule

    tiny = {"chunk_size": 4, "hidden_dim": 32, "dim_feedforward": 64, "enc_layers": 1,
            "dec_layers": 1, "style_enc_layers": 1, "nheads": 4, "backbone": {"name": "small_cnn", "channels": [8]}}
    dm = SyntheticDataModule(n_val=0, chunk_size=4, image_shape=(24, 32))
    module = BiActLightningModule(tiny, dm.camera_names, dm.image_shape, stats=dm.stats)
    trainer = pl.Trainer(max_steps=1, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                         enable_model_summary=False, limit_val_batches=0)
    trainer.fit(module, datamodule=dm)
    ckpt = tmp_path / "last.ckpt"
    trainer.save_checkpoint(ckpt)
    GlobalHydra.instance().clear()
    conf = CONF_DIR
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose("config", overrides=["source.image.height=48", "source.image.width=64",
                                           "eval.objects=[foam_ball]", "eval.trials=1"])
    with pytest.raises(EvaluationSetupError, match="trained on 24x32 .* at 48x64"):
        evaluate_checkpoint(ckpt, cfg.source, cfg.eval, tmp_path / "eval", method="dabi", seed=0)
    assert not (tmp_path / "eval" / "results.json").exists()
