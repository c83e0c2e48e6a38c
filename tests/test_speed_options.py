"""trainer speed options: validated by key, applied without changing the checkpoint's keys or what
the network computes (only its rounding)."""

import pytest
import torch

from dabi_exp.policy import BiActLightningModule
from dabi_exp.policy.speed import apply_speed_options, pop_speed_options

CFG = {"name": "t", "chunk_size": 4, "lr": 1e-3, "weight_decay": 1e-4, "kl_weight": 10.0,
       "hidden_dim": 32, "dim_feedforward": 64, "enc_layers": 1, "dec_layers": 1, "style_enc_layers": 1,
       "nheads": 4, "dropout": 0.0, "latent_dim": 8, "state_dim": 15, "action_dim": 15,
       "backbone": {"name": "small_cnn", "channels": [8, 16], "weights": None, "lr": 1e-3}}


def test_bad_option_value_names_the_key():
    with pytest.raises(ValueError, match="trainer.fused_optimizer must be true or false"):
        pop_speed_options({"fused_optimizer": "yes"})
    kwargs = {"max_steps": 3, "channels_last": True}
    assert pop_speed_options(kwargs) == {"fused_optimizer": False, "channels_last": True, "compile": False}
    assert kwargs == {"max_steps": 3}  # never reaches the Trainer


def test_options_keep_keys_and_outputs():
    torch.manual_seed(0)
    plain = BiActLightningModule(CFG, ["a", "b"], (32, 32)).eval()
    fast = BiActLightningModule(CFG, ["a", "b"], (32, 32)).eval()
    fast.load_state_dict(plain.state_dict())
    apply_speed_options(fast, {"fused_optimizer": True, "channels_last": True})
    assert list(fast.state_dict()) == list(plain.state_dict())
    images = torch.randint(0, 256, (2, 2, 3, 32, 32), dtype=torch.uint8)
    state = torch.randn(2, 15)
    torch.testing.assert_close(fast.predict_actions(images, state), plain.predict_actions(images, state),
                               rtol=1e-4, atol=1e-5)
    opt = fast.configure_optimizers()
    assert opt.defaults["fused"] is True and plain.configure_optimizers().defaults["fused"] is not True
