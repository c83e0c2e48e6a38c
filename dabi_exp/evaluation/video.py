"""mp4 of a rollout: the cameras side by side at camera rate (OpenCV, no extra dependency)."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np


class RolloutVideo:
    def __init__(self, path: Path, camera_names, fps: float):
        self.path = Path(path)
        self.tmp = self.path.with_name(f".{self.path.stem}.tmp.mp4")  # renamed when complete
        self.camera_names = list(camera_names)
        self.fps = fps
        self.writer = None

    def __call__(self, obs) -> None:
        frame = np.concatenate([obs.images[n] for n in self.camera_names], axis=1)
        if self.writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            h, w = frame.shape[:2]
            self.writer = cv2.VideoWriter(str(self.tmp), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (w, h))
        self.writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))

    def close(self) -> Path | None:
        if self.writer is None:
            return None
        self.writer.release()
        os.replace(self.tmp, self.path)
        return self.path
