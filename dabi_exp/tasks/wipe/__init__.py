"""Wipe: a second simulated task where force matters, built through the task seam as a user's
task would be (``conf/task/wipe.yaml`` + ``conf/source/sim_wipe.yaml``, this package).

The follower holds an eraser from the start and wipes a marked patch on the table. The patch is
placed at random (position and any yaw), so the cameras must find it; a mark is cleaned only
where the eraser passes over it while pressing with a normal force inside a band, and cleaned
marks vanish from the rendered images. Stages (cumulative): reach, contact, half, clean, lift.

It stands on the sim engine (``dabi_exp.source.sim``: the arm scene, four-channel bilateral
controller and loop, observers, camera clock, rig, env base, hand model and recording loop), as
Put-in-Drawer does, and imports nothing of Put-in-Drawer.
"""
