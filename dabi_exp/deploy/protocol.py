"""The messages between a robot (the client) and the policy server: one msgpack map per ZeroMQ
message, a reply for every request (docs/real_robot.md has the schema as a table).

Requests (``"type"``):

- ``hello``: what the server serves -> ``policy`` (cameras, image shape, chunk, dims, rates) and
  ``execution`` (how chunks become commands: temporal ensembling or the first action).
- ``reset``: ``session`` (a name the client picks, so a reconnected client continues its trial),
  ``robot_hz``, ``camera_hz`` (the robot's rates, checked against the policy's) -> a fresh trial.
- ``step``: ``session``, ``seq``, ``state`` = ``{t, data}`` (the follower's latest sample: its
  1 kHz stamp in seconds on the robot clock and float32[15]), ``cameras`` = ``{name: {t, data}}``
  (each camera's latest frame, uint8[H, W, 3], and its stamp) -> ``command`` float32[15], the
  leader reference (angle x5, velocity x5, torque x5) for the next camera period.
- ``predict``: ``state`` and ``cameras`` as in ``step``, no session -> the raw ``chunk``
  float32[k, 15] (stateless; the evaluator's preflight and debugging use it).
- ``stats``: the server's latency counters (with ``session``: also that trial's chunk disagreement).

Arrays travel as ``{"dtype": str, "shape": [int, ...], "data": bytes}`` (C order, little endian),
so no pickle and nothing but plain types ever crosses the socket. Every reply has ``ok``; an
error reply is ``{"ok": false, "type": "error", "error": CODE, "field": dotted.path, "message":
text}`` with a CODE from :data:`ERROR_CODES`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import msgpack
import numpy as np

PROTOCOL = "dabi-serve/1"
MAX_MESSAGE_BYTES = 64 * 1024 * 1024  # 2 cameras at 720p are ~5.5 MB: anything past this is garbage

# every error a reply can name (docs/real_robot.md explains each)
ERROR_CODES = (
    "bad_message",        # not msgpack, not a map, no/unknown type, too large
    "missing_field",      # a required key is absent
    "bad_value",          # a key holds the wrong kind of value (text for a number, ...)
    "wrong_dtype",        # an array of another dtype than the schema's
    "wrong_shape",        # an array of another shape than the policy's
    "not_finite",         # NaN or inf in the state or a stamp
    "wrong_rate",         # declared rates differ from the policy's, or steps come faster than the camera period
    "stale_stamp",        # a frame older than serve.max_frame_age_s, or a state stamp that does not advance
    "future_stamp",       # a frame stamped after the state it comes with
    "unknown_camera",     # a camera the policy was not trained on
    "missing_camera",     # a camera the policy needs is absent
    "no_session",         # a step for a session that was never reset (or was evicted)
    "policy_output_not_finite",  # the policy answered NaN/inf: no command is sent
    "internal",           # a bug on the server side; the server keeps serving
)


class ProtocolError(ValueError):
    """A request the server refuses; becomes an error reply naming ``code`` and ``field``."""

    def __init__(self, code: str, field: str, message: str) -> None:
        assert code in ERROR_CODES, code
        super().__init__(f"{code} ({field}): {message}")
        self.code, self.field, self.detail = code, field, message


def error_reply(code: str, field: str, message: str, seq: Any = None) -> dict:
    out = {"ok": False, "type": "error", "error": code, "field": field, "message": message}
    if seq is not None:
        out["seq"] = seq
    return out


def pack(message: dict) -> bytes:
    return msgpack.packb(message, use_bin_type=True)


def unpack(payload: bytes) -> dict:
    """One request or reply; ProtocolError(bad_message) for bytes that are not a msgpack map."""
    if len(payload) > MAX_MESSAGE_BYTES:
        raise ProtocolError("bad_message", "", f"message of {len(payload)} bytes exceeds {MAX_MESSAGE_BYTES}")
    try:
        # strict limits: a fuzzed length prefix must not make msgpack allocate gigabytes
        message = msgpack.unpackb(payload, raw=False, strict_map_key=True, max_bin_len=MAX_MESSAGE_BYTES,
                                  max_str_len=1 << 20, max_array_len=1 << 16, max_map_len=1 << 10)
    except Exception as e:  # noqa: BLE001 - msgpack raises several types for garbage
        raise ProtocolError("bad_message", "", f"not a msgpack message ({type(e).__name__})") from None
    if not isinstance(message, dict):
        raise ProtocolError("bad_message", "", f"a message is a map, got {type(message).__name__}")
    return message


def encode_array(arr: np.ndarray) -> dict:
    arr = np.ascontiguousarray(arr)
    dtype = arr.dtype.newbyteorder("<") if arr.dtype.byteorder == ">" else arr.dtype
    return {"dtype": dtype.str.lstrip("<|="), "shape": list(arr.shape), "data": arr.astype(dtype, copy=False).tobytes()}


_DTYPES = {"float32": np.dtype("<f4"), "f4": np.dtype("<f4"), "float64": np.dtype("<f8"), "f8": np.dtype("<f8"),
           "uint8": np.dtype("u1"), "u1": np.dtype("u1")}


def decode_array(node: Any, field: str, dtype: str, shape: tuple[int, ...]) -> np.ndarray:
    """The array at ``field``, checked against the schema's ``dtype`` and ``shape``."""
    if not isinstance(node, dict):
        raise ProtocolError("bad_value", field, f"an array is a map {{dtype, shape, data}}, got {type(node).__name__}")
    for key in ("dtype", "shape", "data"):
        if key not in node:
            raise ProtocolError("missing_field", f"{field}.{key}", "array without it")
    got = _DTYPES.get(node["dtype"]) if isinstance(node["dtype"], str) else None
    if got is None or got != _DTYPES[dtype]:
        raise ProtocolError("wrong_dtype", f"{field}.dtype", f"expected {dtype}, got {node['dtype']!r}")
    raw_shape = node["shape"]
    if not isinstance(raw_shape, list) or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                                  for s in raw_shape):
        raise ProtocolError("bad_value", f"{field}.shape", f"a list of non-negative integers, got {raw_shape!r}")
    if tuple(raw_shape) != tuple(shape):
        raise ProtocolError("wrong_shape", f"{field}.shape", f"expected {list(shape)}, got {raw_shape}")
    data = node["data"]
    if not isinstance(data, bytes):
        raise ProtocolError("bad_value", f"{field}.data", f"bytes, got {type(data).__name__}")
    want = int(np.prod(shape, dtype=np.int64)) * got.itemsize
    if len(data) != want:
        raise ProtocolError("wrong_shape", f"{field}.data", f"{len(data)} bytes for shape {list(shape)} "
                                                            f"{dtype} (needs {want})")
    return np.frombuffer(data, dtype=got).reshape(shape)


def need(message: dict, key: str, field: str | None = None):
    if key not in message:
        raise ProtocolError("missing_field", field or key, "required")
    return message[key]


def need_number(message: dict, key: str, field: str) -> float:
    value = need(message, key, field)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProtocolError("bad_value", field, f"a number, got {type(value).__name__}")
    value = float(value)
    if not np.isfinite(value):
        raise ProtocolError("not_finite", field, f"got {value}")
    return value


def need_text(message: dict, key: str, field: str, max_len: int = 200) -> str:
    value = need(message, key, field)
    if not isinstance(value, str) or not value or len(value) > max_len:
        raise ProtocolError("bad_value", field, f"a non-empty string of at most {max_len} characters")
    return value


@dataclass(frozen=True)
class PolicySpec:
    """What a robot must send (from the checkpoint and its run's config), as ``hello`` states it."""

    camera_names: tuple[str, ...]
    image_shape: tuple[int, int]  # H, W
    chunk_size: int
    state_dim: int
    action_dim: int
    robot_hz: float
    camera_hz: float

    @property
    def period_s(self) -> float:
        return 1.0 / self.camera_hz

    def as_json(self) -> dict:
        return {"camera_names": list(self.camera_names), "image_shape": list(self.image_shape),
                "chunk_size": self.chunk_size, "state_dim": self.state_dim, "action_dim": self.action_dim,
                "robot_hz": self.robot_hz, "camera_hz": self.camera_hz}

    @classmethod
    def from_json(cls, d: dict) -> PolicySpec:
        return cls(tuple(d["camera_names"]), tuple(d["image_shape"]), int(d["chunk_size"]), int(d["state_dim"]),
                   int(d["action_dim"]), float(d["robot_hz"]), float(d["camera_hz"]))


def observation_message(state_t: float, state: np.ndarray, frames: dict[str, tuple[float, np.ndarray]]) -> dict:
    """The ``state`` and ``cameras`` of a step or predict request (``frames``: name -> (t, image))."""
    return {"state": {"t": float(state_t), "data": encode_array(np.asarray(state, dtype=np.float32))},
            "cameras": {name: {"t": float(t), "data": encode_array(np.asarray(img, dtype=np.uint8))}
                        for name, (t, img) in frames.items()}}
