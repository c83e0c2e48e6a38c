"""model.torque_contact_weight, the "torque that grips" lever (issue 62): off is the loss without
the option bit for bit; on, the torque elements far from their mean (grip, contact) weigh more in
the action loss, the angles and velocities keep their weight, and bad values are refused by name."""

import pytest
import torch
from test_oracle_inputs import CAMS, HW, STATS, TINY  # the same tiny Bi-ACT

from dabi_exp.policy import BiActConfig, BiActLightningModule
from dabi_exp.policy.bi_act import contact_weights, elementwise_masked_l1, masked_l1

TORQUE = slice(10, 15)  # angle, velocity, torque blocks of 5 joints


def batch(seed=0, b=4, k=5):
    g = torch.Generator().manual_seed(seed)
    return {"images": torch.randint(0, 256, (b, 2, 3, *HW), dtype=torch.uint8, generator=g),
            "state": torch.randn(b, 15, generator=g), "actions": torch.randn(b, k, 15, generator=g),
            "is_pad": torch.zeros(b, k, dtype=torch.bool)}


def losses(cfg, n=3):
    torch.manual_seed(0)
    module = BiActLightningModule(BiActConfig.from_cfg(cfg), CAMS, HW, stats=STATS)
    opt = module.configure_optimizers()
    module.train()
    out = []
    for i in range(n):
        loss = module.compute_loss(batch(i))["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        out.append(loss.detach())
    return module, torch.stack(out)


def test_off_is_the_loss_without_the_option_bit_for_bit():
    plain, plain_losses = losses(dict(TINY))
    off, off_losses = losses({**TINY, "torque_contact_weight": 0.0})
    assert torch.equal(plain_losses, off_losses)
    assert "torque_contact_weight" not in off.hparams["model_cfg"]  # checkpoints as before the key
    assert dict(plain.hparams) == dict(off.hparams)


def test_contact_weights_scale_only_the_torques_by_their_distance_from_the_mean():
    target = torch.zeros(1, 2, 15)
    target[0, 0, 12] = 2.0    # a grip torque 2 SD from its mean
    target[0, 1, 13] = -10.0  # a spike: counts as 3 SD
    target[0, 0, 1] = 5.0     # an angle far from its mean keeps its weight
    base = torch.ones(15)
    torque = torch.zeros(15)
    torque[TORQUE] = 1.0
    w = contact_weights(target, base, torque, 0.5)
    assert w[0, 0, 12] == pytest.approx(2.0) and w[0, 1, 13] == pytest.approx(2.5)
    assert w[0, 0, 1] == 1.0 and w[0, 0, 10] == 1.0
    # with equal weights the element-wise loss is the plain masked mean
    pred, is_pad = torch.randn(3, 4, 15), torch.zeros(3, 4, dtype=torch.bool)
    is_pad[0, 3] = True
    tgt = torch.randn(3, 4, 15)
    assert elementwise_masked_l1(pred, tgt, is_pad, torch.ones(3, 4, 15)).item() == pytest.approx(
        masked_l1(pred, tgt, is_pad).item(), rel=1e-6)


def test_on_puts_more_of_the_loss_on_large_torques():
    module = BiActLightningModule(BiActConfig.from_cfg({**TINY, "torque_contact_weight": 1.0}), CAMS, HW, stats=STATS)
    module.eval()
    b = batch(0)
    b["actions"][..., TORQUE] = 3.0  # every torque at contact
    with torch.no_grad():
        pred = module.model(b["images"], b["state"], b["actions"], b["is_pad"])[0]
        on = module.compute_loss(b)["loss"] - module.cfg.kl_weight * module.compute_loss(b)["kl"]
    err = (pred - b["actions"]).abs()
    # torques weigh 4x: (sum angle/vel err + 4 * sum torque err) / (10 + 4*5) per step
    expected = (err[..., :10].sum() + 4 * err[..., TORQUE].sum()) / (err.shape[0] * err.shape[1] * 30)
    assert on.item() == pytest.approx(expected.item(), rel=1e-5)
    assert module.hparams["model_cfg"]["torque_contact_weight"] == 1.0
    rebuilt = BiActLightningModule.from_checkpoint_hparams(dict(module.hparams))
    assert rebuilt.cfg.torque_contact_weight == 1.0


@pytest.mark.parametrize("bad", [-1.0, "high", True])
def test_bad_values_are_refused_by_name(bad):
    with pytest.raises(ValueError, match="model.torque_contact_weight"):
        BiActConfig.from_cfg({**TINY, "torque_contact_weight": bad})
    with pytest.raises(ValueError, match="model.torque_contact_weight"):
        BiActConfig.from_cfg({**TINY, "torque_contact_weight": 1.0, "action_dim": 14})
