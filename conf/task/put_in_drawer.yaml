# The paper's Put-in-Drawer task: open the drawer, pick the object, move it over the drawer, place
# it inside, close the drawer (Table II's stages, scored cumulatively). A task of your own is one
# YAML like this in your config dir (hydra.searchpath) and an env class in your package.
name: put_in_drawer
# Stages in order; every results.json and table column follows this list.
stages: [open, pick, move, place, close]
# Table I's objects in table order; trained = part of the training demonstrations.
objects:
  foam_ball: {trained: true, label: Foam ball}
  red_bouncy: {trained: true, label: Red bouncy}
  pink_bouncy: {trained: true, label: Pink bouncy}
  black_bouncy: {trained: true, label: Black bouncy}
  table_tennis: {trained: true, label: Table tennis}
  bottle_cap: {trained: false, label: Bottle cap}
  eye_cream: {trained: false, label: Eye cream}
  glue_jar: {trained: false, label: Glue jar}
# The paper's Table II ({method: {object: {stage|total: %}}}) shown beside ours; null for none.
paper_table: dabi_exp.report.paper.PAPER_TABLE2
# As printed above the tables.
title: Put-in-Drawer
# The rollout env (a dabi_exp.tasks.seam.TaskEnv), built with source_cfg = the run's sim settings (the
# demos' own source when source=sim, eval.env_source otherwise) and the other keys here.
env:
  _target_: dabi_exp.tasks.put_in_drawer.env.PutInDrawerEnv
# The task's simulator (source.kind=sim), reached through these dotted paths; a task without one
# says `sim: null` and trains on recordings (source=real).
sim:
  # (source_cfg, out_dir, progress) -> records the source config's demos into out_dir
  recorder: dabi_exp.tasks.put_in_drawer.recorder.record_sim_dataset
  # (source_cfg, seed, scale) -> the placement a trial's seed draws, as results.json records it
  placements: dabi_exp.tasks.put_in_drawer.placement.trial_placement
  # (source_cfg, object) -> the object's size and placement range in pixels per camera
  footprint: dabi_exp.tasks.put_in_drawer.footprint.pixel_footprint
