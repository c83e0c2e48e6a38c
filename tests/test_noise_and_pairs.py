"""The noise control (augment=noise) and the forward/DABI pair identity under synchronised streams."""

from collections import Counter
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dabi_exp.augment import AugmentConfigError, Dabi, Downsample, Forward, Noise
from dabi_exp.data import AugmentedDataset
from dabi_exp.formats.recording import load_dataset


def ramp_episode(n_frames=6, ratio=10, slope=None):
    """Follower state = slope * robot index in every dimension: the spread of a window of C
    consecutive samples around its mean is slope * std(0..C-1), known by hand."""
    n = (n_frames - 1) * ratio + ratio  # the last frame's window fits
    robot_t = np.arange(n) / 1000.0
    slope = np.arange(1, 16, dtype=np.float64) if slope is None else slope
    follower = (np.arange(n)[:, None] * slope[None, :]).astype(np.float32)
    frame_t = np.arange(n_frames) * ratio / 1000.0
    return SimpleNamespace(robot_t=robot_t, follower=follower, leader=follower.copy()), frame_t


def test_noise_size_is_the_spread_within_one_camera_period():
    ep, frame_t = ramp_episode()
    std = Noise().within_period_std([ep], [frame_t])
    # DABI's window -4..+5: 10 consecutive samples, population std of 0..9 = sqrt(99/12)
    np.testing.assert_allclose(std, np.arange(1, 16) * np.sqrt(99 / 12), rtol=1e-5)
    # frame 0's window (-4..) leaves the recording: only frames 1..5 count, the answer is the same
    assert Noise(scale=2.0).state_transform([ep], [frame_t]) is not None


def test_noise_is_r_copies_of_downsample_with_noisy_states(synthetic_root):
    episodes = load_dataset(synthetic_root)
    noise, down = Noise(seed=7), Downsample()
    ds = AugmentedDataset(episodes, noise, chunk_size=4)
    ref = AugmentedDataset(episodes, down, chunk_size=4)
    assert ds.copies_per_episode == [10, 10]
    for e, ep in enumerate(episodes):
        for plan in ds.plans[e]:
            np.testing.assert_array_equal(plan, ref.plans[e][0])
    std = noise.measured_std
    assert std.shape == (15,) and (std > 0).all()

    def item(c, i, dataset=ds):
        return dataset[int(np.flatnonzero((dataset.index == [0, c, i]).all(1))[0])]

    clean = item(0, 5)
    np.testing.assert_array_equal(clean["state"].numpy(), item(0, 5, ref)["state"].numpy())  # copy 0 clean
    noisy = [item(c, 5)["state"].numpy() for c in range(1, 10)]
    for other in noisy:
        assert not np.array_equal(other, clean["state"].numpy())
        np.testing.assert_array_equal(item(3, 5)["actions"].numpy(), clean["actions"].numpy())  # targets untouched
    np.testing.assert_array_equal(item(3, 5)["state"].numpy(), noisy[2])  # fixed noise per sample
    z = (np.stack(noisy) - clean["state"].numpy()) / std
    assert np.abs(z).max() < 6
    again = AugmentedDataset(episodes, Noise(seed=7), chunk_size=4)
    np.testing.assert_array_equal(again[17]["state"].numpy(), ds[17]["state"].numpy())
    other_seed = AugmentedDataset(episodes, Noise(seed=8), chunk_size=4)
    assert not np.array_equal(other_seed[len(ds) - 1]["state"].numpy(), ds[len(ds) - 1]["state"].numpy())
    # the vectorised batch gather (the DataLoader's path) applies the same noise as per item
    idx = [0, 5, 17, len(ds) - 1, 400]
    gathered = ds.batch(idx)["state"].numpy()
    np.testing.assert_array_equal(gathered, np.stack([ds[i]["state"].numpy() for i in idx]))
    with pytest.raises(AugmentConfigError, match="augment.scale"):
        Noise(scale=-1)


def test_noise_yaml_composes_like_a_user_augmenter():
    from hydra.utils import instantiate

    from dabi_exp.util.config_dir import compose_config

    cfg = compose_config(overrides=["augment=noise", "seed=3"])  # extends augment/_windowed.yaml
    aug = instantiate(cfg.augment)
    assert isinstance(aug, Noise) and aug.seed == 3 and aug.scale == 1.0


def pairs(augmenter, robot_t, frame_t, k):
    """Per state sample: (unpadded action-target samples, frame) of every training sample."""
    ep = SimpleNamespace(robot_t=robot_t)
    plans = np.asarray(augmenter.plans(ep.robot_t, frame_t))
    out = Counter()
    frame_of = {}
    for plan in plans:
        for i in np.flatnonzero(plan >= 0):
            future = [plan[i + m] for m in range(1, k + 1) if i + m < len(plan) and plan[i + m] >= 0]
            out[(int(plan[i]), tuple(int(f) for f in future))] += 1
            frame_of.setdefault(int(plan[i]), set()).add(int(i))
    return out, frame_of


@settings(max_examples=60, deadline=None)
@given(ratio=st.integers(2, 12), n_frames=st.integers(3, 25), k=st.integers(1, 6),
       tail=st.integers(0, 12), extra=st.sampled_from(["after", "before"]))
def test_forward_and_dabi_pair_the_same_states_with_the_same_targets(ratio, n_frames, k, tail, extra):
    """Synchronised streams: forward and DABI produce the same (state, action targets) pairs and
    differ only in the frame each state is paired with (forward: the latest frame at or before it,
    DABI: the nearest one). The only exceptions are states within one camera period of the
    recording's ends, where one window runs off the data before the other."""
    robot_t = np.arange((n_frames - 1) * ratio + 1 + min(tail, ratio - 1)) / 1000.0
    frame_t = np.arange(n_frames) * ratio / 1000.0
    fwd, fwd_frame = pairs(Forward(extra=extra), robot_t, frame_t, k)
    dab, dab_frame = pairs(Dabi(extra=extra), robot_t, frame_t, k)
    assert max(fwd.values()) == 1 and max(dab.values()) == 1  # each state once per method
    n = ratio - 1  # the paper's N: DABI's offsets run -lo .. hi around each frame
    hi = n - n // 2 if extra == "after" else n // 2
    # interior: states whose every action target lies a full chunk before the last frame
    interior = range(ratio, (n_frames - 1 - k) * ratio - ratio)
    assert {p for p in fwd if p[0] in interior} == {p for p in dab if p[0] in interior}
    for s in interior:
        assert fwd_frame[s] == {s // ratio}  # forward: the frame at or before
        d = s // ratio + (1 if s % ratio > hi else 0)  # DABI: the nearest (ties per `extra`)
        assert dab_frame[s] == {d}
        (targets,) = [t for (st_, t) in fwd if st_ == s]
        assert targets == tuple(s + m * ratio for m in range(1, k + 1))
    # and no state outside the recording, nor a pair that differs away from the ends
    differ = {p[0] for p in set(fwd) ^ set(dab)}
    assert all(s < ratio or s >= (n_frames - 1 - k) * ratio - ratio for s in differ)
