"""``source=sim``: the task-neutral PyBullet engine every sim task stands on.

- ``kinematics`` — FK/IK of the OpenMANIPULATOR-X-like arm; ``arm`` — its URDF, joint indices and
  the table; ``arm_scene`` — :class:`ArmScene`, the world with the arm and the two cameras that a
  task's scene extends;
- ``control`` — four-channel bilateral control (DOB, RFOB, the leader model);
  ``bilateral_loop`` — the 1 kHz loop that records a demo or rolls a policy out;
  ``camera_timing`` — the camera clock (jitter, drops, latency);
- ``rig`` — :class:`BilateralRig`, what a task's demo recorder and rollout env share;
  ``task_env`` — :class:`SimTaskEnv`, the rollout half of a sim task's env;
- ``motion`` — the tool-down IK, minimum-jerk moves, the operator's hand and seed streams;
  ``demos`` — one recorded demo, its tracking metrics and the recording loop with retries;
  ``config`` — config access.

The tasks themselves (their scenes, operators, stages and recorders) live in ``dabi_exp/tasks/``:
Put-in-Drawer in ``tasks/put_in_drawer``, wipe in ``tasks/wipe``. Nothing here imports a task.
"""
