"""model.backbone.pretrain=spatial_autoencoder, the frozen self-supervised encoder (issue 62):
off is the model without the option bit for bit; on, the job pretrains the encoder on its own
training frames (no label), freezes it, caches every frame's points once and trains on them, the
checkpoint's policy computes the same points from images at inference, a resumed fit takes the
frozen encoder from its checkpoint, and bad settings are refused by name."""

import json

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from dabi_exp.augment import Downsample
from dabi_exp.data import DabiDataModule
from dabi_exp.data.augmented_dataset import AugmentedDataset
from dabi_exp.policy import BiActConfig, BiActLightningModule, load_policy, train_policy
from dabi_exp.policy.spatial_autoencoder import frame_keypoints, pretrain_spatial_autoencoder
from dabi_exp.policy.training import TrainingPlan
from dabi_exp.util.config_dir import compose_config

HW = (24, 32)
CAMS = ["overhead", "gripper"]
TINY = {"chunk_size": 5, "lr": 1e-3, "hidden_dim": 32, "dim_feedforward": 64, "enc_layers": 1,
        "dec_layers": 1, "style_enc_layers": 1, "nheads": 4, "dropout": 0.0, "kl_weight": 1.0,
        "image_tokens": "keypoints", "keypoints": 4,
        "backbone": {"name": "small_cnn", "channels": [8, 16], "lr": 1e-3}}
PRE = {"pretrain": "spatial_autoencoder", "pretrain_steps": 30, "pretrain_batch": 8}
STATS = {"state_mean": np.zeros(15, np.float32), "state_std": np.ones(15, np.float32),
         "action_mean": np.zeros(15, np.float32), "action_std": np.ones(15, np.float32)}


def tiny(**backbone):
    return {**TINY, "backbone": {**TINY["backbone"], **backbone}}


def _episodes(n=3):
    from dabi_exp.source.synthetic import synthetic_episode

    return [synthetic_episode(duration=0.3, image_shape=HW, seed=i) for i in range(n)]


def test_off_keeps_the_checkpoint_and_the_network_as_before():
    torch.manual_seed(0)
    plain = BiActLightningModule(BiActConfig.from_cfg(dict(TINY)), CAMS, HW, stats=STATS)
    torch.manual_seed(0)
    off = BiActLightningModule(BiActConfig.from_cfg(tiny(pretrain="none")), CAMS, HW, stats=STATS)
    assert dict(plain.hparams) == dict(off.hparams)
    assert not any(k in off.hparams["model_cfg"]["backbone"] for k in ("pretrain", "pretrain_steps"))
    assert list(plain.state_dict()) == list(off.state_dict())
    for (name, a), b in zip(plain.state_dict().items(), off.state_dict().values()):
        assert torch.equal(a, b), name
    assert off.prepare_training_data(None) is None  # nothing done, nothing drawn


def test_pretraining_learns_to_redraw_the_frames_and_freezes_the_encoder():
    module = BiActLightningModule(BiActConfig.from_cfg(tiny(**PRE)), CAMS, HW, stats=STATS)
    eps = _episodes(2)
    frames = {n: [ep.cameras[n].frames for ep in eps] for n in CAMS}
    torch.manual_seed(0)
    record = pretrain_spatial_autoencoder(module.model, frames, steps=150, batch=16, lr=3e-3, shift=1)
    assert record["last_loss"] < record["first_loss"]  # it learns from the frames alone
    assert not any(p.requires_grad for p in module.model.backbone.parameters())
    assert not any(p.requires_grad for p in module.model.sae_keypoints.parameters())
    points = frame_keypoints(module.model, eps[0].cameras["overhead"].frames)
    assert points.shape == (len(eps[0].cameras["overhead"].frames), 4, 2) and points.dtype == np.float32
    assert np.abs(points).max() <= 1.0


def test_the_dataset_serves_cached_points_in_place_of_images():
    eps = _episodes(2)
    ds = AugmentedDataset(eps, Downsample(ratio=10), 5)
    before = ds.batch([0, 3, len(ds) - 1])
    points = [{n: np.random.default_rng(i).random((len(ep.cameras[n].frames), 4, 2), dtype=np.float32)
               for n in CAMS} for i, ep in enumerate(eps)]
    ds.use_frame_points(points)
    item, gathered = ds[3], ds.batch([0, 3, len(ds) - 1])
    assert "images" not in item and "images" not in gathered
    e, _, i = ds.index[3]
    np.testing.assert_array_equal(item["image_points"][0].numpy(), points[e]["overhead"][ds.camera_frame[e]["overhead"][i]])
    assert torch.equal(gathered["image_points"][1], item["image_points"])
    for key in ("state", "actions", "is_pad"):  # the rest of the sample is unchanged
        assert torch.equal(gathered[key], before[key])
    with pytest.raises(ValueError, match="one row per frame"):
        ds.use_frame_points([{n: p[n][:-1] for n in CAMS} for p in points])


def _plan(max_steps=6):
    tr = compose_config(overrides=["trainer=cpu"]).trainer
    OmegaConf.set_struct(tr, False)
    tr.max_steps, tr.val_check_interval, tr.log_every_n_steps = max_steps, 3, 1
    tr.enable_progress_bar, tr.limit_val_batches = False, 1
    return TrainingPlan.from_cfg(OmegaConf.create({"seed": 0, "model": tiny(**PRE), "trainer": tr}))


def test_a_job_pretrains_caches_trains_and_serves_the_frozen_encoder(tmp_path):
    dm = DabiDataModule(_episodes(), Downsample(ratio=10), chunk_size=5, batch_size=4, val_fraction=0.0)
    last = train_policy(_plan(), dm, tmp_path)
    record = json.loads((tmp_path / "training.json").read_text())
    assert record["pretrain"]["method"] == "spatial_autoencoder" and record["pretrain"]["steps"] == 30
    assert record["pretrain"]["cache_frames"] == sum(len(ep.cameras[n].frames) for ep in dm.train_dataset.episodes
                                                     for n in CAMS)
    assert "image_points" in dm.train_dataset.batch([0])
    policy = load_policy(last)
    # at inference the checkpoint's frozen encoder computes from images the points training cached
    ep = dm.train_dataset.episodes[0]
    imgs = torch.from_numpy(np.stack([ep.cameras[n].frames[2] for n in CAMS])).permute(0, 3, 1, 2)
    np.testing.assert_allclose(policy.module.model.keypoints_of(imgs)[0].detach().numpy(),
                               dm.train_dataset.frame_points[0]["overhead"][2], atol=1e-5)
    assert policy(imgs, torch.zeros(15)).shape == (5, 15)
    # (so the encoder the checkpoint holds is the one that made the cache: it did not move in training)
    ckpt = torch.load(last, map_location="cpu", weights_only=True)["state_dict"]
    fresh = BiActLightningModule(BiActConfig.from_cfg(tiny(**PRE)), CAMS, HW, stats=STATS)
    dm2 = DabiDataModule(_episodes(), Downsample(ratio=10), chunk_size=5, batch_size=4, val_fraction=0.0)
    dm2.setup()
    # a resumed fit takes the encoder from the checkpoint and serves the same cache
    fresh.prepare_training_data(dm2, resume_from=last)
    for name, value in fresh.state_dict().items():
        if name.startswith(("model.backbone.", "model.sae_keypoints.")):
            assert torch.equal(value, ckpt[name]), name
    np.testing.assert_allclose(dm2.train_dataset.frame_points[1]["gripper"],
                               dm.train_dataset.frame_points[1]["gripper"], atol=1e-6)


@pytest.mark.parametrize("bad, match", [
    (tiny(pretrain="mae"), "model.backbone.pretrain must be one of"),
    (tiny(pretrain_steps=0), "model.backbone.pretrain_steps"),
    (tiny(pretrain_lr=-1.0), "model.backbone.pretrain_lr"),
    ({**tiny(**PRE), "image_shift": 2}, r"model.backbone.pretrain needs model.image_shift=0"),
    ({**tiny(**PRE), "image_tokens": "grid"}, r"model.backbone.pretrain needs model.image_tokens=keypoints"),
])
def test_bad_settings_are_refused_by_name(bad, match):
    with pytest.raises(ValueError, match=match):
        BiActConfig.from_cfg(bad)
