"""The robot's side of the socket: requests with a deadline, replies matched to their request.

A ZeroMQ DEALER socket, not REQ: a REQ socket that misses one reply is stuck until it is rebuilt,
while a robot must be able to give up on an answer (the watchdog) and ask again next period. Each
request carries an ``id``; a reply that arrives after its deadline has a stale id and is dropped,
so a late answer is never applied to a later period. ZeroMQ reconnects by itself when the server
comes back; :meth:`PolicyClient.reconnect` drops the connection on purpose (a new identity, the
same ``session`` name continues the trial on the server).
"""

from __future__ import annotations

import itertools
import time

import numpy as np

from .protocol import PolicySpec, decode_array, observation_message, pack, unpack


class NoAnswer(TimeoutError):
    """No reply within the deadline (the server is slow, gone, or not yet up)."""


class ServerError(RuntimeError):
    """The server refused a request: ``code`` and ``field`` as the error reply names them."""

    def __init__(self, reply: dict) -> None:
        self.code, self.field = str(reply.get("error")), str(reply.get("field"))
        self.reply = reply
        super().__init__(f"{self.code} ({self.field}): {reply.get('message')}")


class PolicyClient:
    def __init__(self, endpoint: str, timeout_s: float = 1.0) -> None:
        self.endpoint, self.timeout_s = endpoint, float(timeout_s)
        self._ids = itertools.count(1)
        self._ctx = None
        self._sock = None
        self.connect()

    def connect(self) -> None:
        import zmq

        self._ctx = self._ctx or zmq.Context()
        sock = self._ctx.socket(zmq.DEALER)
        sock.setsockopt(zmq.LINGER, 0)
        sock.setsockopt(zmq.RECONNECT_IVL, 20)  # ms: a restarted server is found within a period or two
        sock.setsockopt(zmq.RECONNECT_IVL_MAX, 200)
        sock.setsockopt(zmq.SNDHWM, 4)  # a dead server must not collect a backlog of old observations
        sock.connect(self.endpoint)
        self._sock = sock

    def reconnect(self) -> None:
        """Drop this connection (pending requests and replies with it) and open a new one."""
        self.close(term=False)
        self.connect()

    def close(self, term: bool = True) -> None:
        if self._sock is not None:
            self._sock.close(0)
            self._sock = None
        if term and self._ctx is not None:
            self._ctx.term()
            self._ctx = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def request(self, message: dict, timeout_s: float | None = None) -> dict:
        """Send ``message``, return its reply; :class:`NoAnswer` past the deadline,
        :class:`ServerError` for an error reply."""
        import zmq

        rid = next(self._ids)
        deadline = time.monotonic() + (self.timeout_s if timeout_s is None else float(timeout_s))
        try:
            self._sock.send(pack({**message, "id": rid}), flags=zmq.NOBLOCK)
        except zmq.Again:  # nothing connected and the queue is full: as good as no answer
            raise NoAnswer(f"{self.endpoint}: cannot send (no connection)") from None
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not self._sock.poll(max(1, int(1e3 * left))):
                if time.monotonic() >= deadline:
                    raise NoAnswer(f"{self.endpoint}: no answer to {message.get('type')} within "
                                   f"{self.timeout_s if timeout_s is None else timeout_s:g} s")
                continue
            reply = unpack(self._sock.recv())
            if reply.get("id") != rid:  # the late answer to an abandoned request
                continue
            if not reply.get("ok"):
                raise ServerError(reply)
            return reply

    # -- the requests ------------------------------------------------------------------------
    def hello(self, timeout_s: float | None = None) -> tuple[PolicySpec, dict]:
        reply = self.request({"type": "hello"}, timeout_s)
        return PolicySpec.from_json(reply["policy"]), reply["execution"]

    def reset(self, session: str, robot_hz: float, camera_hz: float, timeout_s: float | None = None) -> None:
        self.request({"type": "reset", "session": session, "robot_hz": robot_hz, "camera_hz": camera_hz}, timeout_s)

    def step(self, session: str, seq: int, state_t: float, state: np.ndarray,
             frames: dict[str, tuple[float, np.ndarray]], timeout_s: float | None = None) -> tuple[np.ndarray, dict]:
        """The leader command float32[15] for this observation, and the reply."""
        reply = self.request({"type": "step", "session": session, "seq": int(seq),
                              **observation_message(state_t, state, frames)}, timeout_s)
        return decode_array(reply["command"], "command", "float32", (len(np.asarray(state)),)), reply

    def predict(self, state_t: float, state: np.ndarray, frames: dict[str, tuple[float, np.ndarray]],
                chunk_shape: tuple[int, int], timeout_s: float | None = None) -> np.ndarray:
        reply = self.request({"type": "predict", **observation_message(state_t, state, frames)}, timeout_s)
        return decode_array(reply["chunk"], "chunk", "float32", chunk_shape)

    def stats(self, timeout_s: float | None = None, session: str | None = None) -> dict:
        """The server's latency counters; with ``session``, also that session's trial ``chunks``
        (how much its overlapping chunks disagreed, or None without ensembling)."""
        message = {"type": "stats"} if session is None else {"type": "stats", "session": session}
        return self.request(message, timeout_s)
