"""Camera timing of a real rig (``source.camera``): latency, timestamp jitter, dropped frames.

Frame ``i`` is due at ``i / camera_hz`` on the robot clock. On a real rig the picture reaches the
host ``latency_s`` after the scene it shows, and its host timestamp wanders a little, so:

* content: frame ``i`` shows the scene at tick ``i·R − round(latency_s·robot_hz)`` (clamped to the
  first tick: before the episode starts the scene is the start scene);
* timestamp: ``i / camera_hz + u_i``, ``u_i ~ U(−jitter_s, +jitter_s)``, clamped into the robot
  time span (the recording contract keeps frames inside it); jitter below half a period keeps the
  timestamps strictly increasing;
* drops: each frame is missing from the stream with probability ``drop_prob`` (never so many that
  fewer than two frames remain).

The same :class:`FrameSchedule` drives the demo recorder (which frames to render when, which
timestamps to write) and the rollout env (the policy gets the latest frame whose timestamp has
passed, with the state at the query tick). Each camera gets its own draws.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .placement import u64

CAMERA_STREAM = 13  # np.random.default_rng([seed, 13, camera index])


@dataclass(frozen=True)
class CameraTiming:
    latency_s: float = 0.0
    jitter_s: float = 0.0
    drop_prob: float = 0.0
    robot_hz: float = 1000.0
    camera_hz: float = 100.0

    @classmethod
    def from_cfg(cls, camera_cfg, robot_hz: float, camera_hz: float) -> CameraTiming:
        """``source.camera`` (None or missing keys = ideal camera). ValueError names the key."""
        get = (lambda k: 0.0) if camera_cfg is None else (lambda k: camera_cfg.get(k, 0.0))
        vals = {}
        for key in ("latency_s", "jitter_s", "drop_prob"):
            try:
                vals[key] = float(get(key))
            except (TypeError, ValueError):
                raise ValueError(f"source.camera.{key} must be a number, got {get(key)!r}") from None
            if not np.isfinite(vals[key]) or vals[key] < 0:
                raise ValueError(f"source.camera.{key} must be >= 0, got {vals[key]}")
        period = 1.0 / float(camera_hz)
        if vals["jitter_s"] >= 0.5 * period:
            raise ValueError(f"source.camera.jitter_s={vals['jitter_s']} must be below half a camera period "
                             f"({0.5 * period:g} s) so that timestamps stay in order")
        if vals["drop_prob"] >= 1:
            raise ValueError(f"source.camera.drop_prob must be below 1, got {vals['drop_prob']}")
        return cls(robot_hz=float(robot_hz), camera_hz=float(camera_hz), **vals)

    @property
    def ratio(self) -> int:
        return int(round(self.robot_hz / self.camera_hz))

    @property
    def latency_ticks(self) -> int:
        return int(round(self.latency_s * self.robot_hz))

    @property
    def ideal(self) -> bool:
        return self.latency_s == 0 and self.jitter_s == 0 and self.drop_prob == 0

    def rng(self, seed: int, camera_index: int) -> np.random.Generator:
        return np.random.default_rng([u64(seed), CAMERA_STREAM, int(camera_index)])

    def draw(self, first: int, count: int, rng: np.random.Generator, last_tick: int | None = None):
        """Frames ``first .. first+count-1``: (stamp float64, content tick int64, kept bool).
        Draws come in frame order from ``rng``, so drawing in pieces gives the same frames."""
        i = np.arange(first, first + count, dtype=np.int64)
        draws = rng.random((count, 2))  # one (jitter, drop) pair per frame, in frame order
        u = (2 * draws[:, 0] - 1) * self.jitter_s
        kept = draws[:, 1] >= self.drop_prob
        stamp = i / self.camera_hz + u
        hi = np.inf if last_tick is None else last_tick / self.robot_hz
        stamp = np.clip(stamp, 0.0, hi)
        content = np.maximum(i * self.ratio - self.latency_ticks, 0)
        return stamp, content, kept

    def schedule(self, n_ticks: int, seed: int, camera_index: int) -> FrameSchedule:
        """The frames a recording of ``n_ticks`` robot ticks keeps (ticks 0 .. n_ticks−1)."""
        n_frames = (int(n_ticks) - 1) // self.ratio + 1
        stamp, content, kept = self.draw(0, n_frames, self.rng(seed, camera_index), last_tick=n_ticks - 1)
        if kept.sum() < 2:  # a stream needs two frames; keep the first two the draw dropped
            kept[np.flatnonzero(~kept)[: 2 - int(kept.sum())]] = True
        return FrameSchedule(stamp[kept], content[kept], np.flatnonzero(kept))


@dataclass(frozen=True)
class FrameSchedule:
    t: np.ndarray  # float64[F] timestamps of the kept frames (robot clock, s)
    content_tick: np.ndarray  # int64[F] tick whose scene each kept frame shows (non-decreasing)
    frame_number: np.ndarray  # int64[F] index of each kept frame among all frames due


class LiveCamera:
    """One camera of a rollout: frames are rendered at their content tick and handed to the policy
    once their timestamp has passed (the latest such frame)."""

    def __init__(self, timing: CameraTiming, seed: int, camera_index: int, render):
        self.timing, self.render = timing, render
        self._rng = timing.rng(seed, camera_index)
        self._pending: list[tuple[float, int, np.ndarray]] = []  # (stamp, frame number, image)
        self._next = 0  # next frame number to draw
        self._due: tuple[float, int, bool] | None = None
        self.latest: np.ndarray | None = None
        self.latest_t: float | None = None
        self.latest_number: int | None = None
        self._advance()

    def _advance(self) -> None:
        stamp, content, kept = self.timing.draw(self._next, 1, self._rng)
        if self._next == 0:
            stamp[0], kept[0] = 0.0, True  # a rollout starts when the first picture is in
        self._due = (float(stamp[0]), int(content[0]), bool(kept[0]))
        self._next += 1

    def tick(self, k: int) -> None:
        """At tick ``k`` (before the control step, as the recorder renders): render every due frame
        that shows this tick's scene."""
        image = None
        while self._due[1] <= k:
            stamp, _, kept = self._due
            if kept:
                if image is None:
                    image = self.render()
                self._pending.append((stamp, self._next - 1, image))
            self._advance()

    def arrived(self, k: int) -> np.ndarray:
        """The latest frame whose timestamp is at or before tick ``k``."""
        now = k / self.timing.robot_hz + 1e-12
        while self._pending and self._pending[0][0] <= now:
            self.latest_t, self.latest_number, self.latest = self._pending.pop(0)
        if self.latest is None:  # unreachable: frame 0 is stamped 0 and rendered at tick 0
            raise RuntimeError("no camera frame has arrived yet")
        return self.latest
