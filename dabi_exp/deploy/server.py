"""The policy server: a loaded policy behind a ZeroMQ ROUTER socket, one reply per request.

It is single-threaded on purpose: one policy call at a time is what a robot at camera rate needs,
torch then runs with the threads it was given (the float path of the in-process evaluation), and
no lock guards the sessions. Every request is validated before anything changes: a refused step
leaves its session as it was, so the robot can hold and send the next period's observation.

Nothing a client sends can stop the loop: bytes that are not a request get an error reply (or,
for bytes that are not even ZeroMQ's framing, libzmq closes that connection), and an exception
inside the policy is logged and answered as ``internal``.
"""

from __future__ import annotations

import collections
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .execution import CommandStream, ExecutionSettings
from .protocol import (
    MAX_MESSAGE_BYTES,
    PROTOCOL,
    PolicySpec,
    ProtocolError,
    decode_array,
    encode_array,
    error_reply,
    need,
    need_number,
    need_text,
    pack,
    unpack,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ServeSettings:
    """The ``serve`` config group (conf/serve.yaml documents each key)."""

    host: str = "127.0.0.1"
    port: int = 5555
    max_frame_age_s: float = 0.1
    rate_tolerance: float = 0.25
    max_sessions: int = 16
    warn_every_s: float = 1.0

    @classmethod
    def from_cfg(cls, serve_cfg) -> ServeSettings:
        s = cls(host=str(serve_cfg.host), port=int(serve_cfg.port),
                max_frame_age_s=float(serve_cfg.max_frame_age_s), rate_tolerance=float(serve_cfg.rate_tolerance),
                max_sessions=int(serve_cfg.max_sessions), warn_every_s=float(serve_cfg.warn_every_s))
        if not 0 <= s.port <= 65535:
            raise ValueError(f"serve.port must be 0 (any free port) .. 65535, got {s.port}")
        if not s.max_frame_age_s > 0:
            raise ValueError(f"serve.max_frame_age_s must be positive, got {s.max_frame_age_s}")
        if not 0 < s.rate_tolerance < 1:
            raise ValueError(f"serve.rate_tolerance must be in (0, 1), got {s.rate_tolerance}")
        if s.max_sessions < 1:
            raise ValueError(f"serve.max_sessions must be >= 1, got {s.max_sessions}")
        return s


@dataclass
class Session:
    stream: CommandStream
    last_t: float | None = None  # the state stamp of the last step served
    steps: int = 0
    gaps: int = 0


@dataclass
class LatencyLog:
    """Per-call server time (receipt to reply), for ``stats`` and the missed-period warning."""

    period_ms: float
    warn_every_s: float
    recent: collections.deque = field(default_factory=lambda: collections.deque(maxlen=100_000))
    calls: int = 0
    missed: int = 0
    _last_warn: float = 0.0
    _missed_since_warn: int = 0

    def add(self, ms: float) -> bool:
        self.calls += 1
        self.recent.append(ms)
        miss = ms > self.period_ms
        if miss:
            self.missed += 1
            self._missed_since_warn += 1
            now = time.monotonic()
            if now - self._last_warn >= self.warn_every_s:  # at most one line a second, with the count
                log.warning("policy call took %.2f ms, past the %.1f ms camera period (%d such calls since "
                            "the last warning; %d of %d in all)", ms, self.period_ms, self._missed_since_warn,
                            self.missed, self.calls)
                self._last_warn, self._missed_since_warn = now, 0
        return miss

    def as_json(self) -> dict:
        ms = np.asarray(self.recent) if self.recent else np.zeros(1)
        return {"calls": self.calls, "missed_periods": self.missed, "period_ms": self.period_ms,
                "p50_ms": round(float(np.percentile(ms, 50)), 4), "p99_ms": round(float(np.percentile(ms, 99)), 4)}


class PolicyServer:
    """``handle(payload) -> reply payload`` (pure message handling, testable without a socket) and
    :meth:`serve` (the socket loop)."""

    def __init__(self, policy, spec: PolicySpec, execution: ExecutionSettings, settings: ServeSettings) -> None:
        self.policy, self.spec, self.execution, self.settings = policy, spec, execution, settings
        self.sessions: collections.OrderedDict[str, Session] = collections.OrderedDict()
        self.latency = LatencyLog(1e3 * spec.period_s, settings.warn_every_s)
        self.endpoint: str | None = None
        self.errors: collections.Counter = collections.Counter()

    # -- messages ----------------------------------------------------------------------------
    def handle(self, payload: bytes) -> bytes:
        t0 = time.perf_counter()
        request_id = None
        try:
            message = unpack(payload)
            request_id = message.get("id")
            if not isinstance(request_id, (int, str)) or isinstance(request_id, bool):
                request_id = None
            kind = message.get("type")
            handler = self._handlers.get(kind) if isinstance(kind, str) else None
            if handler is None:
                raise ProtocolError("bad_message", "type", f"unknown request type {kind!r}; one of "
                                                           f"{sorted(self._handlers)}")
            reply = handler(self, message)
            if kind == "step":
                ms = 1e3 * (time.perf_counter() - t0)
                reply["server_ms"] = round(ms, 4)
                reply["missed_period"] = self.latency.add(ms)
        except ProtocolError as e:
            self.errors[e.code] += 1
            reply = error_reply(e.code, e.field, e.detail)
        except Exception as e:
            log.exception("request failed inside the server")
            self.errors["internal"] += 1
            reply = error_reply("internal", "", f"{type(e).__name__}: {e}")
        if request_id is not None:
            reply["id"] = request_id
        return pack(reply)

    def _hello(self, message: dict) -> dict:
        return {"ok": True, "type": "hello", "protocol": PROTOCOL, "policy": self.spec.as_json(),
                "execution": self.execution.as_json()}

    def _stats(self, message: dict) -> dict:
        out = {"ok": True, "type": "stats", **self.latency.as_json(), "sessions": len(self.sessions),
               "errors": dict(self.errors)}
        if message.get("session") is not None:  # and that session's trial: how much its chunks disagreed
            name = need_text(message, "session", "session")
            session = self.sessions.get(name)
            if session is None:
                raise ProtocolError("no_session", "session", f"{name!r} was never reset")
            out["chunks"] = session.stream.stats()
        return out

    def _reset(self, message: dict) -> dict:
        name = need_text(message, "session", "session")
        for key, want in (("robot_hz", self.spec.robot_hz), ("camera_hz", self.spec.camera_hz)):
            got = need_number(message, key, key)
            if abs(got - want) > 1e-6 * want:
                raise ProtocolError("wrong_rate", key, f"the robot declares {got:g} Hz, the policy was trained "
                                                       f"at {want:g} Hz")
        session = self.sessions.pop(name, None) or Session(CommandStream(self.execution, self.spec.chunk_size))
        session.stream.reset()
        session.last_t, session.steps, session.gaps = None, 0, 0
        self.sessions[name] = session
        while len(self.sessions) > self.settings.max_sessions:  # the least recently reset goes
            evicted, _ = self.sessions.popitem(last=False)
            log.info("session %r evicted (serve.max_sessions=%d)", evicted, self.settings.max_sessions)
        return {"ok": True, "type": "reset", "session": name}

    def _observation(self, message: dict) -> tuple[float, np.ndarray, np.ndarray]:
        """The state stamp, the state and the images [n_cams, 3, H, W] in the policy's camera order,
        every field checked."""
        spec = self.spec
        state = need(message, "state", "state")
        if not isinstance(state, dict):
            raise ProtocolError("bad_value", "state", "a map {t, data}")
        t = need_number(state, "t", "state.t")
        # a copy: the decoded view is read-only (the message's bytes), and torch warns on those
        vec = decode_array(need(state, "data", "state.data"), "state.data", "float32", (spec.state_dim,)).copy()
        bad = np.flatnonzero(~np.isfinite(vec))
        if bad.size:
            raise ProtocolError("not_finite", f"state.data[{int(bad[0])}]", f"got {vec[bad[0]]}")
        cameras = need(message, "cameras", "cameras")
        if not isinstance(cameras, dict):
            raise ProtocolError("bad_value", "cameras", "a map name -> {t, data}")
        unknown = [c for c in cameras if c not in spec.camera_names]
        if unknown:
            raise ProtocolError("unknown_camera", f"cameras.{unknown[0]}", f"the policy's cameras are "
                                                                          f"{list(spec.camera_names)}")
        images = []
        for cam in spec.camera_names:
            if cam not in cameras:
                raise ProtocolError("missing_camera", f"cameras.{cam}", f"the policy needs {list(spec.camera_names)}")
            frame = cameras[cam]
            if not isinstance(frame, dict):
                raise ProtocolError("bad_value", f"cameras.{cam}", "a map {t, data}")
            ft = need_number(frame, "t", f"cameras.{cam}.t")
            age = t - ft
            if age > self.settings.max_frame_age_s:
                raise ProtocolError("stale_stamp", f"cameras.{cam}.t", f"frame is {1e3 * age:.1f} ms older than the "
                                    f"state (serve.max_frame_age_s={self.settings.max_frame_age_s})")
            if age < -1.0 / spec.robot_hz:
                raise ProtocolError("future_stamp", f"cameras.{cam}.t", f"frame stamped {-1e3 * age:.1f} ms after "
                                    "the state it comes with")
            images.append(decode_array(need(frame, "data", f"cameras.{cam}.data"), f"cameras.{cam}.data", "uint8",
                                       (*spec.image_shape, 3)))
        stacked = np.stack(images).transpose(0, 3, 1, 2) if images else np.zeros((0, 3, 0, 0), np.uint8)
        return t, vec, stacked

    def _chunk(self, images: np.ndarray, state: np.ndarray) -> np.ndarray:
        return np.asarray(self.policy(images, state), dtype=np.float32)

    def _predict(self, message: dict) -> dict:
        _, state, images = self._observation(message)
        return {"ok": True, "type": "chunk", "chunk": encode_array(self._chunk(images, state))}

    def _step(self, message: dict) -> dict:
        name = need_text(message, "session", "session")
        session = self.sessions.get(name)
        if session is None:
            raise ProtocolError("no_session", "session", f"{name!r} was never reset (send a reset first)")
        seq = message.get("seq")
        t, state, images = self._observation(message)
        gap = False
        period = self.spec.period_s
        if session.last_t is not None:
            dt = t - session.last_t
            if dt <= 0:
                raise ProtocolError("stale_stamp", "state.t", f"state stamp {t:.4f} s does not advance past the "
                                                              f"last step's {session.last_t:.4f} s")
            if dt < (1 - self.settings.rate_tolerance) * period:
                raise ProtocolError("wrong_rate", "state.t", f"steps {1e3 * dt:.2f} ms apart, the camera period is "
                                                            f"{1e3 * period:.2f} ms")
            # the robot held for a period or more: restart the ensembling from this observation
            gap = dt > (1 + self.settings.rate_tolerance) * period
        if gap:
            session.stream.reset()
            session.gaps += 1
        # chunk execution mid-chunk: the observation is checked, the policy is not asked
        chunk = self._chunk(images, state) if session.stream.wants_chunk() else None
        command = session.stream.command(chunk)
        session.last_t = t
        if not np.all(np.isfinite(command)):
            session.stream.reset()  # no NaN chunk is averaged into the next commands
            raise ProtocolError("policy_output_not_finite", "command", "the policy answered NaN/inf; hold")
        session.steps += 1
        self.sessions.move_to_end(name)
        out = {"ok": True, "type": "command", "command": encode_array(np.asarray(command, dtype=np.float32)),
               "step": session.steps}
        if seq is not None and isinstance(seq, int) and not isinstance(seq, bool):
            out["seq"] = seq
        if gap:
            out["gap"] = True
        return out

    _handlers: ClassVar[dict[str, Callable]] = {"hello": _hello, "reset": _reset, "step": _step, "predict": _predict,
                                      "stats": _stats}

    # -- socket ------------------------------------------------------------------------------
    def bind(self):
        """Bind the ROUTER socket; returns it. ``serve.port=0`` takes a free port."""
        import zmq

        self._ctx = zmq.Context()
        sock = self._ctx.socket(zmq.ROUTER)
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.MAXMSGSIZE, MAX_MESSAGE_BYTES)  # libzmq drops a peer sending more
        host = self.settings.host
        if self.settings.port == 0:
            port = sock.bind_to_random_port(f"tcp://{host}")
        else:
            sock.bind(f"tcp://{host}:{self.settings.port}")
            port = self.settings.port
        self.endpoint = f"tcp://{host}:{port}"
        self._sock = sock
        return sock

    def serve(self, should_stop: Callable[[], bool], on_ready: Callable[[str], None] | None = None) -> None:
        """Answer requests until ``should_stop()`` (checked every 100 ms)."""
        import zmq

        sock = self._sock if getattr(self, "_sock", None) is not None else self.bind()
        if on_ready is not None:
            on_ready(self.endpoint)
        try:
            while not should_stop():
                if not sock.poll(100):
                    continue
                frames = sock.recv_multipart()
                envelope = frames[:-1] if len(frames) > 1 else frames  # [identity, (b"" from a REQ)]
                payload = frames[-1] if len(frames) > 1 else b""
                try:
                    sock.send_multipart([*envelope, self.handle(payload)], flags=zmq.NOBLOCK)
                except zmq.ZMQError as e:  # the peer left, or its queue is full: its loss, not ours
                    log.debug("reply not sent: %s", e)
        finally:
            sock.close(0)
            self._sock = None
            self._ctx.term()


def policy_spec(policy, robot_hz: float, camera_hz: float) -> PolicySpec:
    return PolicySpec(tuple(policy.camera_names), tuple(int(s) for s in policy.image_shape), int(policy.chunk_size),
                      int(getattr(policy, "state_dim", 15)), int(getattr(policy, "action_dim", 15)),
                      float(robot_hz), float(camera_hz))
