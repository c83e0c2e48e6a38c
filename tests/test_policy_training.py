"""Training: overfitting, train_policy outputs (metrics.csv, checkpoints), resume, determinism,
checkpoint round-trip to load_policy."""


import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.util.config_dir import CONF_DIR, compose_config
from dabi_exp.policy import BiActLightningModule, load_policy, train_policy
from dabi_exp.policy.synthetic import SyntheticChunkDataset, SyntheticDataModule

TINY = {"chunk_size": 5, "lr": 1e-3, "hidden_dim": 32, "dim_feedforward": 64, "enc_layers": 1,
            "dec_layers": 1, "style_enc_layers": 1, "nheads": 4, "dropout": 0.0, "kl_weight": 1.0,
            "backbone": {"name": "small_cnn", "channels": [8, 16], "lr": 1e-3}}


@pytest.fixture(autouse=True)
def _restore_torch_determinism():
    # trainer.deterministic=True flips a process-wide torch flag; don't leak it into other tests.
    before = torch.are_deterministic_algorithms_enabled()
    yield
    torch.use_deterministic_algorithms(before)


def make_cfg(max_steps=6, seed=0, **trainer_over):
    tr = compose_config(overrides=["trainer=cpu"]).trainer
    OmegaConf.set_struct(tr, False)  # tests add keys the real config lacks
    tr.max_steps = max_steps
    tr.val_check_interval = 3
    tr.log_every_n_steps = 1
    tr.enable_progress_bar = False
    tr.deterministic = True
    tr.limit_val_batches = 2
    for k, v in trainer_over.items():
        tr[k] = v
    return OmegaConf.create({"seed": seed, "model": TINY, "trainer": tr})


def test_tiny_model_overfits_small_dataset():
    torch.manual_seed(0)
    ds = SyntheticChunkDataset(n=8, chunk_size=5, image_shape=(16, 16))
    cfg = {**TINY, "lr": 3e-3, "kl_weight": 0.01, "backbone": {**TINY["backbone"], "lr": 3e-3}}
    module = BiActLightningModule(cfg, ds.camera_names, ds.image_shape,
                                  stats=ds.normalization_stats())
    batch = {k: torch.stack([ds[i][k] for i in range(len(ds))]) for k in ds[0]}
    opt = module.configure_optimizers()
    module.train()
    first = None
    for _ in range(150):
        out = module.compute_loss(batch)
        opt.zero_grad()
        out["loss"].backward()
        opt.step()
        first = first if first is not None else out["loss"].item()
    module.eval()
    final = module.compute_loss(batch)["loss"].item()
    assert final < 0.1 * first, (first, final)


def test_train_policy_writes_contract_files(tmp_path):
    (tmp_path / "config_resolved.yaml").write_text("x: 1\n")  # the app writes this first
    last = train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=6)), SyntheticDataModule(), tmp_path)
    assert last == tmp_path / "checkpoints" / "last.ckpt" and last.is_file()
    assert list((tmp_path / "checkpoints").glob("best-*.ckpt"))  # val set -> best by val/loss
    assert (tmp_path / "config_resolved.yaml").read_text() == "x: 1\n"
    metrics = (tmp_path / "metrics.csv").read_text().splitlines()
    header = metrics[0].split(",")
    assert {"step", "train/loss", "train/l1", "train/kl", "val/loss", "val/l1", "val/kl"} <= set(header)
    assert not list(tmp_path.glob("**/version_*")) and not list(tmp_path.glob("lightning_logs"))
    ckpt = torch.load(last, map_location="cpu", weights_only=False)
    assert ckpt["global_step"] == 6
    assert "normalizer.action_std" in ckpt["state_dict"]


def test_train_policy_without_val_set_and_resume(tmp_path):
    dm = SyntheticDataModule(n_val=0)
    last = train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=4)), dm, tmp_path)
    assert not list((tmp_path / "checkpoints").glob("best-*.ckpt"))
    rows_before = (tmp_path / "metrics.csv").read_text().splitlines()
    last = train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=7)), SyntheticDataModule(n_val=0), tmp_path, resume=True)
    assert torch.load(last, map_location="cpu", weights_only=False)["global_step"] == 7
    rows_after = (tmp_path / "metrics.csv").read_text().splitlines()
    assert rows_after[: len(rows_before)] == rows_before and len(rows_after) > len(rows_before)
    steps = [int(r.split(",")[0]) for r in rows_after[1:]]
    assert steps == sorted(steps) and len(set(steps)) == len(steps)


def test_training_is_deterministic_for_a_seed(tmp_path):
    a = torch.load(train_policy(TrainingPlan.from_cfg(make_cfg(seed=5)), SyntheticDataModule(), tmp_path / "a"),
                   map_location="cpu", weights_only=False)["state_dict"]
    b = torch.load(train_policy(TrainingPlan.from_cfg(make_cfg(seed=5)), SyntheticDataModule(), tmp_path / "b"),
                   map_location="cpu", weights_only=False)["state_dict"]
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    c = torch.load(train_policy(TrainingPlan.from_cfg(make_cfg(seed=6)), SyntheticDataModule(), tmp_path / "c"),
                   map_location="cpu", weights_only=False)["state_dict"]
    assert not torch.equal(a["model.action_head.weight"], c["model.action_head.weight"])


def test_checkpoint_round_trip_identical_predictions(tmp_path):
    import lightning.pytorch as pl

    dm = SyntheticDataModule(n_val=0)
    module = BiActLightningModule(TINY, dm.camera_names, dm.image_shape, stats=dm.stats)
    trainer = pl.Trainer(max_steps=3, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                         enable_model_summary=False, limit_val_batches=0)
    trainer.fit(module, datamodule=dm)
    path = tmp_path / "m.ckpt"
    trainer.save_checkpoint(path)
    policy = load_policy(path)
    module.eval()
    item = dm.train_dataset[3]
    expected = module.predict_actions(item["images"][None], item["state"][None])[0].numpy()
    got = policy(item["images"].numpy(), item["state"].numpy())
    assert got.dtype == np.float32 and got.shape == (5, 15)
    np.testing.assert_array_equal(got, expected)
    # the normaliser came with the checkpoint
    np.testing.assert_allclose(policy.module.normalizer.action_mean.numpy(), dm.stats["action_mean"], rtol=1e-6)
    assert policy.camera_names == dm.camera_names and policy.image_shape == dm.image_shape
    assert policy.chunk_size == 5


@pytest.mark.parametrize("override, key", [
    ({"max_steps": 0}, "trainer.max_steps"),
    ({"callbacks": []}, "trainer.callbacks"),
])
def test_trainer_config_validation(tmp_path, override, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        train_policy(TrainingPlan.from_cfg(make_cfg(**override)), SyntheticDataModule(), tmp_path)


def test_bad_model_config_fails_before_training(tmp_path):
    cfg = make_cfg()
    cfg.model.backbone.name = "resnet50"
    with pytest.raises(ValueError, match=r"model\.backbone\.name"):
        train_policy(TrainingPlan.from_cfg(cfg), SyntheticDataModule(), tmp_path)
    assert not (tmp_path / "checkpoints").exists()


def test_train_policy_on_the_real_datamodule(tmp_path):
    from dabi_exp.augment import Dabi
    from dabi_exp.data import DabiDataModule
    from dabi_exp.source.synthetic import synthetic_episode

    episodes = [synthetic_episode(duration=0.3, image_shape=(24, 32), seed=i) for i in range(3)]
    dm = DabiDataModule(episodes, Dabi(), chunk_size=TINY["chunk_size"], batch_size=4, val_fraction=0.34)
    last = train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=4)), dm, tmp_path)
    policy = load_policy(last)
    assert policy.camera_names == ["overhead", "gripper"] and policy.image_shape == (24, 32)
    item = dm.val_dataset[0]
    assert policy(item["images"], item["state"]).shape == (5, 15)
    np.testing.assert_allclose(policy.module.normalizer.state_mean.numpy(), dm.stats["state_mean"])


def test_bf16_mixed_precision_trains_on_cpu(tmp_path):
    last = train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=2, precision="bf16-mixed", deterministic=False)),
                        SyntheticDataModule(n_val=0), tmp_path)
    sd = torch.load(last, map_location="cpu", weights_only=False)["state_dict"]
    assert sd["model.action_head.weight"].dtype == torch.float32  # weights stay fp32 (autocast only)
    assert all(torch.isfinite(v).all() for v in sd.values() if v.is_floating_point())


def test_real_config_groups_compose_and_validate():
    from hydra import compose, initialize_config_dir

    from dabi_exp.policy import BiActConfig
    from dabi_exp.policy.training import validate_trainer_cfg

    conf = str(CONF_DIR)
    with initialize_config_dir(config_dir=conf, version_base="1.3"):
        for model in ("bi_act", "bi_act_small"):
            for trainer in ("cpu", "gpu", "ddp"):
                cfg = compose(overrides=[f"+model={model}", f"+trainer={trainer}"])
                mc = BiActConfig.from_cfg(cfg.model)
                tc = validate_trainer_cfg(cfg.trainer)
                assert tc["max_steps"] > 0 and mc.chunk_size >= 1
                assert {"_target_", "chunk_size", "lr"} <= set(cfg.model) and "batch_size" not in cfg.model
                assert {"name", "weights"} <= set(cfg.model.backbone)
