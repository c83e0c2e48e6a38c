"""Small synthetic recordings in the real format, for tests and benchmarks (no sim needed).

Smooth leader trajectories with a lagging follower and opposing torques, and camera frames that
show a blob moving with the first joint, so a policy can actually learn something from them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dabi_exp.formats.recording import (
    N_JOINTS,
    CameraStream,
    Episode,
    save_episode,
    write_dataset_info,
)


def synthetic_episode(duration: float = 2.0, robot_hz: float = 1000, camera_hz: float = 100,
                      image_shape: tuple[int, int] = (96, 128), cameras=("overhead", "gripper"),
                      seed: int = 0, frame_jitter: float = 0.0, object_name: str = "foam_ball") -> Episode:
    rng = np.random.default_rng(seed)
    n = int(round(duration * robot_hz)) + 1
    t = np.arange(n) / robot_hz
    phase = rng.uniform(0, 2 * np.pi, N_JOINTS)
    freq = rng.uniform(0.2, 0.6, N_JOINTS)
    angle = 0.5 * np.sin(2 * np.pi * freq * t[:, None] + phase)
    velocity = np.gradient(angle, t, axis=0)
    torque = 0.1 * np.cos(2 * np.pi * freq * t[:, None] + phase)
    leader = np.concatenate([angle, velocity, torque], axis=1).astype(np.float32)
    lag = 5  # the follower tracks the leader a few ticks late, with the opposite torque
    follower = np.concatenate([np.roll(angle, lag, 0), np.roll(velocity, lag, 0), -torque], axis=1)
    follower[:lag] = follower[lag]
    n_frames = int(np.floor(duration * camera_hz)) + 1
    frame_t = np.arange(n_frames) / camera_hz
    if frame_jitter:
        frame_t = frame_t + rng.uniform(-frame_jitter, frame_jitter, n_frames) / camera_hz
        frame_t = np.clip(np.sort(frame_t), t[0], t[-1])
    h, w = image_shape
    yy, xx = np.mgrid[0:h, 0:w]
    streams = {}
    for c, name in enumerate(cameras):
        frames = np.empty((n_frames, h, w, 3), np.uint8)
        idx = np.clip(np.searchsorted(t, frame_t), 0, n - 1)
        for i, k in enumerate(idx):
            cx = w * (0.5 + 0.35 * angle[k, 0]) if c == 0 else w * (0.5 + 0.35 * angle[k, 1])
            cy = h * (0.5 + 0.35 * angle[k, 2])
            blob = ((xx - cx) ** 2 + (yy - cy) ** 2) < (0.12 * h) ** 2
            frames[i] = (40, 60, 80)
            frames[i][blob] = (220, 80 + 60 * c, 40)
        streams[name] = CameraStream(t=frame_t, frames=frames)
    meta = {"object": object_name, "trained": True, "source": "synthetic", "seed": int(seed)}
    return Episode(robot_t=t, leader=leader, follower=follower.astype(np.float32), cameras=streams, meta=meta)


def write_synthetic_dataset(root: str | Path, n_episodes: int = 2, **kwargs) -> Path:
    """Write ``n_episodes`` synthetic episodes (seeds 0..n-1) as a dataset under ``root``."""
    root = Path(root)
    cams = kwargs.get("cameras", ("overhead", "gripper"))
    write_dataset_info(root, robot_hz=kwargs.get("robot_hz", 1000),
                       cameras={c: kwargs.get("camera_hz", 100) for c in cams})
    for i in range(n_episodes):
        save_episode(synthetic_episode(seed=i, **kwargs), root / f"episode_{i:04d}")
    return root
