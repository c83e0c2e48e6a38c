"""Bi-ACT network: shapes for both backbones, masked L1 + KL loss, normaliser, config validation."""

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.policy import BiActConfig, BiActLightningModule, Normalizer, kl_divergence, masked_l1

TINY = {"chunk_size": 5, "lr": 1e-3, "hidden_dim": 32, "dim_feedforward": 64, "enc_layers": 1,
            "dec_layers": 1, "style_enc_layers": 1, "nheads": 4, "dropout": 0.0, "kl_weight": 1.0,
            "backbone": {"name": "small_cnn", "channels": [8, 16], "lr": 1e-3}}
CAMS = ["overhead", "gripper"]


def tiny(**over):
    cfg = {**TINY, **over}
    cfg["backbone"] = {**TINY["backbone"], **over.get("backbone", {})}
    return cfg


def batch(b=3, k=5, hw=(32, 48), seed=0):
    g = torch.Generator().manual_seed(seed)
    return {"images": torch.randint(0, 256, (b, 2, 3, *hw), dtype=torch.uint8, generator=g),
            "state": torch.randn(b, 15, generator=g), "actions": torch.randn(b, k, 15, generator=g),
            "is_pad": torch.zeros(b, k, dtype=torch.bool)}


@pytest.mark.parametrize("backbone", ["small_cnn", "resnet18"])
def test_output_shapes(backbone):
    cfg = tiny(backbone={"name": backbone})
    module = BiActLightningModule(cfg, CAMS, (32, 48))
    b = batch()
    pred, mu, logvar = module.model(b["images"], b["state"], b["actions"], b["is_pad"])
    assert pred.shape == (3, 5, 15)
    assert mu.shape == logvar.shape == (3, 32)
    pred0, mu0, _ = module.model(b["images"], b["state"])  # inference path: z = 0
    assert pred0.shape == (3, 5, 15) and mu0 is None
    out = module.predict_actions(b["images"], b["state"])
    assert out.shape == (3, 5, 15) and out.dtype == torch.float32
    loss = module.compute_loss(b)
    assert set(loss) == {"loss", "l1", "kl"} and torch.isfinite(loss["loss"])


def test_paper_config_builds_with_expected_sizes():
    cfg = BiActConfig.from_cfg(OmegaConf.load(CONF_DIR / "model" / "bi_act.yaml"))
    assert (cfg.hidden_dim, cfg.dim_feedforward, cfg.enc_layers, cfg.dec_layers, cfg.nheads) == (512, 3200, 4, 1, 8)
    assert (cfg.kl_weight, cfg.lr, cfg.backbone.lr, cfg.weight_decay) == (10.0, 1e-5, 1e-5, 1e-4)
    assert (cfg.chunk_size, cfg.latent_dim, cfg.dropout, cfg.backbone.name) == (100, 32, 0.1, "resnet18")
    small = BiActConfig.from_cfg(OmegaConf.load(CONF_DIR / "model" / "bi_act_small.yaml"))
    assert small.backbone.name == "small_cnn"


def test_masked_l1_hand_computed():
    pred = torch.zeros(1, 2, 15)
    target = torch.ones(1, 2, 15)
    target[0, 1] = 100.0
    is_pad = torch.tensor([[False, True]])
    assert masked_l1(pred, target, is_pad).item() == pytest.approx(1.0)  # mean over un-padded only
    assert masked_l1(pred, target, torch.tensor([[True, True]])).item() == 0.0


def test_kl_hand_computed():
    mu = torch.tensor([[1.0, 0.0]])
    logvar = torch.tensor([[0.0, np.log(2.0)]], dtype=torch.float32)
    expected = 0.5 * 1.0 + 0.5 * (2.0 - 1.0 - np.log(2.0))
    assert kl_divergence(mu, logvar).item() == pytest.approx(expected, rel=1e-5)


def test_padded_targets_do_not_change_loss():
    torch.manual_seed(0)
    module = BiActLightningModule(tiny(), CAMS, (32, 48)).eval()  # eval: z = mu, deterministic
    b = batch()
    b["is_pad"][0, 3:] = True
    b["is_pad"][2, 1:] = True
    loss1 = module.compute_loss(b)
    b2 = {k: v.clone() for k, v in b.items()}
    b2["actions"][b2["is_pad"]] = 1e4
    loss2 = module.compute_loss(b2)
    # The style encoder masks padded actions out of attention too, so nothing changes.
    torch.testing.assert_close(loss1["l1"], loss2["l1"])
    torch.testing.assert_close(loss1["kl"], loss2["kl"])
    b3 = {k: v.clone() for k, v in b.items()}
    b3["actions"][0, 0] += 5.0  # an un-padded target does change it
    assert not torch.allclose(module.compute_loss(b3)["l1"], loss1["l1"])


def test_images_are_normalised_inside():
    module = BiActLightningModule(tiny(), CAMS, (32, 48)).eval()
    b = batch()
    out = module.model(b["images"], b["state"])[0]  # uint8 accepted directly
    assert torch.isfinite(out).all()
    assert torch.allclose(module.model.image_mean.flatten(), torch.tensor([0.485, 0.456, 0.406]))


def test_normalizer_round_trip_and_std_floor():
    stats = {"state_mean": np.full(15, 2.0, np.float32), "state_std": np.full(15, 1e-6, np.float32),
             "action_mean": np.arange(15, dtype=np.float32), "action_std": np.full(15, 3.0, np.float32)}
    norm = Normalizer.from_stats(stats)
    assert torch.all(norm.state_std == 1e-2)
    a = torch.randn(4, 15)
    torch.testing.assert_close(norm.unnormalize_action(norm.normalize_action(a)), a)
    assert set(norm.state_dict()) == {"state_mean", "state_std", "action_mean", "action_std"}
    with pytest.raises(ValueError, match="action_std"):
        Normalizer.from_stats({**stats, "action_std": np.ones(3, np.float32)})


def test_optimizer_has_backbone_group():
    module = BiActLightningModule(tiny(lr=1e-3, backbone={"lr": 1e-5}), CAMS, (32, 48))
    opt = module.configure_optimizers()
    assert isinstance(opt, torch.optim.AdamW)
    lrs = sorted(g["lr"] for g in opt.param_groups)
    assert lrs == [1e-5, 1e-3]
    n_backbone = sum(p.numel() for p in module.model.backbone.parameters())
    group = next(g for g in opt.param_groups if g["lr"] == 1e-5)
    assert sum(p.numel() for p in group["params"]) == n_backbone
    assert all(g["weight_decay"] == 1e-4 for g in opt.param_groups)


@pytest.mark.parametrize("override, key", [
    ({"chunk_size": 0}, "model.chunk_size"),
    ({"batch_size": 0}, "model.batch_size"),
    ({"lr": -1.0}, "model.lr"),
    ({"hidden_dim": 30}, "model.hidden_dim"),  # not divisible by 4 heads
    ({"backbone": {"name": "vgg"}}, "model.backbone.name"),
    ({"backbone": {"name": "resnet18", "weights": "/no/such/file.pth"}}, "model.backbone.weights"),
    ({"backbone": {"name": "resnet18", "weights": "https://x/y.pth"}}, "model.backbone.weights"),
    ({"chunck_size": 3}, "model.chunck_size"),
    ({"state_noise": -0.1}, "model.state_noise"),
])
def test_config_validation_names_key(override, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        BiActConfig.from_cfg(tiny(**override))


def test_state_noise_only_in_training_and_off_by_default():
    b = batch()
    torch.manual_seed(0)
    plain = BiActLightningModule(tiny(), CAMS, (32, 48))
    torch.manual_seed(0)
    noisy = BiActLightningModule(tiny(state_noise=0.5), CAMS, (32, 48))
    assert BiActConfig.from_cfg(tiny()).state_noise == 0.0
    # evaluation (z = mu, no dropout): the noise is not applied, the two modules agree exactly
    plain.eval(), noisy.eval()
    torch.testing.assert_close(plain.compute_loss(b)["loss"], noisy.compute_loss(b)["loss"])
    # training: same RNG state before each call, only the noisy module sees another state
    plain.train(), noisy.train()
    torch.manual_seed(1)
    a = plain.compute_loss(b)["loss"]
    torch.manual_seed(1)
    a_again = plain.compute_loss(b)["loss"]
    torch.manual_seed(1)
    n = noisy.compute_loss(b)["loss"]
    torch.testing.assert_close(a, a_again)
    assert not torch.allclose(a, n)
