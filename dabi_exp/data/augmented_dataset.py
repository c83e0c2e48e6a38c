"""The augmented training view (docs/design.md §4, a contract): every (episode, copy, frame) sample.

A zero-copy view: each copy is an int64 plan over the episode's robot arrays, and images are read
by index from the episodes' memory-mapped frames, so a 10x augmented dataset costs no more image
memory than the raw recordings.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from dabi_exp.augment import AugmentConfigError, Augmenter, nearest_index
from dabi_exp.formats.recording import STATE_DIM, Episode
from dabi_exp.util.numbers import flat_numbers

# Per-dimension std floor: a joint that never moves in the demos must not blow up normalisation.
MIN_STD = 1e-2
# The oracle inputs' floor (model.oracle_inputs; meta.yaml units, m for xy): a quantity the demos
# never vary (a cabinet that does not move) normalises to 0 instead of dividing by 0.
ORACLE_MIN_STD = 1e-3


class AugmentedDataset(Dataset):
    """Map-style dataset over every (episode, copy, frame) whose plan entry is not -1.

    Item: ``images`` uint8[n_cams, 3, H, W] (camera frame ``i``), ``state`` float32[15] (follower
    at ``plan[i]``), ``actions`` float32[k, 15] (leader at ``plan[i+1] .. plan[i+k]``; with
    ``action_stride`` s, at ``plan[i+s], plan[i+2s] .. plan[i+ks]``), ``is_pad`` bool[k] (past the
    copy's end or a dropped frame; those actions are zero).
    """

    def __init__(self, episodes: Sequence[Episode], augmenter: Augmenter, chunk_size: int,
                 camera_names: Sequence[str] | None = None,
                 keep_copies: Collection[tuple[int, int]] | None = None,
                 label_keys: Sequence[str] = (), label_stats: dict[str, np.ndarray] | None = None,
                 oracle_keys: Sequence[str] = (), oracle_stats: dict[str, np.ndarray] | None = None,
                 action_stride: int = 1):
        """``keep_copies``: the (episode position, copy) pairs to serve (default all); the others'
        plans are blanked to -1, so they yield no samples and no normalisation statistics.
        ``label_keys``: per-episode ``meta.yaml`` labels (numbers or lists of numbers) served as
        ``labels`` float32[L], normalised by ``label_stats`` (default: these episodes' own).
        ``oracle_keys``: per-episode ``meta.yaml`` values the policy is given as input
        (``model.oracle_inputs``), served raw as ``oracle`` float32[L]; ``oracle_stats``
        (``oracle_mean``/``oracle_std``, default these episodes' own) go into the checkpoint's
        normaliser, which normalises them in training and at inference alike."""
        if not episodes:
            raise ValueError("AugmentedDataset: no episodes given")
        if int(chunk_size) != chunk_size or chunk_size < 1:
            raise ValueError(f"AugmentedDataset: chunk_size must be an integer >= 1, got {chunk_size}")
        self.episodes = list(episodes)
        self.augmenter = augmenter
        self.chunk_size = int(chunk_size)
        if int(action_stride) != action_stride or action_stride < 1:
            raise ValueError(f"AugmentedDataset: action_stride (model.action_stride) must be an integer >= 1, "
                             f"got {action_stride}")
        # frame offsets of the chunk's actions after the observed frame: 1..k, or s, 2s, .., ks
        self.action_offsets = int(action_stride) * np.arange(1, self.chunk_size + 1)
        self.camera_names = list(camera_names or self.episodes[0].cameras)
        self.image_shape = self._check_cameras()
        self.plans: list[np.ndarray] = []  # per episode: int64 [copies, frames]
        self.camera_frame: list[dict[str, np.ndarray]] = []  # reference frame -> each camera's frame
        # frames an index method paired off their own slot (window.off_slot=pair), over these episodes
        self.off_slot_frames = 0
        self.reference_frames = 0
        index = []
        for e, ep in enumerate(self.episodes):
            ref_t = ep.cameras[self.camera_names[0]].t
            plans = self._checked_plans(ep, ref_t)
            if keep_copies is not None:
                plans[[c for c in range(len(plans)) if (e, c) not in keep_copies]] = -1
            self.plans.append(plans)
            self.camera_frame.append({
                name: np.arange(len(ref_t)) if name == self.camera_names[0]
                else nearest_index(ep.cameras[name].t, ref_t) for name in self.camera_names})
            copy, frame = np.nonzero(plans >= 0)
            index.append(np.column_stack([np.full(len(copy), e), copy, frame]))
        self.index = np.concatenate(index).astype(np.int64)
        self.copies_per_episode = [len(p) for p in self.plans]
        # Optional augmenter hook (the noise control): a perturbation of the state of sample
        # (episode, copy, frame), built once from these episodes; see Augmenter.state_transform.
        hook = getattr(augmenter, "state_transform", None)
        self.state_transform = hook(self.episodes, [ep.cameras[self.camera_names[0]].t for ep in self.episodes]) \
            if callable(hook) else None
        self.label_keys = list(label_keys)
        self.labels: np.ndarray | None = None  # float32 [episodes, L], normalised
        self.label_stats: dict[str, np.ndarray] | None = None
        if self.label_keys:
            raw = np.stack([episode_labels(ep, self.label_keys) for ep in self.episodes])
            self.label_stats = label_stats or {"label_mean": raw.mean(0).astype(np.float32),
                                               "label_std": np.maximum(raw.std(0), 1e-6).astype(np.float32)}
            self.labels = ((raw - self.label_stats["label_mean"]) / self.label_stats["label_std"]).astype(np.float32)
        # a frozen encoder's cached points per (episode, camera): float32 [frames, K, 2], served as
        # `image_points` in place of `images` once set (use_frame_points; model.backbone.pretrain)
        self.frame_points: list[dict[str, np.ndarray]] | None = None
        self.oracle_keys = list(oracle_keys)
        self.oracle: np.ndarray | None = None  # float32 [episodes, L], raw (meta.yaml units)
        self.oracle_stats: dict[str, np.ndarray] | None = None
        if self.oracle_keys:
            raw = np.stack([episode_labels(ep, self.oracle_keys, "model.oracle_inputs") for ep in self.episodes])
            self.oracle = raw.astype(np.float32)
            self.oracle_stats = oracle_stats or {
                "oracle_mean": raw.mean(0).astype(np.float32),
                "oracle_std": np.maximum(raw.std(0), ORACLE_MIN_STD).astype(np.float32)}

    def use_frame_points(self, points: Sequence[dict[str, np.ndarray]]) -> None:
        """Serve ``image_points`` float32 [n_cams, K, 2] (each camera frame's cached points, the
        frame the sample pairs) instead of ``images`` from now on. ``points``: per episode, per
        camera, one row per recorded frame of that camera."""
        if len(points) != len(self.episodes):
            raise ValueError(f"use_frame_points: {len(points)} episodes of points for {len(self.episodes)} episodes")
        for ep, per_cam in zip(self.episodes, points):
            for name in self.camera_names:
                if name not in per_cam or len(per_cam[name]) != len(ep.cameras[name].frames):
                    raise ValueError(f"use_frame_points: episode {ep.name} camera {name!r} needs one row per "
                                     f"frame ({len(ep.cameras[name].frames)})")
        self.frame_points = list(points)

    def _check_cameras(self) -> tuple[int, int]:
        shapes = set()
        for ep in self.episodes:
            missing = [n for n in self.camera_names if n not in ep.cameras]
            if missing:
                raise ValueError(f"episode {ep.name}: camera(s) {missing} missing "
                                 f"(has {list(ep.cameras)})")
            shapes |= {ep.cameras[n].image_shape for n in self.camera_names}
        if len(shapes) != 1:
            raise ValueError(f"cameras {self.camera_names} must share one frame size to be stacked, "
                             f"got {sorted(shapes)}")
        return shapes.pop()

    def _checked_plans(self, ep: Episode, frame_t: np.ndarray) -> np.ndarray:
        who = type(self.augmenter).__name__
        try:
            plans = self.augmenter.plans(ep.robot_t, frame_t)
        except AugmentConfigError as e:  # name the recording the method cannot pair
            raise AugmentConfigError(f"episode {ep.name}: {e}") from None
        self.off_slot_frames += int(getattr(self.augmenter, "off_slot_frames", 0) or 0)
        self.reference_frames += len(frame_t)
        if not isinstance(plans, (list, tuple)) or not plans:
            raise ValueError(f"{who}.plans must return a non-empty list of index arrays")
        out = np.empty((len(plans), len(frame_t)), dtype=np.int64)
        for c, plan in enumerate(plans):
            plan = np.asarray(plan)
            if plan.shape != (len(frame_t),) or not np.issubdtype(plan.dtype, np.integer):
                raise ValueError(f"{who}.plans: copy {c} must be an integer array of {len(frame_t)} "
                                 f"entries (one per frame), got {plan.dtype} {list(plan.shape)}")
            if plan.min() < -1 or plan.max() >= len(ep.robot_t):
                raise ValueError(f"{who}.plans: copy {c} of episode {ep.name} indexes outside "
                                 f"[-1, {len(ep.robot_t) - 1}]")
            out[c] = plan
        return out

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, idx: int) -> dict[str, torch.Tensor]:
        e, c, i = self.index[idx]
        ep = self.episodes[e]
        plan = self.plans[e][c]
        future = i + self.action_offsets
        inside = future < len(plan)
        robot_idx = np.where(inside, plan[np.minimum(future, len(plan) - 1)], -1)
        is_pad = robot_idx < 0
        actions = ep.leader[np.maximum(robot_idx, 0)]
        actions[is_pad] = 0.0
        state = ep.follower[plan[i]].copy()
        if self.state_transform is not None:
            state = self.state_transform(state, int(e), int(c), int(i))
        if self.frame_points is not None:
            seen = {"image_points": torch.from_numpy(np.stack([self.frame_points[e][n][self.camera_frame[e][n][i]]
                                                               for n in self.camera_names]))}
        else:
            images = np.stack([ep.cameras[n].frames[self.camera_frame[e][n][i]] for n in self.camera_names])
            seen = {"images": torch.from_numpy(np.ascontiguousarray(images.transpose(0, 3, 1, 2)))}
        item = {
            **seen,
            "state": torch.from_numpy(state),
            "actions": torch.from_numpy(actions),
            "is_pad": torch.from_numpy(is_pad),
        }
        if self.labels is not None:
            item["labels"] = torch.from_numpy(self.labels[e].copy())
        if self.oracle is not None:
            item["oracle"] = torch.from_numpy(self.oracle[e].copy())
        return item

    def batch(self, indices) -> dict[str, torch.Tensor]:
        """The collated batch of items ``indices``: equal, tensor for tensor, to default-collating
        ``[self[i] for i in indices]``, but gathered with one fancy index per (episode, camera)
        instead of Python work per item (a training step at CPU size spent more on collating 8
        items than on some of its layers)."""
        rows = self.index[np.asarray(indices, dtype=np.int64)]
        n, k = len(rows), self.chunk_size
        h, w = self.image_shape
        first = self.episodes[0]
        if self.frame_points is not None:
            points = np.empty((n, len(self.camera_names), *self.frame_points[0][self.camera_names[0]].shape[1:]),
                              dtype=np.float32)
        else:
            images = np.empty((n, len(self.camera_names), 3, h, w), dtype=np.uint8)
        state = np.empty((n, first.follower.shape[1]), dtype=first.follower.dtype)
        actions = np.empty((n, k, first.leader.shape[1]), dtype=first.leader.dtype)
        is_pad = np.empty((n, k), dtype=bool)
        for e in np.unique(rows[:, 0]):
            sel = np.flatnonzero(rows[:, 0] == e)
            ep, plans = self.episodes[e], self.plans[e]
            copy, frame = rows[sel, 1], rows[sel, 2]
            n_frames = plans.shape[1]
            future = frame[:, None] + self.action_offsets  # [m, k], as __getitem__ per item
            inside = future < n_frames
            robot_idx = np.where(inside, plans[copy[:, None], np.minimum(future, n_frames - 1)], -1)
            pad = robot_idx < 0
            chunk = ep.leader[np.maximum(robot_idx, 0)]
            chunk[pad] = 0.0
            actions[sel], is_pad[sel] = chunk, pad
            state[sel] = ep.follower[plans[copy, frame]]
            if self.state_transform is not None:  # the augmenter's state hook, as in __getitem__
                for j, c, i in zip(sel, copy, frame):
                    state[j] = self.state_transform(state[j].copy(), int(e), int(c), int(i))
            for c, name in enumerate(self.camera_names):
                if self.frame_points is not None:
                    points[sel, c] = self.frame_points[e][name][self.camera_frame[e][name][frame]]
                else:
                    images[sel, c] = ep.cameras[name].frames[self.camera_frame[e][name][frame]].transpose(0, 3, 1, 2)
        seen = {"image_points": torch.from_numpy(points)} if self.frame_points is not None \
            else {"images": torch.from_numpy(images)}
        out = {**seen, "state": torch.from_numpy(state),
               "actions": torch.from_numpy(actions), "is_pad": torch.from_numpy(is_pad)}
        if self.labels is not None:
            out["labels"] = torch.from_numpy(self.labels[rows[:, 0]])
        if self.oracle is not None:
            out["oracle"] = torch.from_numpy(self.oracle[rows[:, 0]])
        return out

    def normalization_stats(self) -> dict[str, np.ndarray]:
        """Per-dimension mean/std of the follower states and leader actions the samples use."""
        states, actions = [], []
        for ep, plans in zip(self.episodes, self.plans):
            used = plans[plans >= 0]
            states.append(ep.follower[used])
            actions.append(ep.leader[used])
        states_all = np.concatenate(states).astype(np.float64)
        actions_all = np.concatenate(actions).astype(np.float64)
        return {
            "state_mean": states_all.mean(0).astype(np.float32),
            "state_std": np.maximum(states_all.std(0), MIN_STD).astype(np.float32),
            "action_mean": actions_all.mean(0).astype(np.float32),
            "action_std": np.maximum(actions_all.std(0), MIN_STD).astype(np.float32),
        }

    def describe(self) -> str:
        return (f"{len(self.episodes)} episodes x {self.copies_per_episode[0]} copies "
                f"({type(self.augmenter).__name__}) -> {len(self)} samples, "
                f"cameras {self.camera_names} at {self.image_shape[0]}x{self.image_shape[1]}, "
                f"chunk {self.chunk_size}{'' if self.action_offsets[0] == 1 else f' every {self.action_offsets[0]} frames'}, state {STATE_DIM}-d")


def episode_labels(ep: Episode, keys: Sequence[str], option: str = "model.aux_targets") -> np.ndarray:
    """The numbers ``meta.yaml`` holds under ``keys``, concatenated (float64[L]); ValueError naming
    the file, the key and ``option`` (the model key that asked for them) for a missing or
    non-numeric label (e.g. real recordings without placements)."""
    where = f"{ep.path / 'meta.yaml'}" if ep.path is not None else f"episode {ep.name}"
    what = "the auxiliary head" if option == "model.aux_targets" else "the policy's oracle input"
    values: list[float] = []
    for key in keys:
        if key not in ep.meta:
            raise ValueError(f"{where}: label {key!r} ({option}) is missing; {what} "
                             f"needs it in every episode (sim recordings carry object_xy and cabinet_xy)")
        try:
            values += flat_numbers(ep.meta[key])
        except ValueError as e:
            raise ValueError(f"{where}: label {key!r} ({option}) must be a number or a list of numbers, "
                             f"got {ep.meta[key]!r} ({e})") from None
    return np.asarray(values, dtype=np.float64)


class BatchGatherDataset(Dataset):
    """AugmentedDataset for a DataLoader with ``collate_fn=collate_gathered``: the loader's fetcher
    hands a whole batch of indices to ``__getitems__`` (torch's batched-fetch hook), which gathers
    it vectorised. Sampling is untouched (the loader's own sampler, so batches, their order and the
    RNG draws are those of a per-item loader), which keeps training bit-identical and lets
    Lightning swap in a DistributedSampler."""

    def __init__(self, dataset: AugmentedDataset) -> None:
        self.dataset = dataset

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, idx: int) -> dict[str, torch.Tensor]:
        return self.dataset[idx]

    def __getitems__(self, indices) -> dict[str, torch.Tensor]:
        return self.dataset.batch(indices)


def collate_gathered(batch):
    """Collate of BatchGatherDataset: its batches arrive collated (a dict of tensors)."""
    if isinstance(batch, dict):
        return batch
    from torch.utils.data import default_collate

    return default_collate(batch)
