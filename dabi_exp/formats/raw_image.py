"""The pixel layout of a raw ``sensor_msgs/Image``: rows of ``step`` bytes, each holding ``width``
pixels of 1 (mono8) or 3 (rgb8, bgr8) uint8 channels, possibly padded at the row's end.

Both ends of the ROS 2 path read it: the bag converter (:mod:`dabi_exp.formats.ros2`, which writes
the frames as PNG) and the live node's message mapping (:mod:`dabi_exp.deploy.ros2_messages`,
which hands the policy RGB), so the buffer checks live here once."""

from __future__ import annotations

import numpy as np

RAW_ENCODINGS = ("rgb8", "bgr8", "mono8")


def raw_image_pixels(height: int, width: int, encoding: str, step: int, data) -> np.ndarray:
    """uint8[H, W, C] in the message's own channel order (C = 1 for mono8, else 3), without the
    rows' padding; ValueError naming what is wrong for an unsupported encoding or a buffer
    shorter than ``height`` rows of ``step`` bytes (or a ``step`` shorter than a row)."""
    if encoding not in RAW_ENCODINGS:
        raise ValueError(f"encoding {encoding!r} is not supported (use one of {list(RAW_ENCODINGS)})")
    channels = 1 if encoding == "mono8" else 3
    h, w, step = int(height), int(width), int(step)
    buf = np.frombuffer(bytes(data), dtype=np.uint8)
    if step < w * channels:
        raise ValueError(f"step {step} is shorter than a row of {w} {encoding} pixels "
                         f"({w * channels} bytes)")
    if buf.size < h * step:
        raise ValueError(f"{h}x{w} {encoding} needs {h * w * channels} bytes, the message has "
                         f"{buf.size} (step {step})")
    return buf[: h * step].reshape(h, step)[:, : w * channels].reshape(h, w, channels)
