"""The training sample contract of AugmentedDataset (docs/design.md §4) and the DataModule."""

import numpy as np
import pytest
import torch

from dabi_exp.augment import Augmenter, Dabi, Downsample, Forward
from dabi_exp.data import MIN_STD, AugmentedDataset, DabiDataModule, split_episodes
from dabi_exp.formats.recording import load_dataset


@pytest.fixture
def episodes(synthetic_root):
    return load_dataset(synthetic_root)


def test_counts_dabi_tenfold(episodes):
    down = AugmentedDataset(episodes, Downsample(), chunk_size=5)
    dabi = AugmentedDataset(episodes, Dabi(), chunk_size=5)
    frames = sum(len(e.cameras["overhead"].t) for e in episodes)
    assert len(down) == frames
    assert dabi.copies_per_episode == [10, 10]
    # copies at offsets -4..-1 lose frame 0; offsets +1..+5 keep the last frame (t=2.0 s is the
    # last robot sample, so +1.. run off the end there)
    assert len(dabi) == 10 * frames - 2 * (4 + 5)


def test_sample_is_follower_state_and_next_leader_actions(episodes):
    k = 4
    ds = AugmentedDataset(episodes, Forward(), chunk_size=k)
    e, c, i = 1, 3, 7
    idx = int(np.flatnonzero((ds.index == [e, c, i]).all(1))[0])
    item = ds[idx]
    plan = ds.plans[e][c]
    assert plan[i] == 10 * i + 3
    ep = episodes[e]
    np.testing.assert_array_equal(item["state"].numpy(), ep.follower[plan[i]])
    np.testing.assert_array_equal(item["actions"].numpy(), ep.leader[plan[i + 1:i + 1 + k]])
    assert not item["is_pad"].any()
    assert item["images"].shape == (2, 3, 48, 64) and item["images"].dtype == torch.uint8
    np.testing.assert_array_equal(item["images"][0].permute(1, 2, 0).numpy(),
                                  ep.cameras["overhead"].frames[i])
    assert item["state"].dtype == torch.float32 and item["is_pad"].dtype == torch.bool


def test_padding_past_the_end_and_dropped_frames(episodes):
    k = 6
    ds = AugmentedDataset(episodes, Dabi(), chunk_size=k)
    last = len(ds.plans[0][0]) - 1
    idx = int(np.flatnonzero((ds.index == [0, 4, last - 2]).all(1))[0])
    item = ds[idx]
    assert item["is_pad"].tolist() == [False, False, True, True, True, True]
    assert (item["actions"][2:] == 0).all()
    # copy 9 (offset +5): the last frame's sample t=2.005 s is off the end -> dropped, padded
    idx = int(np.flatnonzero((ds.index == [0, 9, last - 3]).all(1))[0])
    assert ds[idx]["is_pad"].tolist() == [False, False, True, True, True, True]
    assert not ((ds.index[:, 1] == 9) & (ds.index[:, 2] == last)).any()


def test_zero_copy_views_share_frames(episodes):
    ds = AugmentedDataset(episodes, Dabi(), chunk_size=3)
    assert all(isinstance(ep.cameras[n].frames, np.memmap) for ep in ds.episodes for n in ds.camera_names)
    assert ds.plans[0].dtype == np.int64 and ds.plans[0].shape == (10, 201)


def test_normalisation_stats(episodes):
    ds = AugmentedDataset(episodes, Downsample(), chunk_size=3)
    stats = ds.normalization_stats()
    used = np.concatenate([ep.follower[p[p >= 0]] for ep, p in zip(episodes, ds.plans)])
    np.testing.assert_allclose(stats["state_mean"], used.mean(0), rtol=1e-5, atol=1e-6)
    assert stats["state_std"].dtype == np.float32 and (stats["action_std"] >= MIN_STD).all()
    episodes[0].follower[:, 4] = 1.0  # a joint that never moves
    episodes[1].follower[:, 4] = 1.0
    assert AugmentedDataset(episodes, Downsample(), 3).normalization_stats()["state_std"][4] == MIN_STD


def test_split_by_episode_with_its_own_seed():
    train, val = split_episodes(10, 0.2, seed=1234)
    assert len(val) == 2 and sorted(train + val) == list(range(10))
    assert split_episodes(10, 0.2, seed=1234) == (train, val)
    assert split_episodes(5, 0.0, seed=1) == ([0, 1, 2, 3, 4], [])
    assert len(split_episodes(2, 0.9, seed=1)[0]) == 1
    with pytest.raises(ValueError, match="data.val_fraction"):
        split_episodes(5, 1.0, seed=1)


def test_datamodule_loaders(episodes):
    dm = DabiDataModule(episodes, Dabi(), chunk_size=5, batch_size=8, val_fraction=0.5)
    dm.setup()
    assert len(dm.train_dataset.episodes) == 1 and len(dm.val_dataset.episodes) == 1
    batch = next(iter(dm.train_dataloader()))
    assert batch["images"].shape == (8, 2, 3, 48, 64) and batch["actions"].shape == (8, 5, 15)
    assert dm.camera_names == ["overhead", "gripper"] and dm.image_shape == (48, 64)
    assert set(dm.stats) == {"state_mean", "state_std", "action_mean", "action_std"}
    dm0 = DabiDataModule(episodes, Dabi(), chunk_size=5, batch_size=8, val_fraction=0.0)
    assert dm0.val_dataloader() == []
    with pytest.raises(ValueError, match="data.batch_size"):
        DabiDataModule(episodes, Dabi(), chunk_size=5, batch_size=0)


def test_bad_user_augmenter_is_named(episodes):
    class Broken(Augmenter):
        def plans(self, robot_t, frame_t):
            return [np.arange(len(frame_t)) * 10**6]

    with pytest.raises(ValueError, match="Broken.plans: copy 0 .* indexes outside"):
        AugmentedDataset(episodes, Broken(), chunk_size=3)
    with pytest.raises(ValueError, match="chunk_size"):
        AugmentedDataset(episodes, Dabi(), chunk_size=0)


@pytest.mark.parametrize("augmenter", [Downsample(), Forward(), Dabi()], ids=lambda a: type(a).__name__)
def test_batched_gather_equals_collated_items(episodes, augmenter):
    from torch.utils.data import default_collate

    ds = AugmentedDataset(episodes, augmenter, chunk_size=7)
    rng = np.random.default_rng(0)
    # both episodes, repeats, and the padded tail of every copy
    tail = np.flatnonzero(ds.index[:, 2] >= ds.index[:, 2].max() - 3)
    indices = np.concatenate([rng.integers(0, len(ds), 20), tail[:10], [0, 0]])
    got = ds.batch(indices)
    want = default_collate([ds[int(i)] for i in indices])
    assert got.keys() == want.keys()
    for key in want:
        assert got[key].dtype == want[key].dtype and got[key].shape == want[key].shape, key
        assert torch.equal(got[key], want[key]), key
    assert want["is_pad"].any()


def test_datamodule_batches_are_those_of_a_per_item_loader(episodes):
    """Same seed -> the batched loader yields exactly the batches a per-item DataLoader would."""
    from torch.utils.data import DataLoader

    dm = DabiDataModule(episodes, Dabi(), chunk_size=5, batch_size=6, val_fraction=0.0)
    dm.setup()
    torch.manual_seed(3)
    fast = [b for _, b in zip(range(4), dm.train_dataloader())]
    torch.manual_seed(3)
    plain = [b for _, b in zip(range(4), DataLoader(dm.train_dataset, batch_size=6, shuffle=True))]
    for a, b in zip(fast, plain):
        for key in b:
            assert torch.equal(a[key], b[key]), key


def test_off_slot_frames_are_counted_over_the_episodes_when_index_methods_pair_anyway(episodes):
    """window.off_slot=pair: the dataset counts the frames an index method paired off their slot
    (training.json records them); a clean stream counts none."""
    import dataclasses
    clean = AugmentedDataset(episodes, Dabi(off_slot="pair"), chunk_size=5)
    assert clean.off_slot_frames == 0
    assert clean.reference_frames == sum(len(e.cameras["overhead"].t) for e in episodes)
    drifting = []
    for ep in episodes:  # a camera 1 % slow: 2 s of frames drift 2 periods off their index slots
        cam = ep.cameras["overhead"]
        drifting.append(dataclasses.replace(ep, cameras={**ep.cameras, "overhead": dataclasses.replace(cam, t=cam.t * 1.01)}))
    paired = AugmentedDataset(drifting, Dabi(off_slot="pair"), chunk_size=5)
    assert 0 < paired.off_slot_frames < paired.reference_frames
    with pytest.raises(Exception, match="window.off_slot=pair"):
        AugmentedDataset(drifting, Dabi(), chunk_size=5)
