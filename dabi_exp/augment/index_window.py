"""Index-based methods of the paper: frame ``i`` is anchored at robot sample ``a0 + i*R``.

They assume synchronised streams at fixed intervals, as the paper does (§IV-C): after the first
frame, no timestamp is consulted, only sample counts. ``a0`` is the robot sample nearest the first
frame, so a camera that starts a few ticks after the robot is still aligned. Timestamp jitter
below half a period changes nothing (counts are counts).

Dropped frames: after a missing frame every later frame would be paired ``R`` samples too early,
silently. So these methods check the assumption itself: index pairing is right only while every
frame lies within half a camera period (``R`` robot samples) of the sample it is paired with, up
to one offset common to all frames (the median). A dropped frame moves every frame after it a
whole period off, and so does a camera clock that drifts half a period from the robot's; either
is refused, with an error that points to ``augment=nearest`` (which anchors each frame on its own
timestamp). Jitter alone never is: its ``+-jitter_s`` stays inside the half period. A check on
the gap between consecutive frames cannot tell the two apart once the jitter passes a quarter
period (two neighbours jittered apart are as far apart as a gap with a drop), so it is used only
with an explicit ``window.ratio``, which overrides the clocks: there a gap of more than 1.5 median
camera periods is taken for a drop. We refuse rather than re-anchor on timestamps so that
Methods 1-3 stay exactly the paper's methods.
"""

from __future__ import annotations

import numpy as np

from dabi_exp.augment.base import AugmentConfigError, Augmenter, median_period

OFF_SLOT = 0.5  # a frame this many camera periods from its index-paired sample is on the wrong one
DROP_GAP = 1.5  # with an explicit ratio: a frame gap longer than this many median periods is a drop


def nearest_index(robot_t: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the robot sample nearest to each time in ``t`` (ties go to the earlier one)."""
    robot_t = np.asarray(robot_t, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    right = np.clip(np.searchsorted(robot_t, t), 1, len(robot_t) - 1)
    left = right - 1
    pick_right = (robot_t[right] - t) < (t - robot_t[left])
    return np.where(pick_right, right, left).astype(np.int64)


class IndexWindowAugmenter(Augmenter):
    """Copies at fixed sample offsets from each frame's anchor; subclasses choose the offsets."""

    def offsets(self, ratio: int) -> np.ndarray:
        raise NotImplementedError

    def check_frames_on_their_slots(self, robot_t: np.ndarray, frame_t: np.ndarray, ratio: int,
                                    anchors: np.ndarray) -> None:
        """Refuse a stream where some frame is not paired with the robot sample of its own slot."""
        inside = anchors < len(robot_t)
        if inside.sum() < 2:
            return
        period = ratio * median_period(robot_t, "robot")  # the camera period the pairing assumes
        offset = frame_t[inside] - robot_t[anchors[inside]]
        off = (offset - np.median(offset)) / period  # in camera periods, about 0 for every frame
        bad = np.flatnonzero(np.abs(off) >= OFF_SLOT)
        if bad.size:
            i = int(bad[0])
            self.refuse(f"{bad.size} of {off.size} camera frames lie half a period or more from the "
                        f"sample their index pairs them with (first: frame {i}, {off[i]:+.2f} periods at "
                        f"t = {frame_t[i]:.4f} s): the stream has dropped frames (or a clock that drifts "
                        f"from the robot's)")

    def check_no_frame_gaps(self, frame_t: np.ndarray) -> None:
        """With an explicit ratio: refuse a gap of more than DROP_GAP median camera periods."""
        period = median_period(frame_t, "camera")
        gaps = np.flatnonzero(np.diff(frame_t) > DROP_GAP * period)
        if gaps.size:
            i = int(gaps[0]) + 1
            self.refuse(f"the camera stream has {gaps.size} gap(s) of dropped frames (first before frame "
                        f"{i}: {(frame_t[i] - frame_t[i - 1]) / period:.1f} periods at t = {frame_t[i]:.4f} s)")

    def refuse(self, what: str) -> None:
        raise AugmentConfigError(
            f"{type(self).__name__} pairs frames with robot samples by index, but {what}; every later "
            f"frame would be paired with the wrong robot sample. Use augment=nearest (timestamp "
            f"matching), or record without drops (source.camera.drop_prob=0)")

    def plans(self, robot_t: np.ndarray, frame_t: np.ndarray) -> list[np.ndarray]:
        robot_t = np.asarray(robot_t, dtype=np.float64)
        frame_t = np.asarray(frame_t, dtype=np.float64)
        ratio = int(self.resolve_ratio(robot_t, frame_t))
        n_robot = len(robot_t)
        a0 = int(nearest_index(robot_t, frame_t[:1])[0])
        anchors = a0 + ratio * np.arange(len(frame_t), dtype=np.int64)
        if self.ratio is None:  # ratio: auto, so the clocks are trusted to place each frame
            self.check_frames_on_their_slots(robot_t, frame_t, ratio, anchors)
        else:
            self.check_no_frame_gaps(frame_t)
        plans = []
        for j in self.window_offsets(self.offsets(ratio), ratio):
            idx = anchors + int(j)
            plans.append(np.where((idx >= 0) & (idx < n_robot), idx, -1).astype(np.int64))
        return plans


class Downsample(IndexWindowAugmenter):
    """Method 1: one copy, each frame with the robot sample aligned with it (offset 0)."""

    def __init__(self, ratio="auto", **_window):
        # copies/stride/extra do not apply: downsampling is a single copy at offset 0.
        super().__init__(ratio=ratio, copies=1)

    def offsets(self, ratio: int) -> np.ndarray:
        return np.zeros(1, dtype=np.int64)


class Forward(IndexWindowAugmenter):
    """Method 2: copies from this frame until the next one, offsets ``stride * (0 .. C-1)``."""

    def offsets(self, ratio: int) -> np.ndarray:
        return self.stride * np.arange(self.n_copies(ratio), dtype=np.int64)


class Dabi(IndexWindowAugmenter):
    """Method 3 (DABI): a window centred on the frame, ``-floor(N/2) .. ceil(N/2)`` for R = N+1."""

    def offsets(self, ratio: int) -> np.ndarray:
        return self.symmetric_offsets(self.n_copies(ratio))
