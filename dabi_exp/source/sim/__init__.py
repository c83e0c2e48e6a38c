"""``source=sim``: PyBullet Put-in-Drawer with four-channel bilateral teleoperation.

Public API (imported lazily so that ``import dabi_exp.source.sim`` does not need pybullet):

* :func:`record_sim_dataset` (``recorder``) — record the demos of a source config into a dir;
* :class:`PutInDrawerEnv`, :class:`Observation` (``env``) — rollouts with a policy's leader refs;
* :func:`check_source_cfg` (``config``) — validation of ``conf/source/sim.yaml``;
* ``stages`` — the pure stage detector; ``kinematics`` — FK/IK of the arm.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "record_sim_dataset": "recorder",
    "SimRecordingError": "recorder",
    "demo_seed": "recorder",
    "PutInDrawerEnv": "env",
    "Observation": "env",
    "check_source_cfg": "config",
    "Teleop": "teleop",
    "DemoResult": "teleop",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
