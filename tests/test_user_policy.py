"""A user's policy from their own package and config dir, like a user's augmenter: one
PolicyModule class and one conf/model/<name>.yaml naming it as _target_, nothing changed in
dabi_exp. The pipeline trains it, the checkpoint records its class, load_policy brings it back,
and the evaluation rolls it out (in the toy task's env, so no sim is needed)."""

import json
import sys
import textwrap

import pytest
import torch
from test_user_task import TOY_ENV, TOY_TASK

LINEAR_POLICY = '''
import torch
from dabi_exp.policy import PolicyModule

class LinearPolicy(PolicyModule):
    """Actions as a linear function of the follower state (no images)."""

    def __init__(self, config, camera_names, image_shape, stats=None):
        super().__init__()
        self.config = dict(config)
        self.camera_names, self.image_shape = list(camera_names), tuple(image_shape)
        self.chunk_size, self.state_dim, self.action_dim = int(config["chunk_size"]), 15, 15
        self.save_hyperparameters({"config": self.config, "camera_names": self.camera_names,
                                   "image_shape": list(self.image_shape), **self.checkpoint_hparams(config)})
        self.net = torch.nn.Linear(15, self.chunk_size * 15)

    @classmethod
    def parse_config(cls, model_cfg, check_files=True):
        cfg = {k: v for k, v in model_cfg.items() if k != "name"}
        if not isinstance(cfg.get("chunk_size"), int) or cfg["chunk_size"] < 1:
            raise ValueError(f"model.chunk_size must be an integer >= 1, got {cfg.get('chunk_size')!r}")
        return cfg

    @classmethod
    def from_checkpoint_hparams(cls, hparams):
        return cls(hparams["config"], hparams["camera_names"], hparams["image_shape"])

    def _loss(self, batch):
        pred = self.net(batch["state"].float()).view(-1, self.chunk_size, 15)
        return ((pred - batch["actions"].float()) ** 2).mean()

    def training_step(self, batch, batch_idx):
        loss = self._loss(batch)
        self.log("train/loss", loss, batch_size=batch["state"].shape[0])
        return loss

    def validation_step(self, batch, batch_idx):
        loss = self._loss(batch)
        self.log("val/loss", loss, batch_size=batch["state"].shape[0])
        return loss

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=self.config["lr"])

    @torch.no_grad()
    def predict_actions(self, images, state):
        return self.net(state.float()).view(-1, self.chunk_size, 15)
'''


@pytest.fixture
def user_plugins(tmp_path, monkeypatch):
    pkg = tmp_path / "userpkg"
    pkg.mkdir()
    (pkg / "toy_tasks.py").write_text(textwrap.dedent(TOY_ENV))
    (pkg / "toy_policies.py").write_text(textwrap.dedent(LINEAR_POLICY))
    monkeypatch.syspath_prepend(str(pkg))
    conf = tmp_path / "user_conf"
    (conf / "task").mkdir(parents=True)
    (conf / "task" / "reach.yaml").write_text(TOY_TASK)
    (conf / "model").mkdir()
    (conf / "model" / "linear.yaml").write_text("_target_: toy_policies.LinearPolicy\nchunk_size: 4\nlr: 0.01\n")
    yield conf
    for name in ("toy_tasks", "toy_policies"):
        sys.modules.pop(name, None)


def compose(conf, overrides):
    from dabi_exp.util.config_dir import compose_config

    return compose_config(overrides=[f"hydra.searchpath=[file://{conf}]", *overrides])


def test_user_policy_trains_loads_and_is_evaluated(tmp_path, user_plugins):
    from dabi_exp.run.pipeline import run_pipeline
    from dabi_exp.policy import InferencePolicy, load_policy
    from dabi_exp.source.synthetic import write_synthetic_dataset

    rec = write_synthetic_dataset(tmp_path / "rec", n_episodes=2, duration=1.0, image_shape=(48, 64))
    cfg = compose(user_plugins, [
        "task=reach", "model=linear", "source=real", f"source.root={rec}", f"cache_dir={tmp_path / 'cache'}",
        "augment=dabi", "method=dabi", "trainer.max_steps=3", "trainer.val_check_interval=3",
        "trainer.limit_val_batches=2", "data.val_fraction=0.5", "eval.objects=null", "eval.trials=1", "eval.max_seconds=0.1",
        "threads=1",
    ])
    run = tmp_path / "run"
    results = run_pipeline(cfg, run)
    assert results["task"] == "reach" and len(results["objects"]) == 2

    ckpt = run / "checkpoints" / "last.ckpt"
    hp = torch.load(ckpt, map_location="cpu", weights_only=True)["hyper_parameters"]
    assert hp["policy_class"] == "toy_policies.LinearPolicy"
    policy = load_policy(ckpt)
    assert isinstance(policy, InferencePolicy) and type(policy.module).__name__ == "LinearPolicy"
    assert policy.chunk_size == 4 and policy.camera_names == ["overhead", "gripper"]
    saved = json.loads((run / "eval" / "results.json").read_text())
    assert saved["stages"] == ["reach", "hold"]


def test_model_target_must_be_a_policy_module_and_is_checked_first(user_plugins):
    from dabi_exp.run.pipeline import check_config

    cfg = compose(user_plugins, ["model=linear", "model._target_=collections.OrderedDict"])
    with pytest.raises(ValueError, match=r"model\._target_='collections\.OrderedDict'.*not a subclass of "
                                         r"dabi_exp\.policy\.plugin\.PolicyModule"):
        check_config(cfg)
    with pytest.raises(ValueError, match=r"model\.chunk_size must be an integer >= 1, got 0"):
        check_config(compose(user_plugins, ["model=linear", "model.chunk_size=0"]))


def test_batch_size_is_a_data_setting():
    from dabi_exp.util.config_dir import compose_config
    from dabi_exp.run.pipeline import check_config

    cfg = compose_config(overrides=["data.batch_size=16"])
    assert cfg.data.batch_size == 16 and "batch_size" not in cfg.model
    with pytest.raises(ValueError, match=r"model\.batch_size: the batch size is a data setting now; set "
                                         r"data\.batch_size=4"):
        check_config(compose_config(overrides=["+model.batch_size=4"]))
