"""The seeing options of Bi-ACT: keypoint tokens, random shift, state dropout / no state, CVAE off,
the auxiliary placement head and its labels; each option's off value leaves the model unchanged."""

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from dabi_exp.augment import Downsample
from dabi_exp.data.augmented_dataset import AugmentedDataset, episode_labels
from dabi_exp.policy import BiActConfig, BiActLightningModule
from dabi_exp.policy.bi_act import SpatialSoftmax
from dabi_exp.policy.training_inputs import random_shift
from dabi_exp.formats.recording import load_dataset

TINY = {"chunk_size": 5, "lr": 1e-3, "hidden_dim": 32, "dim_feedforward": 64, "enc_layers": 1,
        "dec_layers": 1, "style_enc_layers": 1, "nheads": 4, "dropout": 0.0, "kl_weight": 1.0,
        "backbone": {"name": "small_cnn", "channels": [8, 16], "lr": 1e-3}}
CAMS = ["overhead", "gripper"]
STATS = {"state_mean": np.zeros(15, np.float32), "state_std": np.ones(15, np.float32),
         "action_mean": np.zeros(15, np.float32), "action_std": np.ones(15, np.float32)}


def tiny(**over):
    return {**TINY, **over}


def batch(b=4, k=5, hw=(32, 48), seed=0, labels=0):
    g = torch.Generator().manual_seed(seed)
    out = {"images": torch.randint(0, 256, (b, 2, 3, *hw), dtype=torch.uint8, generator=g),
           "state": torch.randn(b, 15, generator=g), "actions": torch.randn(b, k, 15, generator=g),
           "is_pad": torch.zeros(b, k, dtype=torch.bool)}
    if labels:
        out["labels"] = torch.randn(b, labels, generator=g)
    return out


def test_off_values_build_the_original_model():
    plain = BiActLightningModule(tiny(), CAMS, (32, 48), stats=STATS)
    offs = BiActLightningModule(tiny(image_tokens="grid", image_shift=0, state_dropout=0.0, state_input=True,
                                     use_cvae=True, aux_weight=0.0), CAMS, (32, 48), stats=STATS)
    assert list(plain.state_dict()) == list(offs.state_dict())
    assert "aux_dim" not in plain.hparams
    torch.manual_seed(0)
    a = plain.compute_loss(batch())
    offs.load_state_dict(plain.state_dict())
    torch.manual_seed(0)
    b = offs.compute_loss(batch())
    assert torch.equal(a["loss"], b["loss"])


def test_spatial_softmax_finds_a_peak():
    ss = SpatialSoftmax(1, 1)
    with torch.no_grad():
        ss.score.weight.fill_(1.0)
        ss.score.bias.zero_()
        ss.log_temperature.fill_(-3.0)  # sharp
    feat = torch.zeros(1, 1, 5, 9)
    feat[0, 0, 4, 0] = 10.0  # bottom-left cell
    xy, pooled = ss(feat)
    assert xy.shape == (1, 1, 2) and pooled.shape == (1, 1, 1)
    assert xy[0, 0, 0].item() == pytest.approx(-1.0, abs=1e-3)
    assert xy[0, 0, 1].item() == pytest.approx(1.0, abs=1e-3)


def test_keypoint_tokens_shapes_and_features():
    module = BiActLightningModule(tiny(image_tokens="keypoints", keypoints=6), CAMS, (32, 48), stats=STATS)
    b = batch()
    tokens, pos = module.model.encode_images(b["images"])
    assert tokens.shape == (4, 2 * 6, 32) and pos.shape == (1, 12, 32)
    assert module.model.visual_features(b["images"]).shape == (4, 12 * 32 + 12 * 2)
    assert module.predict_actions(b["images"], b["state"]).shape == (4, 5, 15)


def test_random_shift_moves_content_within_the_pad():
    img = torch.zeros(6, 2, 3, 16, 16, dtype=torch.uint8)
    img[..., 8, 8] = 255
    torch.manual_seed(1)
    out = random_shift(img, 2)
    assert out.shape == img.shape and out.dtype == torch.uint8
    for i in range(6):
        for c in range(2):
            ys, xs = torch.nonzero(out[i, c, 0], as_tuple=True)
            assert len(ys) == 1 and abs(int(ys[0]) - 8) <= 2 and abs(int(xs[0]) - 8) <= 2
    assert not all(torch.equal(out[i], img[i]) for i in range(6))  # some image did move


def test_state_left_out_or_dropped_makes_the_state_irrelevant():
    b = batch()
    other = b["state"] + 5.0
    off = BiActLightningModule(tiny(state_input=False), CAMS, (32, 48), stats=STATS).eval()
    assert torch.equal(off.predict_actions(b["images"], b["state"]), off.predict_actions(b["images"], other))
    drop = BiActLightningModule(tiny(state_dropout=1.0), CAMS, (32, 48), stats=STATS).train()
    a = drop.model(b["images"], b["state"])[0]
    c = drop.model(b["images"], other)[0]
    assert torch.equal(a, c)  # every sample dropped while training
    drop.eval()  # at inference the state is always given
    assert not torch.equal(drop.predict_actions(b["images"], b["state"]), drop.predict_actions(b["images"], other))


def test_state_channels_leave_out_whole_quantities():
    b = batch()
    no_torque = BiActLightningModule(tiny(state_channels=["angle", "velocity"]), CAMS, (32, 48),
                                     stats=STATS).eval()
    torque_moved = b["state"].clone()
    torque_moved[:, 10:15] += 5.0  # [angle x5, velocity x5, torque x5]: only the torques differ
    assert torch.equal(no_torque.predict_actions(b["images"], b["state"]),
                       no_torque.predict_actions(b["images"], torque_moved))
    angle_moved = b["state"].clone()
    angle_moved[:, 0:5] += 5.0
    assert not torch.equal(no_torque.predict_actions(b["images"], b["state"]),
                           no_torque.predict_actions(b["images"], angle_moved))
    # the style encoder reads the same masked state: its posterior ignores the torques too
    no_torque.train()
    mu_a, _ = no_torque.model.encode_style(b["state"] * no_torque.model.state_mask, b["actions"], b["is_pad"])
    _, mu_b, _ = no_torque.model(b["images"], torque_moved, b["actions"], b["is_pad"])
    torch.testing.assert_close(mu_a, mu_b)
    # the default keeps every channel with no mask at all
    assert BiActLightningModule(tiny(), CAMS, (32, 48), stats=STATS).model.state_mask is None


def test_action_weights_weight_the_quantities_and_equal_ones_are_the_plain_loss():
    plain = BiActLightningModule(tiny(), CAMS, (32, 48), stats=STATS)
    equal = BiActLightningModule(tiny(action_weights={"angle": 2.0, "velocity": 2.0, "torque": 2.0}),
                                 CAMS, (32, 48), stats=STATS)
    angles = BiActLightningModule(tiny(action_weights={"angle": 1.0, "velocity": 0.0, "torque": 0.0}),
                                  CAMS, (32, 48), stats=STATS)
    for m in (equal, angles):
        m.load_state_dict(plain.state_dict())
    b = batch()
    out = {}
    for name, m in (("plain", plain), ("equal", equal), ("angles", angles)):
        torch.manual_seed(0)
        out[name] = m.compute_loss(b)
    assert torch.equal(out["plain"]["loss"], out["equal"]["loss"])  # equal weights: the same op
    assert torch.equal(out["plain"]["l1"], out["angles"]["l1"])  # train/l1 stays the plain mean
    # angles only: the loss is the angle block's mean error (plus the same KL term)
    torch.manual_seed(0)
    pred, mu, logvar = angles.model(b["images"], angles.normalizer.normalize_state(b["state"]),
                                    angles.normalizer.normalize_action(b["actions"]), b["is_pad"])[:3]
    angle_l1 = (pred[..., :5] - b["actions"][..., :5]).abs().mean()
    kl = out["angles"]["kl"]
    torch.testing.assert_close(out["angles"]["loss"], angle_l1 + angles.cfg.kl_weight * kl)
    # which is not the plain loss over all 15 elements
    assert not torch.equal(out["angles"]["loss"], out["plain"]["loss"])


@pytest.mark.parametrize("bad", [{"angle": 1.0}, {"angle": 1.0, "velocity": 1.0, "torque": -1.0},
                                 {"angle": 0, "velocity": 0, "torque": 0},
                                 {"angle": 1.0, "velocity": 1.0, "torque": 1.0, "force": 1.0}, [1, 1, 1]])
def test_action_weights_are_checked(bad):
    with pytest.raises(ValueError, match="model.action_weights"):
        BiActConfig.from_cfg(tiny(action_weights=bad))


@pytest.mark.parametrize("bad", [[], ["angle", "angle"], ["position"], "torque"])
def test_state_channels_are_checked(bad):
    with pytest.raises(ValueError, match="model.state_channels"):
        BiActConfig.from_cfg(tiny(state_channels=bad))


def test_cvae_off_has_no_kl_and_ignores_the_actions():
    module = BiActLightningModule(tiny(use_cvae=False), CAMS, (32, 48), stats=STATS).train()
    b = batch()
    out = module.compute_loss(b)
    assert float(out["kl"]) == 0.0 and torch.equal(out["loss"], out["l1"])
    _pred, mu, logvar = module.model(b["images"], b["state"], b["actions"], b["is_pad"])
    assert mu is None and logvar is None


def test_aux_head_trains_on_labels_and_roundtrips_a_checkpoint(tmp_path):
    stats = {**STATS, "label_mean": np.zeros(4, np.float32), "label_std": np.ones(4, np.float32)}
    cfg = tiny(aux_targets=["object_xy", "cabinet_xy"], aux_weight=0.5)
    module = BiActLightningModule(cfg, CAMS, (32, 48), stats=stats)
    assert module.hparams["aux_dim"] == 4
    assert BiActLightningModule.label_keys(BiActConfig.from_cfg(cfg)) == ("object_xy", "cabinet_xy")
    out = module.compute_loss(batch(labels=4))
    assert "aux" in out and torch.allclose(out["loss"], out["l1"] + out["kl"] + 0.5 * out["aux"])
    rebuilt = BiActLightningModule.from_checkpoint_hparams(dict(module.hparams))
    rebuilt.load_state_dict(module.state_dict(), strict=True)
    with pytest.raises(ValueError, match="labelled data"):
        BiActLightningModule(cfg, CAMS, (32, 48), stats=STATS)


@pytest.mark.parametrize("over, key", [({"image_tokens": "pixels"}, "model.image_tokens"),
                                       ({"image_shift": -1}, "model.image_shift"),
                                       ({"state_dropout": 1.5}, "model.state_dropout"),
                                       ({"use_cvae": "no"}, "model.use_cvae"),
                                       ({"aux_weight": 1.0}, "model.aux_targets")])
def test_bad_seeing_options_are_named(over, key):
    with pytest.raises(ValueError, match=key):
        BiActConfig.from_cfg(tiny(**over))


def test_seeing_model_config_composes_on_bi_act_small():
    from hydra import compose, initialize_config_dir
    from dabi_exp.util.config_dir import CONF_DIR

    with initialize_config_dir(str(CONF_DIR), version_base=None):
        composed = compose("config", overrides=["model=bi_act_seeing"])
        small = compose("config", overrides=["model=bi_act_small"])
    model = OmegaConf.to_container(composed.model, resolve=True)
    model.pop("_target_")
    cfg = BiActConfig.from_cfg(model)
    assert cfg.image_tokens == "keypoints" and cfg.aux_targets == ["object_xy", "cabinet_xy"]
    assert cfg.hidden_dim == small.model.hidden_dim and cfg.backbone.channels == [32, 64, 128]


def test_dataset_serves_normalised_labels_and_refuses_missing_ones(synthetic_root):
    episodes = load_dataset(synthetic_root, progress=False)
    for i, ep in enumerate(episodes):
        ep.meta["object_xy"] = [0.1 + 0.01 * i, 0.2 - 0.01 * i]
    aug = Downsample(ratio=10)
    ds = AugmentedDataset(episodes, aug, 5, label_keys=["object_xy"])
    item, gathered = ds[0], ds.batch([0, len(ds) - 1])
    assert item["labels"].shape == (2,) and gathered["labels"].shape == (2, 2)
    assert np.allclose(ds.labels.mean(0), 0.0, atol=1e-5) and np.allclose(ds.labels.std(0), 1.0, atol=1e-4)
    assert torch.equal(gathered["labels"][0], item["labels"])
    plain = AugmentedDataset(episodes, aug, 5)
    assert "labels" not in plain[0]
    del episodes[0].meta["object_xy"]
    with pytest.raises(ValueError, match="object_xy"):
        episode_labels(episodes[0], ["object_xy"])
