"""The augmenter contract (docs/design.md §4): one episode's timestamps -> index plans, one per copy.

``plan[i]`` is the robot sample paired with camera frame ``i`` in that copy, ``-1`` when the
frame is dropped from the copy (its window runs off the recording). Plans are cheap index arrays:
an augmented dataset never copies an image.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np


class AugmentConfigError(ValueError):
    """An augmenter or window parameter is invalid; the message says which and what to change."""


# Index pairing needs the ratio to 1 %. Camera jitter of nearly half a period spreads single
# frame-to-frame periods over ±0.9 periods, and moves their median over a 15 s stream by up to
# 2 % (6 of 80 sim streams with ±4.5 ms jitter at 100 Hz measured more than 1 % off 10 samples
# per frame). A period measured over RATIO_SPAN frames weighs each frame's jitter a tenth: the
# same 80 streams measured within 0.2 %. Spans that hold a dropped frame are long, so this needs
# fewer than 1 in 2 * RATIO_SPAN frames dropped: index pairing refuses any drop anyway, and
# timestamp matching keeps single-frame periods.
RATIO_SPAN = 10


def median_period(t: np.ndarray, what: str, span: int = 1) -> float:
    """The median over the stream of the time ``span`` samples take, per sample."""
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or len(t) < 2:
        raise AugmentConfigError(f"{what} timestamps need at least 2 samples, got shape {t.shape}")
    span = min(span, len(t) - 1)
    dt = float(np.median(t[span:] - t[:-span])) / span
    if not dt > 0:
        raise AugmentConfigError(f"{what} timestamps are not increasing (median period {dt})")
    return dt


def measured_ratio(robot_t: np.ndarray, frame_t: np.ndarray, span: int = 1) -> float:
    """Robot samples per camera frame, from the median periods of both streams over ``span``
    samples (1: frame to frame; RATIO_SPAN: precise under jitter, for index pairing)."""
    return median_period(frame_t, "camera", span) / median_period(robot_t, "robot", span)


def _parse_auto_or_number(value, key: str, integer: bool):
    if value is None or (isinstance(value, str) and value == "auto"):
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise AugmentConfigError(f"window.{key} must be 'auto' or a number, got {value!r}")
    if integer:
        if float(value) != int(value):
            raise AugmentConfigError(f"window.{key} must be a whole number, got {value}")
        value = int(value)
        if value < 1:
            raise AugmentConfigError(f"window.{key} must be >= 1, got {value}")
        return value
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise AugmentConfigError(f"window.{key} must be positive, got {value}")
    return value


class Augmenter(ABC):
    """Base of every augmenter: subclasses implement :meth:`plans`.

    A user augmenter only needs ``plans``; this base adds the window parameters shared by the
    built-in methods (``ratio``, ``copies``, ``stride``, ``extra``), validated at construction so
    a bad config fails when the app starts, not mid-training.
    """

    #: index-based methods need an integer ratio; timestamp-based ones do not.
    needs_integer_ratio: bool = True

    def __init__(self, ratio="auto", copies="auto", stride=1, extra="after"):
        self.ratio = _parse_auto_or_number(ratio, "ratio", integer=False)
        self.copies = _parse_auto_or_number(copies, "copies", integer=True)
        stride_value = _parse_auto_or_number(stride, "stride", integer=True)
        self.stride = 1 if stride_value is None else stride_value
        if extra not in ("after", "before"):
            raise AugmentConfigError(f"window.extra must be 'after' or 'before', got {extra!r}")
        self.extra = extra
        if self.ratio is not None and self.needs_integer_ratio:
            self._integer_ratio(self.ratio, "window.ratio")
        if self.ratio is not None and self.copies is not None:
            self.check_window_span(self.stride * (self.copies - 1), self.ratio)

    # -- helpers shared by the built-in methods ---------------------------------------------
    def _integer_ratio(self, ratio: float, source: str) -> int:
        r = round(ratio)
        if r < 1 or abs(ratio - r) > 1e-2 * max(r, 1):
            raise AugmentConfigError(
                f"{type(self).__name__} pairs frames with robot samples by index and needs an "
                f"integer robot/camera ratio, but {source} is {ratio:.4g}; use augment=nearest "
                f"(timestamp matching) for non-integer rates"
            )
        return int(r)

    def resolve_ratio(self, robot_t: np.ndarray, frame_t: np.ndarray) -> float:
        """The configured ratio, or the one measured from the timestamps when ``auto``."""
        if self.ratio is not None:
            return self._integer_ratio(self.ratio, "window.ratio") if self.needs_integer_ratio \
                else self.ratio
        r = measured_ratio(robot_t, frame_t, RATIO_SPAN if self.needs_integer_ratio else 1)
        return self._integer_ratio(r, "the ratio measured from the timestamps (ratio: auto)") \
            if self.needs_integer_ratio else r

    def n_copies(self, ratio: float) -> int:
        return self.copies if self.copies is not None else max(1, int(round(ratio)))

    def symmetric_offsets(self, copies: int) -> np.ndarray:
        """DABI's window: ``-floor((C-1)/2) .. ceil((C-1)/2)`` (``extra: after``), times stride."""
        n = copies - 1
        lo, hi = (n // 2, n - n // 2) if self.extra == "after" else (n - n // 2, n // 2)
        return self.stride * np.arange(-lo, hi + 1, dtype=np.int64)

    def check_window_span(self, span: int, ratio: float) -> None:
        """The copies' offsets must lie within one camera period (``span < ratio`` samples): a
        wider window pairs a frame with robot samples of a neighbouring frame, silently."""
        if span >= ratio:
            copies = self.copies if self.copies is not None else "auto"
            fit = max(1, int((math.ceil(ratio) - 1) // max(1, (span // self.stride))))
            raise AugmentConfigError(
                f"window.stride={self.stride} with window.copies={copies} spreads the copies over "
                f"{span + 1} robot samples, more than one camera period ({ratio:g} samples); use "
                f"window.stride <= {fit} or fewer window.copies")

    def check_ratio(self, ratio: float) -> None:
        """Check the window against a ratio known before any data is read (e.g. the sim's
        ``robot_hz / camera_hz``), so a bad ``window.*`` fails when the app starts.

        The pipeline calls this for every augmenter, a user's too, on a sim source with
        ``window.ratio: auto``: one that took the window parameters (``Augmenter.__init__``) gets
        the integer-ratio check (``needs_integer_ratio``) and the window-span check; one that did
        not has no window to check here (override this for a check of your own)."""
        if not hasattr(self, "stride"):  # Augmenter.__init__ never ran: no window parameters
            return
        if self.needs_integer_ratio:
            ratio = self._integer_ratio(ratio, "the configured robot/camera rates")
        self.check_window_span(self.stride * (self.n_copies(ratio) - 1), ratio)

    def window_offsets(self, offsets: np.ndarray, ratio: float) -> np.ndarray:
        """``offsets`` after :meth:`check_window_span`."""
        offsets = np.asarray(offsets, dtype=np.int64)
        self.check_window_span(int(offsets.max() - offsets.min()) if len(offsets) else 0, ratio)
        return offsets

    @abstractmethod
    def plans(self, robot_t: np.ndarray, frame_t: np.ndarray) -> list[np.ndarray]:
        """One int64 array per augmented copy, ``len(frame_t)`` long, robot index or -1."""

    def state_transform(self, episodes, frame_times):
        """Optional hook beyond index plans (default: none). Return ``None``, or a function
        ``f(state, episode, copy, frame) -> state`` that the dataset applies to the follower state
        of every sample it serves. ``episodes`` are the dataset's episodes and ``frame_times`` their
        reference camera timestamps, so a hook can size itself from the data once (the ``noise``
        control does). Plans stay pure index arrays either way: no image is ever copied.

        (Named ``state_noise`` before ``model.state_noise``, the policy's own training-time noise,
        made the name mean two things; an augmenter that still defines ``state_noise`` is called
        through it.)"""
        legacy = getattr(type(self), "state_noise", None)
        return legacy(self, episodes, frame_times) if legacy is not None else None

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(ratio={self.ratio or 'auto'}, copies={self.copies or 'auto'}, "
                f"stride={self.stride}, extra={self.extra!r})")
