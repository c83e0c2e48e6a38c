"""The paper's Put-in-Drawer task (``conf/task/put_in_drawer.yaml``): open the drawer, pick the
object, move it over the drawer, place it inside, close the drawer.

One package, shaped like ``tasks/wipe``, on the sim engine (``dabi_exp.source.sim``):
``objects`` (Table I), ``scene`` and ``assets`` (the cabinet, drawer and objects around the
engine's arm scene), ``placement`` (where a seed puts the object and the cabinet), ``stages``
(the cumulative stage detector), ``operator`` (the scripted operator's plan), ``rig`` (the task's
bilateral rig), ``teleop`` and ``recorder`` (the demos, ``task.sim.recorder``), ``env``
(rollouts, ``task.env``), ``miss_log`` (where a rollout was lost), ``footprint`` (the object in
pixels) and ``config`` (the checks of ``conf/source/sim*.yaml``).
"""
