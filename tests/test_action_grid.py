"""model.action_stride: a chunk of k actions s camera frames apart, trained on the leader at frames
s, 2s, .., ks and interpolated back to one action per camera frame at inference."""

import numpy as np
import pytest
import torch
from test_policy_seeing import CAMS, STATS, batch, tiny

from dabi_exp.augment import Dabi, Forward
from dabi_exp.data import AugmentedDataset, DabiDataModule
from dabi_exp.formats.recording import load_dataset
from dabi_exp.policy import BiActConfig, BiActLightningModule
from dabi_exp.policy.inference import InferencePolicy, TemporalEnsembler
from dabi_exp.policy.lightning_module import per_frame_actions


@pytest.fixture
def episodes(synthetic_root):
    return load_dataset(synthetic_root)


def test_stride_one_is_the_next_k_frames_bit_for_bit(episodes):
    plain = AugmentedDataset(episodes, Dabi(), chunk_size=6)
    strided = AugmentedDataset(episodes, Dabi(), chunk_size=6, action_stride=1)
    rows = list(range(0, len(plain), 7))
    a, b = plain.batch(rows), strided.batch(rows)
    for key in a:
        assert torch.equal(a[key], b[key]), key


def test_strided_chunks_take_every_sth_frame_and_pad_past_the_end(episodes):
    k, s = 4, 3
    ds = AugmentedDataset(episodes, Forward(), chunk_size=k, action_stride=s)
    e, c, i = 1, 3, 7
    idx = int(np.flatnonzero((ds.index == [e, c, i]).all(1))[0])
    plan = ds.plans[e][c]
    item = ds[idx]
    np.testing.assert_array_equal(item["actions"].numpy(), episodes[e].leader[plan[[i + 3, i + 6, i + 9, i + 12]]])
    np.testing.assert_array_equal(item["state"].numpy(), episodes[e].follower[plan[i]])
    last = len(plan) - 1
    idx = int(np.flatnonzero((ds.index == [e, c, last - 7]).all(1))[0])
    assert ds[idx]["is_pad"].tolist() == [False, False, True, True]  # frames +3, +6 in; +9, +12 past the end
    # the gathered batch equals the items one by one
    rows = list(range(0, len(ds), 5))
    gathered = ds.batch(rows)
    for j, r in enumerate(rows):
        for key, v in ds[r].items():
            assert torch.equal(gathered[key][j], v), key


def test_interpolation_is_exact_on_a_ramp_and_holds_a_single_anchor():
    k, s = 4, 5
    frames = torch.arange(1, k * s + 1, dtype=torch.float32)
    slope = torch.tensor([0.5, -2.0])
    anchors = (torch.arange(1, k + 1, dtype=torch.float32)[:, None] * s * slope).unsqueeze(0)  # at frames s..ks
    out = per_frame_actions(anchors, s)
    assert out.shape == (1, k * s, 2)
    torch.testing.assert_close(out[0], frames[:, None] * slope)  # frames before s extrapolated on the ramp
    torch.testing.assert_close(out[0, s - 1::s], anchors[0])  # the anchors themselves unchanged
    held = per_frame_actions(torch.ones(2, 1, 3), 4)
    assert held.shape == (2, 4, 3) and bool((held == 1).all())


def test_the_policy_serves_one_action_per_camera_frame():
    k, s = 5, 3
    module = BiActLightningModule(tiny(chunk_size=k, action_stride=s), CAMS, (32, 48), stats=STATS)
    assert module.chunk_size == k * s and module.model.query_embed.num_embeddings == k
    loss = module.compute_loss(batch(k=k))["loss"]  # training sees the k anchors
    assert torch.isfinite(loss)
    policy = InferencePolicy(module)
    b = batch(b=2, k=k)
    one = policy(b["images"][0].numpy(), b["state"][0].numpy())
    both = policy.predict_batch(b["images"].numpy(), b["state"].numpy())
    assert one.shape == (k * s, 15) and both.shape == (2, k * s, 15)
    np.testing.assert_allclose(both[0], one, atol=1e-5)
    ens = TemporalEnsembler(policy.chunk_size)
    assert ens.update(one).shape == (15,)
    # the same checkpoint rebuilds the same grid
    rebuilt = BiActLightningModule.from_checkpoint_hparams(dict(module.hparams))
    assert rebuilt.chunk_size == k * s


def test_stride_one_builds_the_original_model():
    plain = BiActLightningModule(tiny(), CAMS, (32, 48), stats=STATS)
    ones = BiActLightningModule(tiny(action_stride=1), CAMS, (32, 48), stats=STATS)
    assert list(plain.state_dict()) == list(ones.state_dict()) and ones.chunk_size == plain.chunk_size == 5


@pytest.mark.parametrize("bad", [0, -2, 1.5, "two"])
def test_bad_strides_are_named(bad, episodes):
    with pytest.raises(ValueError, match="model.action_stride"):
        BiActConfig.from_cfg(tiny(action_stride=bad))
    with pytest.raises(ValueError, match="action_stride"):
        AugmentedDataset(episodes, Dabi(), chunk_size=4, action_stride=bad if bad != "two" else 0)


def test_the_data_module_passes_the_stride(episodes):
    dm = DabiDataModule(episodes, Forward(), chunk_size=4, batch_size=2, val_fraction=0.0, action_stride=2)
    dm.setup()
    assert dm.train_dataset.action_offsets.tolist() == [2, 4, 6, 8]
