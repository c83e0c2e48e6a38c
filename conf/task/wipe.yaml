# Wipe: the follower holds an eraser and wipes a marked patch placed at random on the table; a
# mark is wiped only where the eraser passes while pressing inside the force band
# (source.scene.force_min..force_max), so the task needs the cameras to find the patch and the
# force to clean it. Stages are cumulative. Record and train it as any task:
#   python -m dabi_exp.train task=wipe source=sim_wipe augment=downsample
name: wipe
stages: [reach, contact, half, clean, lift]
# The patches, in table order; trained = recorded in the demos (source.objects).
objects:
  ink_blot: {trained: true, label: Ink blot}
  marker_red: {trained: true, label: Red marker}
  marker_blue: {trained: true, label: Blue marker}
  coffee_ring: {trained: true, label: Coffee ring}
  chalk_white: {trained: true, label: White chalk}
  marker_green: {trained: false, label: Green marker}
  crayon_purple: {trained: false, label: Purple crayon}
  soot_grey: {trained: false, label: Grey soot}
paper_table: null
title: Wipe
env:
  _target_: dabi_exp.tasks.wipe.env.WipeEnv
sim:
  recorder: dabi_exp.tasks.wipe.recorder.record_wipe_dataset
  placements: dabi_exp.tasks.wipe.rig.trial_placement
  footprint: null
