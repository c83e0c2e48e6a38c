"""The robot-side loop, one :meth:`RobotLoop.tick` per camera period: send the latest
observation, wait for the leader command, check it against the limits, and say what the robot
applies for this period.

- **Between answers** the robot keeps the last command (a period whose answer is late runs on it).
- **Watchdog:** after ``watchdog_periods`` (2) periods in a row without an accepted command, the
  robot holds: the hold command is the last accepted command's angles and torques with zero
  velocity (the pose the controller was tracking and the grip it was making; the follower's own
  measured angles would chase its sag), or the follower's state when nothing was accepted yet.
- **A refused observation** (the server names the error) or **a command past the limits**
  (:mod:`.limits`) makes the robot hold at once; the next period is served as usual.
- **Abort:** after ``abort_periods`` periods in a row with no answer at all the trial is aborted
  (the robot stays held); the caller ends the trial and marks it so.

The loop never sleeps: a real rig calls :meth:`tick` from its camera-rate timer (a ROS 2 node's
timer callback, docs/real_robot.md), the sim-as-robot calls it once per sim step, on the sim's clock.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

from .client import NoAnswer, PolicyClient, ServerError
from .limits import CommandLimits
from .protocol import PolicySpec

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LoopSettings:
    answer_timeout_s: float  # how long one period waits for its answer (a real rig: one period)
    watchdog_periods: int = 2
    abort_periods: int | None = 50  # None: never abort (the robot holds until the server answers)

    def __post_init__(self):
        if not self.answer_timeout_s > 0:
            raise ValueError(f"answer_timeout_s must be positive, got {self.answer_timeout_s}")
        if self.watchdog_periods < 1:
            raise ValueError(f"watchdog_periods must be >= 1, got {self.watchdog_periods}")
        if self.abort_periods is not None and self.abort_periods < self.watchdog_periods:
            raise ValueError(f"abort_periods ({self.abort_periods}) must be >= watchdog_periods "
                             f"({self.watchdog_periods})")


@dataclass
class Decision:
    """What the robot does this period."""

    kind: str  # "command" (a new accepted command) | "keep" (the last one, answer late) | "hold" | "abort"
    command: np.ndarray  # float32[15]: what the robot applies for this period
    reason: str | None = None  # why it is not a new command: the server's error, the limit, the watchdog
    call_s: float = 0.0  # the round trip of this period's request
    server_ms: float | None = None


@dataclass
class LoopLog:
    periods: int = 0
    commands: int = 0
    unanswered: int = 0
    refused_by_server: int = 0
    refused_by_limits: int = 0
    hold_periods: int = 0
    last_answer_period: int | None = None  # the last period that got any answer
    hold_started: list[int] = field(default_factory=list)  # periods at which a hold began
    reasons: dict[str, int] = field(default_factory=dict)

    def as_json(self) -> dict:
        return {k: v for k, v in self.__dict__.items()}


def hold_command(last: np.ndarray | None, state: np.ndarray, n_joints: int) -> np.ndarray:
    base = np.asarray(last if last is not None else state, dtype=np.float32).copy()
    base[n_joints:2 * n_joints] = 0.0
    if last is None:
        base[2 * n_joints:] = 0.0  # no grip was commanded yet
    return base


class RobotLoop:
    def __init__(self, client: PolicyClient, spec: PolicySpec, settings: LoopSettings,
                 limits: CommandLimits | None = None, session: str = "robot") -> None:
        self.client, self.spec, self.settings, self.limits, self.session = client, spec, settings, limits, session
        self.n_joints = spec.action_dim // 3
        self.log = LoopLog()
        self.last: np.ndarray | None = None
        self._without_command = 0
        self._without_answer = 0
        self.holding = False
        self.aborted = False
        self.recorder = None  # a TrialRecorder (trial_recording.py): every period's observation and command

    def start(self, timeout_s: float | None = None, robot_hz: float | None = None,
              camera_hz: float | None = None) -> None:
        """A fresh trial on the server (its ensembling restarts) and on this side. ``robot_hz`` and
        ``camera_hz`` are the robot's own rates (default: the policy's); the server refuses a
        robot whose rates differ from those the policy was trained at (``wrong_rate``)."""
        self.client.reset(self.session, self.spec.robot_hz if robot_hz is None else float(robot_hz),
                          self.spec.camera_hz if camera_hz is None else float(camera_hz),
                          timeout_s=timeout_s if timeout_s is not None else max(1.0, self.settings.answer_timeout_s))
        self.log = LoopLog()
        self.last, self._without_command, self._without_answer = None, 0, 0
        self.holding = self.aborted = False
        if self.recorder is not None:
            self.recorder.clear()

    def _note(self, reason: str) -> None:
        key = reason.split(" ", 1)[0].split("(", 1)[0]
        self.log.reasons[key] = self.log.reasons.get(key, 0) + 1

    def _hold(self, state: np.ndarray, reason: str, kind: str = "hold", call_s: float = 0.0) -> Decision:
        if not self.holding:
            self.log.hold_started.append(self.log.periods - 1)  # this period's index (tick counted it)
            log.warning("robot holds at period %d: %s", self.log.periods - 1, reason)
        self.holding = True
        self.log.hold_periods += 1
        return Decision(kind, hold_command(self.last, state, self.n_joints), reason, call_s)

    def tick(self, state_t: float, state: np.ndarray, frames: dict[str, tuple[float, np.ndarray]]) -> Decision:
        """One camera period: ``state`` float32[15] at ``state_t`` (s, robot clock), ``frames`` camera
        -> (stamp, uint8[H, W, 3]) the latest frame of each camera."""
        decision = self._decide(state_t, state, frames)
        if self.recorder is not None:
            self.recorder.add(state_t, state, frames, decision.command, decision.kind)
        return decision

    def _decide(self, state_t: float, state: np.ndarray, frames: dict[str, tuple[float, np.ndarray]]) -> Decision:
        period = self.log.periods
        self.log.periods += 1
        if self.aborted:
            return self._hold(state, "trial aborted", "abort")
        t0 = time.perf_counter()
        try:
            command, reply = self.client.step(self.session, period, state_t, state, frames,
                                              timeout_s=self.settings.answer_timeout_s)
        except NoAnswer as e:
            call_s = time.perf_counter() - t0
            self.log.unanswered += 1
            self._without_answer += 1
            self._without_command += 1
            if self.settings.abort_periods is not None and self._without_answer >= self.settings.abort_periods:
                self.aborted = True
                self._note("no_answer")
                return self._hold(state, f"no answer for {self._without_answer} periods: trial aborted", "abort",
                                  call_s)
            if self._without_command >= self.settings.watchdog_periods or self.last is None:
                self._note("watchdog")
                return self._hold(state, f"watchdog: no command for {self._without_command} periods ({e})",
                                  call_s=call_s)
            return Decision("keep", self.last.copy(), f"answer late ({e})", call_s)
        except ServerError as e:  # a named refusal: the server is up, the observation was not served
            call_s = time.perf_counter() - t0
            self.log.last_answer_period = period
            self._without_answer = 0
            self._without_command += 1
            self.log.refused_by_server += 1
            self._note(e.code)
            return self._hold(state, f"server refused the observation: {e}", call_s=call_s)
        call_s = time.perf_counter() - t0
        self.log.last_answer_period = period
        self._without_answer = 0
        why = self.limits.violation(command, self.last) if self.limits is not None else None
        if why is not None:
            self._without_command += 1
            self.log.refused_by_limits += 1
            self._note("limits")
            return self._hold(state, f"limits: {why}", call_s=call_s)
        self.last = np.asarray(command, dtype=np.float32)
        self._without_command = 0
        self.holding = False
        self.log.commands += 1
        return Decision("command", self.last, None, call_s, reply.get("server_ms"))
