"""Camera timing of a real rig (``source.camera``): latency, timestamp jitter, capture jitter,
clock drift, dropped frames.

Frame ``i`` is due at ``T_i = i / f`` on the robot clock, ``f`` the rate the camera really runs at
(``actual_hz``; default ``camera_hz``, the nominal rate the dataset names). On a real rig the
picture reaches the host ``latency_s`` after the scene it shows, the exposure itself moves a
little, and so does the host timestamp:

* content: frame ``i`` shows the scene at tick ``round((T_i + c_i)·robot_hz) − round(latency_s·robot_hz)``,
  ``c_i ~ U(−capture_jitter_s, +capture_jitter_s)`` (clamped to the first tick: before the episode
  starts the scene is the start scene). With ``f = camera_hz`` and no capture jitter this is
  ``i·R − latency ticks``: every frame on its slot, as the paper's index pairing assumes;
* timestamp: ``T_i + c_i + u_i``, ``u_i ~ U(−jitter_s, +jitter_s)`` (a moved exposure arrives
  moved), clamped into the robot time span (the recording contract keeps frames inside it);
  ``capture_jitter_s + jitter_s`` below half a period keeps the timestamps strictly increasing;
* drift: with ``actual_hz`` off ``camera_hz`` (real bags show 99.83 and 100.24 Hz for a 100 Hz
  camera) frame ``i`` slides ``i·(1/f − 1/camera_hz)`` off its nominal slot, so a demo of 15 s at
  99.8 Hz ends 3 frames behind: pairing by count goes wrong, pairing by timestamp does not;
* drops: each frame is missing from the stream with probability ``drop_prob`` (never so many that
  fewer than two frames remain).

Timestamp jitter alone moves no frame off its slot; capture jitter, drift and drops do. The draws
for the capture jitter come after the (timestamp, drop) pair of each frame and are made only when
it is on, so a config without it records the demos it recorded before.

The same :class:`FrameSchedule` drives the demo recorder (which frames to render when, which
timestamps to write) and the rollout env (the policy gets the latest frame whose timestamp has
passed, with the state at the query tick). Each camera gets its own draws.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .motion import u64

CAMERA_STREAM = 13  # np.random.default_rng([seed, 13, camera index])


MAX_DRIFT = 0.05  # actual_hz within 5 % of camera_hz: a larger gap is a wrong config, not a drift


@dataclass(frozen=True)
class CameraTiming:
    latency_s: float = 0.0
    jitter_s: float = 0.0
    drop_prob: float = 0.0
    robot_hz: float = 1000.0
    camera_hz: float = 100.0
    capture_jitter_s: float = 0.0
    actual_hz: float | None = None  # the rate the camera really runs at; None = camera_hz

    @classmethod
    def from_cfg(cls, camera_cfg, robot_hz: float, camera_hz: float) -> CameraTiming:
        """``source.camera`` (None or missing keys = ideal camera). ValueError names the key."""
        get = (lambda k: None) if camera_cfg is None else (lambda k: camera_cfg.get(k, None))
        vals = {}
        for key in ("latency_s", "jitter_s", "drop_prob", "capture_jitter_s"):
            raw = get(key)
            try:
                vals[key] = 0.0 if raw is None else float(raw)
            except (TypeError, ValueError):
                raise ValueError(f"source.camera.{key} must be a number, got {raw!r}") from None
            if not np.isfinite(vals[key]) or vals[key] < 0:
                raise ValueError(f"source.camera.{key} must be >= 0, got {vals[key]}")
        period = 1.0 / float(camera_hz)
        if vals["jitter_s"] >= 0.5 * period:
            raise ValueError(f"source.camera.jitter_s={vals['jitter_s']} must be below half a camera period "
                             f"({0.5 * period:g} s) so that timestamps stay in order")
        if vals["jitter_s"] + vals["capture_jitter_s"] >= 0.5 * period:
            raise ValueError(f"source.camera.capture_jitter_s={vals['capture_jitter_s']} plus jitter_s="
                             f"{vals['jitter_s']} must be below half a camera period ({0.5 * period:g} s) "
                             f"so that frames stay in order")
        if vals["drop_prob"] >= 1:
            raise ValueError(f"source.camera.drop_prob must be below 1, got {vals['drop_prob']}")
        raw = get("actual_hz")
        actual = None
        if raw is not None:
            try:
                actual = float(raw)
            except (TypeError, ValueError):
                raise ValueError(f"source.camera.actual_hz must be a number or null, got {raw!r}") from None
            if not np.isfinite(actual) or abs(actual / float(camera_hz) - 1) > MAX_DRIFT:
                raise ValueError(f"source.camera.actual_hz={actual} must be within {MAX_DRIFT:.0%} of camera_hz="
                                 f"{float(camera_hz):g} (it is the nominal rate's real value, e.g. 99.8)")
        return cls(robot_hz=float(robot_hz), camera_hz=float(camera_hz), actual_hz=actual, **vals)

    @property
    def drifts(self) -> bool:
        return self.actual_hz is not None and self.actual_hz != self.camera_hz

    @property
    def rate_hz(self) -> float:
        """The rate frames are really taken at (robot clock)."""
        return self.actual_hz if self.drifts else self.camera_hz

    @property
    def ratio(self) -> int:
        return int(round(self.robot_hz / self.camera_hz))

    @property
    def latency_ticks(self) -> int:
        return int(round(self.latency_s * self.robot_hz))

    @property
    def ideal(self) -> bool:
        return (self.latency_s == 0 and self.jitter_s == 0 and self.drop_prob == 0
                and self.capture_jitter_s == 0 and not self.drifts)

    def frames_due(self, n_ticks: int) -> int:
        """Frames taken during a recording of ``n_ticks`` robot ticks (ticks 0 .. n_ticks−1)."""
        if not self.drifts:
            return (int(n_ticks) - 1) // self.ratio + 1
        return int(np.floor((int(n_ticks) - 1) / self.robot_hz * self.rate_hz + 1e-9)) + 1

    def meta(self, n_ticks: int, schedules: dict) -> dict:
        """What an episode's ``meta.yaml`` records of its camera timing (``camera_timing``): the
        settings (the capture jitter and the real rate only when set, so the demos recorded
        before them keep their bytes) and the frames each camera dropped."""
        out = {"latency_s": self.latency_s, "jitter_s": self.jitter_s, "drop_prob": self.drop_prob}
        if self.capture_jitter_s > 0:
            out["capture_jitter_s"] = self.capture_jitter_s
        if self.drifts:
            out["actual_hz"] = self.actual_hz
        out["dropped"] = {c: int(self.frames_due(n_ticks) - len(sc.t)) for c, sc in schedules.items()}
        return out

    def rng(self, seed: int, camera_index: int) -> np.random.Generator:
        return np.random.default_rng([u64(seed), CAMERA_STREAM, int(camera_index)])

    def draw(self, first: int, count: int, rng: np.random.Generator, last_tick: int | None = None):
        """Frames ``first .. first+count-1``: (stamp float64, content tick int64, kept bool).
        Draws come in frame order from ``rng``, so drawing in pieces gives the same frames."""
        i = np.arange(first, first + count, dtype=np.int64)
        # per frame, in frame order: (stamp jitter, drop), then the capture jitter when it is on
        draws = rng.random((count, 3 if self.capture_jitter_s > 0 else 2))
        u = (2 * draws[:, 0] - 1) * self.jitter_s
        kept = draws[:, 1] >= self.drop_prob
        hi = np.inf if last_tick is None else last_tick / self.robot_hz
        if not self.drifts and self.capture_jitter_s == 0:  # every frame on its slot (the exact path)
            stamp = np.clip(i / self.camera_hz + u, 0.0, hi)
            content = np.maximum(i * self.ratio - self.latency_ticks, 0)
            return stamp, content, kept
        c = (2 * draws[:, 2] - 1) * self.capture_jitter_s if self.capture_jitter_s > 0 else 0.0
        taken = i / self.rate_hz + c  # when the exposure really happens (robot clock)
        stamp = np.clip(taken + u, 0.0, hi)
        content = np.maximum(np.rint(taken * self.robot_hz).astype(np.int64) - self.latency_ticks, 0)
        if last_tick is not None:
            content = np.minimum(content, int(last_tick))
        return stamp, content, kept

    def schedule(self, n_ticks: int, seed: int, camera_index: int) -> FrameSchedule:
        """The frames a recording of ``n_ticks`` robot ticks keeps (ticks 0 .. n_ticks−1)."""
        n_frames = self.frames_due(n_ticks)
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
