"""Inference: load_policy input forms and errors; ACT temporal ensembling."""

import math

import lightning.pytorch as pl
import numpy as np
import pytest
import torch

from dabi_exp.policy import BiActLightningModule, TemporalEnsembler, load_policy
from dabi_exp.policy.synthetic import SyntheticDataModule

TINY = {"chunk_size": 4, "lr": 1e-3, "hidden_dim": 32, "dim_feedforward": 64, "enc_layers": 1,
            "dec_layers": 1, "style_enc_layers": 1, "nheads": 4, "dropout": 0.1, "kl_weight": 1.0,
            "backbone": {"name": "small_cnn", "channels": [8, 16], "lr": 1e-3}}


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory):
    dm = SyntheticDataModule(n_val=0, chunk_size=4, image_shape=(24, 32))
    module = BiActLightningModule(TINY, dm.camera_names, dm.image_shape, stats=dm.stats)
    trainer = pl.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                         enable_model_summary=False, limit_val_batches=0)
    trainer.fit(module, datamodule=dm)
    path = tmp_path_factory.mktemp("ckpt") / "last.ckpt"
    trainer.save_checkpoint(path)
    return path, dm


def test_policy_accepts_numpy_torch_and_dict(ckpt):
    path, dm = ckpt
    policy = load_policy(path)
    assert not policy.module.training
    item = dm.train_dataset[0]
    imgs = item["images"].numpy()
    a = policy(imgs, item["state"].numpy())
    b = policy(item["images"], item["state"])
    c = policy({name: imgs[i].transpose(1, 2, 0) for i, name in enumerate(policy.camera_names)},
               item["state"].numpy().tolist())
    assert a.shape == (4, 15) and a.dtype == np.float32
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    np.testing.assert_array_equal(a, policy(imgs, item["state"].numpy()))  # eval: no dropout, z = 0
    # outputs are in robot units (un-normalised): near the synthetic actions' scale (~5), not ~0
    assert abs(float(a.mean()) - float(dm.stats["action_mean"].mean())) < 5


def test_policy_rejects_bad_inputs(ckpt):
    policy = load_policy(ckpt[0])
    imgs = np.zeros((2, 3, 24, 32), np.uint8)
    with pytest.raises(ValueError, match="shape"):
        policy(np.zeros((1, 3, 24, 32), np.uint8), np.zeros(15, np.float32))
    with pytest.raises(ValueError, match="uint8"):
        policy(imgs.astype(np.float32), np.zeros(15, np.float32))
    with pytest.raises(ValueError, match="state"):
        policy(imgs, np.zeros(14, np.float32))
    with pytest.raises(ValueError, match="gripper"):
        policy({"overhead": np.zeros((24, 32, 3), np.uint8)}, np.zeros(15, np.float32))


def test_missing_and_corrupt_checkpoints(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        load_policy(tmp_path / "missing.ckpt")
    bad = tmp_path / "bad.ckpt"
    bad.write_bytes(b"\x00garbage")
    with pytest.raises(ValueError, match="cannot read"):
        load_policy(bad)
    other = tmp_path / "other.ckpt"
    torch.save({"foo": 1}, other)
    with pytest.raises(ValueError, match="not a Bi-ACT"):
        load_policy(other)


def test_truncated_checkpoint(ckpt, tmp_path):
    data = ckpt[0].read_bytes()
    cut = tmp_path / "cut.ckpt"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError):
        load_policy(cut)


def chunk(k, base):
    return np.arange(k, dtype=np.float32)[:, None] * 0.0 + np.array(base, np.float32)[:, None]


def test_ensembler_k1_passes_through():
    ens = TemporalEnsembler(1)
    for v in (1.0, -2.0, 3.5):
        assert ens.update(np.full((1, 2), v)).tolist() == [v, v]


def test_ensembler_uniform_weights_hand_computed():
    ens = TemporalEnsembler(3, m=0.0)
    A = np.array([[1.0], [2.0], [3.0]])
    B = np.array([[10.0], [20.0], [30.0]])
    C = np.array([[100.0], [200.0], [300.0]])
    D = np.array([[1000.0], [2000.0], [3000.0]])
    assert ens.update(A)[0] == pytest.approx(1.0)  # only A[0]
    assert ens.update(B)[0] == pytest.approx((2.0 + 10.0) / 2)  # A[1], B[0]
    assert ens.update(C)[0] == pytest.approx((3.0 + 20.0 + 100.0) / 3)  # A[2], B[1], C[0]
    assert ens.update(D)[0] == pytest.approx((30.0 + 200.0 + 1000.0) / 3)  # A has expired
    assert ens.t == 4
    ens.reset()
    assert ens.t == 0
    assert ens.update(D)[0] == pytest.approx(1000.0)


def test_ensembler_oldest_gets_largest_weight():
    ens = TemporalEnsembler(3, m=math.log(2.0))  # weights 1, 1/2, 1/4 oldest first
    ens.update(np.array([[1.0], [2.0], [3.0]]))
    ens.update(np.array([[10.0], [20.0], [30.0]]))
    out = ens.update(np.array([[100.0], [200.0], [300.0]]))
    assert out[0] == pytest.approx((3.0 * 1 + 20.0 * 0.5 + 100.0 * 0.25) / 1.75)
    np.testing.assert_allclose(ens.weights(3), np.array([1, 0.5, 0.25]) / 1.75)


def test_ensembler_matches_act_reference_with_bounded_memory():
    k, dim, steps, m = 5, 15, 23, 0.01
    rng = np.random.default_rng(0)
    chunks = rng.normal(size=(steps, k, dim)).astype(np.float32)
    # ACT's reference: a full [T, T+k, dim] table of every prediction ever made.
    table = np.zeros((steps, steps + k, dim))
    filled = np.zeros((steps, steps + k), bool)
    ens = TemporalEnsembler(k, m)
    for t in range(steps):
        table[t, t:t + k] = chunks[t]
        filled[t, t:t + k] = True
        preds = table[filled[:, t], t]  # rows in time order: oldest first
        w = np.exp(-m * np.arange(len(preds)))
        expected = (w[:, None] * preds).sum(0) / w.sum()
        np.testing.assert_allclose(ens.update(chunks[t]), expected, rtol=1e-5, atol=1e-6)
    assert ens._buf.shape == (k, k, dim)  # ring buffer of the last k chunks only


def test_ensembler_rejects_wrong_shapes():
    ens = TemporalEnsembler(3)
    with pytest.raises(ValueError):
        ens.update(np.zeros((2, 15)))
    ens.update(np.zeros((3, 15)))
    with pytest.raises(ValueError):
        ens.update(np.zeros((3, 14)))
    with pytest.raises(ValueError):
        TemporalEnsembler(0)
