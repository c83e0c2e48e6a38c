"""Wipe: a second simulated task where force matters, built through the task seam as a user's
task would be (``conf/task/wipe.yaml`` + ``conf/source/sim_wipe.yaml``, this package).

The follower holds an eraser from the start and wipes a marked patch on the table. The patch is
placed at random (position and any yaw), so the cameras must find it; a mark is cleaned only
where the eraser passes over it while pressing with a normal force inside a band, and cleaned
marks vanish from the rendered images. Stages (cumulative): reach, contact, half, clean, lift.

It reuses the Put-in-Drawer sim's arm, four-channel bilateral controller, observers and camera
clock (``dabi_exp.source.sim``) without changing them.
"""
