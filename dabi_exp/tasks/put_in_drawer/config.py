"""Validation of Put-in-Drawer's ``source=sim`` config group (conf/source/sim.yaml)."""

from __future__ import annotations

from .objects import check_object_names
from .operator import correction_error_range, correction_moves


def _positive(cfg, key: str, where: str) -> float:
    try:
        v = float(cfg[key])
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"{where}.{key}: missing or not a number ({e})") from None
    if not v > 0:
        raise ValueError(f"{where}.{key} must be positive, got {v}")
    return v


def check_source_cfg(cfg) -> None:
    """Raise ValueError naming the key for anything the simulator cannot run with."""
    if cfg.get("kind", "sim") != "sim":
        raise ValueError(f"source.kind must be 'sim' for the simulator, got {cfg.get('kind')!r}")
    check_object_names(cfg["objects"], "source.objects")
    if len(list(cfg["objects"])) == 0:
        raise ValueError("source.objects is empty")
    robot_hz = _positive(cfg, "robot_hz", "source")
    camera_hz = _positive(cfg, "camera_hz", "source")
    ratio = robot_hz / camera_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(f"source.camera_hz={camera_hz} must divide source.robot_hz={robot_hz}")
    for key in ("demos_per_object", "max_attempts"):
        v = cfg[key]
        if int(v) != v or int(v) < 1:
            raise ValueError(f"source.{key} must be a positive integer, got {v!r}")
    for key in ("height", "width"):
        v = cfg["image"][key]
        if int(v) != v or int(v) < 8:
            raise ValueError(f"source.image.{key} must be an integer >= 8, got {v!r}")
    if cfg.get("image_format", "png") not in ("png", "jpg"):
        raise ValueError(f"source.image_format must be png or jpg, got {cfg.get('image_format')!r}")
    for key in ("velocity_cutoff", "dob_cutoff", "rfob_cutoff"):
        g = _positive(cfg["control"], key, "source.control")
        if g / robot_hz >= 1:
            raise ValueError(f"source.control.{key}={g} rad/s too high for robot_hz={robot_hz} (need g/hz < 1)")
    for key in ("kp", "kd", "kf", "nominal_inertia", "torque_limit"):
        vals = list(cfg["control"][key])
        if len(vals) != 5 or any(float(v) < 0 or (key != "kf" and float(v) == 0) for v in vals):
            raise ValueError(f"source.control.{key} must be 5 positive numbers, got {vals}")
    for key in ("inertia", "damping"):
        vals = list(cfg["control"]["leader"][key])
        if len(vals) != 5 or any(float(v) < 0 or (key == "inertia" and float(v) == 0) for v in vals):
            raise ValueError(f"source.control.leader.{key} must be 5 non-negative numbers, got {vals}")
    for key in ("hand_omega",):
        vals = list(cfg["operator"][key])
        if len(vals) != 5 or any(float(v) <= 0 for v in vals):
            raise ValueError(f"source.operator.{key} must be 5 positive numbers, got {vals}")
    _positive(cfg["operator"], "time_scale", "source.operator")
    for key in ("object_jitter", "cabinet_jitter", "yaw_jitter", "object_clearance"):
        v = cfg["scene"].get(key, 0.0)
        try:
            ok = float(v) >= 0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f"source.scene.{key} must be a number >= 0 (m or rad), got {v!r}")
    op = cfg["operator"]
    for key in ("speed_range", "pause_s"):
        v = op.get(key)
        if v is not None and (len(list(v)) != 2 or not 0 <= float(v[0]) <= float(v[1])
                              or (key == "speed_range" and float(v[0]) <= 0)):
            raise ValueError(f"source.operator.{key} must be [low, high] with 0 < low <= high, got {list(v)}")
    for key in ("pause_prob", "correction_prob"):
        if not 0 <= float(op.get(key, 0.0)) <= 1:
            raise ValueError(f"source.operator.{key} must be a probability in [0, 1], got {op.get(key)}")
    if float(op.get("path_noise", 0.0)) < 0:
        raise ValueError(f"source.operator.path_noise must be >= 0 (m), got {op.get('path_noise')}")
    correction_error_range(op)  # ValueError naming source.operator.correction_error
    correction_moves(op)
    from dabi_exp.source.sim.camera_timing import CameraTiming

    CameraTiming.from_cfg(cfg.get("camera"), robot_hz, camera_hz)  # ValueError naming source.camera.<key>
