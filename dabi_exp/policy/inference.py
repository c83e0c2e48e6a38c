"""Run a trained Bi-ACT checkpoint: ``load_policy`` and ACT's temporal ensembling."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch

from .plugin import PolicyModule, module_from_checkpoint


class InferencePolicy:
    """A trained policy in eval mode: ``policy(images, state) -> float32[k, 15]`` leader actions
    (robot units). ``images``: uint8 [n_cams, 3, H, W] (numpy or torch, cameras in
    ``policy.camera_names`` order) or a dict name -> uint8 [H, W, 3]. ``state``: float32[15]
    follower in robot units. Works for any :class:`~dabi_exp.policy.plugin.PolicyModule` (Bi-ACT:
    the latent is z = 0, the prior mean, as in ACT)."""

    def __init__(self, module: PolicyModule, device: str | torch.device = "cpu") -> None:
        self.device = torch.device(device)
        self.module = module.to(self.device).eval()
        self.camera_names: list[str] = list(module.camera_names)
        self.image_shape: tuple[int, int] = tuple(module.image_shape)
        self.chunk_size: int = int(module.chunk_size)
        self.state_dim: int = int(getattr(module, "state_dim", 15))
        self.action_dim: int = int(getattr(module, "action_dim", 15))
        self.config = getattr(module, "cfg", None)
        self.provenance: dict | None = None
        # model.oracle_inputs: the meta.yaml keys this policy is given besides images and state
        # (evaluation hands each trial's true values), and their width; () and 0 for other policies
        self.oracle_inputs: tuple[str, ...] = tuple(getattr(module, "oracle_inputs", ()) or ())
        self.oracle_dim: int = int(getattr(module, "oracle_dim", 0) or 0)

    def _oracle_tensor(self, oracle, rows: int | None) -> torch.Tensor | None:
        """The oracle input as float32 [B, L] (``rows`` None: one observation, [L]); ValueError
        naming model.oracle_inputs when a policy that needs it gets none or the wrong shape."""
        if not self.oracle_inputs:
            if oracle is not None:
                raise ValueError("an oracle input was given to a policy trained without model.oracle_inputs")
            return None
        if oracle is None:
            raise ValueError(f"this policy was trained with model.oracle_inputs={list(self.oracle_inputs)} and "
                             "needs their values with every call (oracle=...); none were given")
        t = torch.as_tensor(np.asarray(oracle, dtype=np.float32))
        want = (self.oracle_dim,) if rows is None else (rows, self.oracle_dim)
        if tuple(t.shape) != want:
            raise ValueError(f"oracle input (model.oracle_inputs={list(self.oracle_inputs)}) has shape "
                             f"{tuple(t.shape)}, expected {want}")
        if not torch.isfinite(t).all():
            raise ValueError(f"oracle input (model.oracle_inputs={list(self.oracle_inputs)}) holds NaN/inf")
        return (t if rows is not None else t.unsqueeze(0)).to(self.device)

    def _images_tensor(self, images) -> torch.Tensor:
        if isinstance(images, Mapping):
            missing = [n for n in self.camera_names if n not in images]
            if missing:
                raise ValueError(f"images lack camera(s) {missing}; policy expects {self.camera_names}")
            arr = np.stack([np.asarray(images[n]) for n in self.camera_names])  # [n, H, W, 3]
            if arr.ndim != 4 or arr.shape[-1] != 3:
                raise ValueError(f"dict images must be uint8 [H, W, 3] each, got stacked shape {arr.shape}")
            t = torch.from_numpy(np.ascontiguousarray(arr.transpose(0, 3, 1, 2)))
        else:
            t = images if isinstance(images, torch.Tensor) else torch.from_numpy(np.ascontiguousarray(images))
        if t.dtype != torch.uint8:
            raise ValueError(f"images must be uint8, got {t.dtype}")
        expected = (len(self.camera_names), 3, *self.image_shape)
        if tuple(t.shape) != expected:
            raise ValueError(f"images shape {tuple(t.shape)} != expected {expected} (cams, 3, H, W)")
        return t.unsqueeze(0).to(self.device)

    @torch.inference_mode()
    def __call__(self, images, state, oracle=None) -> np.ndarray:
        """``oracle``: float32[L], the raw values of ``model.oracle_inputs`` (only for such a policy)."""
        img = self._images_tensor(images)
        st = torch.as_tensor(np.asarray(state, dtype=np.float32), device=self.device)
        if st.shape != (self.state_dim,):
            raise ValueError(f"state shape {tuple(st.shape)} != ({self.state_dim},)")
        orc = self._oracle_tensor(oracle, None)
        if orc is None:  # the call of every policy without oracle inputs, unchanged
            out = self.module.predict_actions(img, st.unsqueeze(0))[0]
        else:
            out = self.module.predict_actions(img, st.unsqueeze(0), oracle=orc)[0]
        return out.cpu().numpy().astype(np.float32, copy=False)

    @torch.inference_mode()
    def predict_batch(self, images, states, oracles=None) -> np.ndarray:
        """``B`` observations at once (lock-step evaluation of B envs): ``images`` uint8
        [B, n_cams, 3, H, W], ``states`` float32 [B, 15] (and ``oracles`` float32 [B, L] for a
        policy with ``model.oracle_inputs``) -> float32 [B, k, 15]. Row b equals
        ``self(images[b], states[b])`` up to float rounding (a batched matmul may sum in another
        order, ~1e-6), so trajectories can differ slightly from one-at-a-time calls."""
        img = images if isinstance(images, torch.Tensor) else torch.from_numpy(np.ascontiguousarray(images))
        expected = (len(self.camera_names), 3, *self.image_shape)
        if img.dtype != torch.uint8 or img.ndim != 5 or tuple(img.shape[1:]) != expected:
            raise ValueError(f"batched images must be uint8 [B, {', '.join(map(str, expected))}], "
                             f"got {img.dtype} {list(img.shape)}")
        st = torch.as_tensor(np.asarray(states, dtype=np.float32))
        if st.shape != (img.shape[0], self.state_dim):
            raise ValueError(f"batched states shape {tuple(st.shape)} != ({img.shape[0]}, {self.state_dim})")
        orc = self._oracle_tensor(oracles, int(img.shape[0]))
        if orc is None:
            out = self.module.predict_actions(img.to(self.device), st.to(self.device))
        else:
            out = self.module.predict_actions(img.to(self.device), st.to(self.device), oracle=orc)
        return out.cpu().numpy().astype(np.float32, copy=False)


def load_policy(checkpoint_path: str | Path, device: str | torch.device = "cpu") -> InferencePolicy:
    """Load ``last.ckpt`` (or any checkpoint train_policy wrote) as the policy class it records.
    The normaliser comes from the checkpoint; pretrained backbone files named in its config are not
    needed (their weights are in the state dict). Raises FileNotFoundError / ValueError for a
    missing or corrupt file."""
    path = Path(checkpoint_path)
    if not path.is_file():
        raise FileNotFoundError(f"policy checkpoint not found: {path}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)  # tensors + plain containers only
    except Exception as exc:
        raise ValueError(f"cannot read policy checkpoint {path}: {exc}") from exc
    if not isinstance(ckpt, dict) or "state_dict" not in ckpt or "hyper_parameters" not in ckpt:
        raise ValueError(f"{path} is not a Bi-ACT Lightning checkpoint (no state_dict / hyper_parameters)")
    try:
        module = module_from_checkpoint(ckpt, str(path))
    except (KeyError, RuntimeError, ValueError) as exc:
        raise ValueError(f"{path} does not match the policy model it describes: {exc}") from exc
    policy = InferencePolicy(module, device=device)
    policy.provenance = ckpt.get("provenance")  # what trained it (None for older checkpoints)
    return policy


BiActPolicy = InferencePolicy  # the name before policies were pluggable


class TemporalEnsembler:
    """ACT's temporal ensembling at camera rate.

    Call ``update(chunk)`` once per step with the policy's new chunk [k, 15] (chunk[0] is for the
    current step). Returns the weighted mean of every prediction made for the current step -- one per
    chunk of the last k steps -- with weights exp(-m*i), i = 0 the OLDEST prediction, normalised.
    ACT's m = 0.01 weighs them almost alike (the oldest a little more); a negative m favours the
    newest predictions, made from the latest images (m = -0.05: the last ~20 chunks carry most).
    Memory is a ring buffer of the last k chunks.
    """

    def __init__(self, chunk_size: int, m: float = 0.01, last: int | None = None) -> None:
        if chunk_size < 1:
            raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
        if last is not None and not 1 <= int(last) <= int(chunk_size):
            raise ValueError(f"ensemble over the last N chunks: N must be in [1, {chunk_size}], got {last}")
        self.chunk_size = int(chunk_size)
        self.m = float(m)
        # None: every chunk that covers the step (ACT); N: only the newest N of them, so a chunk
        # made from the latest images gets at least 1/N of the weight instead of 1/chunk_size
        self.last = None if last is None else int(last)
        self._buf: np.ndarray | None = None
        self.reset()

    def reset(self) -> None:
        self._buf = None
        self.t = 0  # steps seen since reset
        self.spread = ChunkSpread()

    def wants_chunk(self) -> bool:
        return True  # a new chunk every step: each one joins the ensemble

    def stats(self) -> dict:
        return self.spread.as_json()

    def weights(self, n: int) -> np.ndarray:
        w = np.exp(-self.m * np.arange(n, dtype=np.float64))
        return w / w.sum()

    def update(self, chunk: np.ndarray) -> np.ndarray:
        chunk = np.asarray(chunk, dtype=np.float32)
        k = self.chunk_size
        if chunk.ndim != 2 or chunk.shape[0] != k:
            raise ValueError(f"chunk must be [{k}, dim], got {chunk.shape}")
        if self._buf is None:
            self._buf = np.zeros((k, k, chunk.shape[1]), dtype=np.float32)
        elif chunk.shape[1] != self._buf.shape[2]:
            raise ValueError(f"chunk dim {chunk.shape[1]} != {self._buf.shape[2]} of earlier chunks")
        t = self.t
        self._buf[t % k] = chunk
        n = min(t + 1, k) if self.last is None else min(t + 1, k, self.last)
        # chunk predicted at step s (oldest first: s = t-n+1 .. t) holds its guess for t at row t-s
        starts = np.arange(t - n + 1, t + 1)
        preds = self._buf[starts % k, t - starts]  # [n, dim]
        self.t += 1
        w = self.weights(n)
        action = (w[:, None] * preds).sum(0).astype(np.float32)
        self.spread.add_overlap(preds, action, float(w[-1]))
        return action


class ChunkSpread:
    """How much the chunks a rollout executes disagree (a diagnostic; it never moves an action).

    Ensembling: at each step, the spread (standard deviation) of the overlapping chunks' guesses
    for that step, and how far the newest guess is from the executed action with the weight it
    got. Chunk execution: at each re-query, the jump from what the old chunk would have done next
    to what the new chunk does. Angles in rad (mean over the arm joints and the gripper), torques
    in the robot's units (mean over the channels)."""

    def __init__(self) -> None:
        self.n = 0
        self.angle_std = self.torque_std = self.newest_gap = self.newest_weight = 0.0
        self.jumps = 0
        self.angle_jump = self.torque_jump = 0.0

    def add_overlap(self, preds: np.ndarray, action: np.ndarray, newest_weight: float) -> None:
        self.n += 1
        if len(preds) > 1:
            sd = preds.std(0)
            self.angle_std += float(sd[:5].mean())
            self.torque_std += float(sd[10:15].mean()) if preds.shape[1] >= 15 else 0.0
        self.newest_gap += float(np.abs(preds[-1, :5] - action[:5]).mean())
        self.newest_weight += newest_weight

    def add_jump(self, old_next: np.ndarray, new_first: np.ndarray) -> None:
        self.jumps += 1
        d = np.abs(np.asarray(new_first, np.float64) - np.asarray(old_next, np.float64))
        self.angle_jump += float(d[:5].mean())
        self.torque_jump += float(d[10:15].mean()) if d.shape[0] >= 15 else 0.0

    def as_json(self) -> dict:
        out: dict = {}
        if self.n:
            out.update(overlap_angle_std_rad=round(self.angle_std / self.n, 5),
                       overlap_torque_std=round(self.torque_std / self.n, 5),
                       newest_vs_action_angle_rad=round(self.newest_gap / self.n, 5),
                       newest_weight=round(self.newest_weight / self.n, 4))
        if self.jumps:
            out.update(requery_angle_jump_rad=round(self.angle_jump / self.jumps, 5),
                       requery_torque_jump=round(self.torque_jump / self.jumps, 5), requeries=self.jumps)
        return out


class ChunkExecutor:
    """Chunk execution, open loop: a new chunk every ``k`` steps, its first ``k`` actions executed
    in turn (ACT on its real robot, Diffusion Policy's predict 16 / execute 8). ``k`` = 1 is the
    first action of every chunk. :meth:`wants_chunk` says when the policy must be called; between
    re-queries :meth:`update` takes ``None``."""

    def __init__(self, chunk_size: int, k: int) -> None:
        if not 1 <= int(k) <= int(chunk_size):
            raise ValueError(f"eval.execute_k must be in [1, chunk size {chunk_size}], got {k}")
        self.chunk_size, self.k = int(chunk_size), int(k)
        self.reset()

    def reset(self) -> None:
        self._chunk: np.ndarray | None = None
        self._i = 0
        self.spread = ChunkSpread()

    def wants_chunk(self) -> bool:
        return self._chunk is None or self._i >= self.k

    def update(self, chunk: np.ndarray | None) -> np.ndarray:
        if chunk is not None:
            chunk = np.asarray(chunk, dtype=np.float32)
            if chunk.ndim != 2 or chunk.shape[0] != self.chunk_size:
                raise ValueError(f"chunk must be [{self.chunk_size}, dim], got {chunk.shape}")
            if self._chunk is not None and self._i < self.chunk_size:
                self.spread.add_jump(self._chunk[self._i], chunk[0])
            self._chunk, self._i = chunk, 0
        elif self.wants_chunk():
            raise ValueError(f"ChunkExecutor: a new chunk is due (every {self.k} steps), got None")
        action = self._chunk[self._i]
        self._i += 1
        return action

    def stats(self) -> dict:
        return self.spread.as_json()
