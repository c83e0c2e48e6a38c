# Scoring real-robot trials (docs/real_robot.md): `dabi-evaluate checkpoint=PATH eval=real` walks
# the operator through the fixed trial list (eval.objects x eval.trials, object-major) and asks each
# trial's stages at the terminal, or reads them from a sheet (eval.sheet=FILE); it writes
# eval/results.json in the sim's format (dabi-table makes Table II from it) and eval/scores.csv.
# The other keys are the sim evaluation's (default.yaml), used when eval.robot=sim.
defaults:
  - default
  - _self_

# Mark this eval group as real trials (dabi-evaluate scores instead of rolling out).
real: true
# The pipeline never scores real trials after training (this is an operator's session).
enabled: false
# The paper's protocol: 5 trials per object, every object of the task (null = the task's list).
trials: 5
objects: null
# A scored-trials sheet filled in afterwards: CSV, header `object,trial,<each stage of the task>`
# (Put-in-Drawer: object,trial,open,pick,move,place,close), one row per trial, trial numbers 1 ..
# eval.trials, cells 0 or 1 (a stage counts only after every earlier one). null = ask at the
# terminal.
sheet: null
# Who moves the robot while the terminal asks: `external` (the rig's own client, e.g. the ROS 2
# node, against a `dabi-serve` started by the operator) or `sim` (the task's sim as the robot
# through a policy server started here: a dry run of the protocol; its own stage flags are shown
# as a hint).
robot: external
# The placement marker of each trial number (the marks on the table the object is put on): a list
# of eval.trials names, or null (the marker is the trial number).
markers: null
# Whether each trial number's marker lies inside the range the demos were recorded over
# (results.json trials[].placement.in_demo_range): one true/false for all, or a list per trial.
markers_in_demo_range: true
