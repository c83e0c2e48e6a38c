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
is refused (unless ``window.off_slot=pair``), with an error that points to ``augment=nearest``
(which anchors each frame on its own timestamp). Jitter alone never is: its ``+-jitter_s`` stays
inside the half period. A check on
the gap between consecutive frames cannot tell the two apart once the jitter passes a quarter
period (two neighbours jittered apart are as far apart as a gap with a drop), so it is used only
with an explicit ``window.ratio``, which overrides the clocks: there a gap of more than 1.5 median
camera periods is taken for a drop. We refuse rather than re-anchor on timestamps so that
Methods 1-3 stay exactly the paper's methods.

``window.off_slot=pair`` pairs such a stream by index anyway, as the paper's methods would on a
real camera that drops frames or drifts: every frame after a drop, or past half a period of
drift, is paired with a robot sample of another slot. The recording is used as it is (nothing is
re-anchored) and a warning counts the frames that went wrong. It exists so that a timing study
can measure what index pairing costs on such a camera; the default stays ``refuse``.
"""

from __future__ import annotations

import logging

import numpy as np

from dabi_exp.augment.base import AugmentConfigError, Augmenter, median_period

log = logging.getLogger(__name__)

OFF_SLOT = 0.5  # a frame this many camera periods from its index-paired sample is on the wrong one
DROP_GAP = 1.5  # with an explicit ratio: a frame gap longer than this many median periods is a drop
OFF_SLOT_RULES = ("refuse", "pair")  # window.off_slot: what an index method does with off-slot frames
STEP_WINDOW = 15  # frames per median when locating a drop: the median of 15 jittered offsets is steady


def nearest_index(robot_t: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the robot sample nearest to each time in ``t`` (ties go to the earlier one)."""
    robot_t = np.asarray(robot_t, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    right = np.clip(np.searchsorted(robot_t, t), 1, len(robot_t) - 1)
    left = right - 1
    pick_right = (robot_t[right] - t) < (t - robot_t[left])
    return np.where(pick_right, right, left).astype(np.int64)


def where_slots_step(off: np.ndarray) -> str:
    """Where the frames' offsets (in periods) step by half a period or more, as text for an error.

    A drop moves every later frame one period off, so the offsets step there. Jitter (up to half a
    period per frame) hides the step from any single pair, and the median offset that the check
    measures from leans toward the side with more frames, so the first off-slot frame need not be
    near the drop. The medians of the STEP_WINDOW frames before and after each frame show it plainly.
    A drifting clock has no step, and then no place is named.
    """
    k = STEP_WINDOW
    if off.size < 2 * k:
        return ""
    medians = np.median(np.lib.stride_tricks.sliding_window_view(off, k), axis=1)
    jumps = medians[k:] - medians[:-k]  # jumps[j]: frames j+k.. against frames j..j+k-1
    j = int(np.argmax(np.abs(jumps)))
    if abs(jumps[j]) < OFF_SLOT:
        return ""
    # Refine to the frame: with jitter under half a period the two levels do not overlap, so the drop
    # is the split of the 2k frames around the step that leaves fewest of them on the wrong side of
    # the midpoint (wrong[s]: "after" frames before s plus "before" frames from s on).
    near = off[j:j + 2 * k]
    after = (near > (medians[j] + medians[j + k]) / 2) == (jumps[j] > 0)
    after_before_s = np.concatenate(([0], np.cumsum(after)))
    wrong = after_before_s + (after.size - after.sum()) - (np.arange(after.size + 1) - after_before_s)
    return f" (the offset steps {jumps[j]:+.2f} periods at frame {j + int(np.argmin(wrong))})"


class IndexWindowAugmenter(Augmenter):
    """Copies at fixed sample offsets from each frame's anchor; subclasses choose the offsets."""

    def __init__(self, ratio="auto", copies="auto", stride=1, extra="after", off_slot="refuse"):
        super().__init__(ratio=ratio, copies=copies, stride=stride, extra=extra)
        if off_slot not in OFF_SLOT_RULES:
            raise AugmentConfigError(f"window.off_slot must be one of {', '.join(OFF_SLOT_RULES)}, "
                                     f"got {off_slot!r}")
        self.off_slot = off_slot
        self.off_slot_frames = 0  # frames the last plans() call paired off their own slot (off_slot=pair)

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
            self.refuse(f"{bad.size} of {off.size} camera frames lie half a period or more off the slot "
                        f"their index pairs them with{where_slots_step(off)}: the stream has dropped frames "
                        f"(or a clock that drifts from the robot's)", bad.size)

    def check_no_frame_gaps(self, frame_t: np.ndarray) -> None:
        """With an explicit ratio: refuse a gap of more than DROP_GAP median camera periods."""
        period = median_period(frame_t, "camera")
        gaps = np.flatnonzero(np.diff(frame_t) > DROP_GAP * period)
        if gaps.size:
            i = int(gaps[0]) + 1
            self.refuse(f"the camera stream has {gaps.size} gap(s) of dropped frames (first before frame "
                        f"{i}: {(frame_t[i] - frame_t[i - 1]) / period:.1f} periods at t = {frame_t[i]:.4f} s)",
                        len(frame_t) - i)

    def refuse(self, what: str, frames_off: int) -> None:
        """Stop on an off-slot stream, or (``window.off_slot=pair``) count its frames and go on."""
        if self.off_slot == "pair":
            self.off_slot_frames += int(frames_off)
            log.warning("%s pairs by index anyway (window.off_slot=pair): %s", type(self).__name__, what)
            return
        raise AugmentConfigError(
            f"{type(self).__name__} pairs frames with robot samples by index, but {what}; every frame "
            f"after a drop would be paired with the wrong robot sample. Use augment=nearest (timestamp "
            f"matching), record without drops (source.camera.drop_prob=0), or set window.off_slot=pair "
            f"to pair by index anyway, as the paper's method would")

    def plans(self, robot_t: np.ndarray, frame_t: np.ndarray) -> list[np.ndarray]:
        robot_t = np.asarray(robot_t, dtype=np.float64)
        frame_t = np.asarray(frame_t, dtype=np.float64)
        self.off_slot_frames = 0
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

    def __init__(self, ratio="auto", off_slot="refuse", **_window):
        # copies/stride/extra do not apply: downsampling is a single copy at offset 0.
        super().__init__(ratio=ratio, copies=1, off_slot=off_slot)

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
