"""A served trial as a recording: what the robot sent and what it applied, one row per camera
period, written in the recordings format (docs/design.md §3) so a failed trial can be opened with
``dabi-view``, loaded with ``load_dataset`` and replayed.

:class:`TrialRecorder` sits in the robot-side loop (``RobotLoop.recorder``): each
:meth:`~dabi_exp.deploy.robot_loop.RobotLoop.tick` hands it the observation it sent (the
follower's state with its stamp, each camera's latest frame with its stamp) and the command the
robot applied for the period (a new command, the kept one, or the hold). In the recording the
follower is that state, the leader is the applied command, and each camera holds the frame it
sent that period (a frame sent again because no newer one came is stored again), stamped with the
period: what the policy was given when. The camera's own stamps are in ``meta.yaml``
(``capture_t``, s; a repeat shows as the same stamp twice), so a camera that jitters or drops
frames never makes the recording's rates unreadable. A period whose
state is not finite (NaN/inf, which the server refuses) has no row, the format holding finite
numbers only; ``meta.yaml`` counts such periods. The robot rows
are at the loop's rate (the camera period), not the rig's 1 kHz: that is what the loop sees; a
rig's own 1 kHz log (a ROS 2 bag, ``dabi-convert input=ros2``) is the full-rate record.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dabi_exp.formats.recording import (
    CameraStream,
    Episode,
    load_dataset_info,
    save_episode,
    write_dataset_info,
)


class TrialRecorder:
    """The rows of one trial (cleared by ``RobotLoop.start``), saved with :meth:`save`."""

    def __init__(self, camera_names, camera_hz: float) -> None:
        self.camera_names = list(camera_names)
        self.camera_hz = float(camera_hz)
        self.clear()

    def clear(self) -> None:
        self.t: list[float] = []
        self.follower: list[np.ndarray] = []
        self.leader: list[np.ndarray] = []
        self.kinds: list[str] = []
        self.unrecorded = 0  # periods whose state or command was not finite (no row)
        self.frames: dict[str, list[np.ndarray]] = {c: [] for c in self.camera_names}
        self.frame_t: dict[str, list[float]] = {c: [] for c in self.camera_names}
        self.capture_t: dict[str, list[float]] = {c: [] for c in self.camera_names}

    def __len__(self) -> int:
        return len(self.t)

    def add(self, state_t: float, state: np.ndarray, frames: dict, command: np.ndarray, kind: str) -> None:
        """One period: the observation sent and the command applied (``kind``: Decision.kind)."""
        if not (np.isfinite(state_t) and np.isfinite(state).all() and np.isfinite(command).all()):
            self.unrecorded += 1  # the format holds finite numbers only; the server refused it anyway
            return
        if self.t and not state_t > self.t[-1]:
            return  # a repeated stamp adds no row (the format needs strictly increasing times)
        self.t.append(float(state_t))
        self.follower.append(np.asarray(state, dtype=np.float32).copy())
        self.leader.append(np.asarray(command, dtype=np.float32).copy())
        self.kinds.append(str(kind))
        for name in self.camera_names:
            # the frame sent this period, stamped with the period (what the policy was given when),
            # so the recording's cameras run at the loop's rate however a camera jitters or drops
            # frames; the camera's own stamp is kept in meta.yaml (capture_t: a repeat shows as
            # the same stamp twice)
            stamp, image = frames[name]
            self.frame_t[name].append(float(state_t))
            self.capture_t[name].append(float(stamp))
            self.frames[name].append(np.asarray(image, dtype=np.uint8).copy())

    def episode(self, meta: dict) -> Episode:
        if len(self.t) < 2:
            raise ValueError(f"a trial recording needs at least 2 periods, got {len(self.t)}")
        kinds = {k: self.kinds.count(k) for k in dict.fromkeys(self.kinds)}
        cameras = {c: CameraStream(np.asarray(self.frame_t[c]), np.stack(self.frames[c])) for c in self.camera_names}
        return Episode(np.asarray(self.t), np.stack(self.leader), np.stack(self.follower), cameras,
                       meta={**meta, "source": "served_trial", "periods": len(self.t), "applied": kinds,
                             "unrecorded_periods": self.unrecorded,
                             "capture_t": {c: [round(t, 6) for t in self.capture_t[c]] for c in self.camera_names}})

    def save(self, root: str | Path, name: str, meta: dict, task: str) -> Path:
        """Write the trial as ``root/name`` (atomically; a rerun of the trial replaces it) and
        ``root/dataset.yaml`` (the loop's rates) if ``root`` has none yet."""
        root = Path(root)
        root.mkdir(parents=True, exist_ok=True)
        if not (root / "dataset.yaml").is_file():
            write_dataset_info(root, robot_hz=self.camera_hz, cameras={c: self.camera_hz for c in self.camera_names},
                               task=task, recorded_by="dabi_exp.deploy.trial_recording")
        else:
            info = load_dataset_info(root)
            if float(info["robot_hz"]) != self.camera_hz:
                raise ValueError(f"{root / 'dataset.yaml'}: holds trials recorded at {info['robot_hz']} Hz, "
                                 f"this one runs at {self.camera_hz} Hz; record into another folder")
        return save_episode(self.episode(meta), root / name)
