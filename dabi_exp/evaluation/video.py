"""mp4 of a rollout: the cameras side by side at camera rate, H.264 so browsers and TensorBoard play it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dabi_exp.formats.h264 import H264Writer


class RolloutVideo:
    def __init__(self, path: Path, camera_names, fps: float):
        self.path = Path(path)
        self.camera_names = list(camera_names)
        self.fps = fps
        self.writer = H264Writer(self.path, fps)  # renamed into place when closed

    def __call__(self, obs) -> None:
        self.writer.write(np.concatenate([obs.images[n] for n in self.camera_names], axis=1))

    def close(self) -> Path | None:
        return self.writer.close()
