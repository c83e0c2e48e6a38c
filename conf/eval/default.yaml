# Rollouts of the trained policy in the task's env (Put-in-Drawer: the PyBullet sim, Table II protocol).
enabled: true
# The checkpoint evaluated into eval/results.json, fixed before training: last | best_val | a step
# count N. best_val selects on validation loss; with data.split=copies that is near-copies of the
# training data for a many-copy method, but whole held-out demos (never trained) for one copy per
# demo (downsample), which then trains on fewer demos: results.json's checkpoint_selection_note says which.
checkpoint: last
# More optimizer-step counts to keep and evaluate from the same run (a budget curve for the cost of
# one training run), each into eval/step_<N>/results.json; [] for none.
curve_steps: []
# The source config the task's env is built from: null = the run's own source (a sim-trained
# policy is rolled out in the sim it was trained in); a packaged source choice (`sim`) or a path
# to a source YAML to roll out a policy trained on another source (e.g. source=real).
env_source: null
# Objects to evaluate, in table order; null = every object of the task (Put-in-Drawer: the 8 of
# Table I, trained and untrained).
objects: null
# Trials per object (the paper evaluated each object 5 times).
trials: 5
# end a trial whose stages have not advanced for this many seconds; null = only the time limit
stall_seconds: null
# The fixed evaluation set: trial t of object o (Table I order) gets seed
# base_seed + 1e6 * placement_seed + 1000 * o + t, the same for every method and every training
# seed, disjoint from every demo seed (the sim's demo seeds are 31-bit, below 2^31). The seed fixes
# the placement (object, cabinet) and the camera timing draws.
# placement_seed: null = base_seed + 1000 * seed + t for every object (before the fixed set).
base_seed: 2147483648
placement_seed: 0
# Placement jitter ranges at evaluation, times the demos' (source.scene.*_jitter): > 1 puts some
# trials outside the range the demos were drawn from (each trial records in_demo_range).
placement_range: 1.2
# Time limit of one rollout in seconds of sim time.
max_seconds: 30
# Temporal ensembling of overlapping action chunks (weights exp(-m * i), oldest first; m in
# [-1, 1], ACT's 0.01 weighs them almost alike, a negative m favours the newest chunks).
temporal_ensemble: true
ensemble_m: 0.01
# Ensemble only the newest N chunks that cover a step (null: all of them, ACT's), so a chunk made
# from the latest images weighs at least 1/N instead of 1/chunk_size.
ensemble_last: null
# With temporal_ensemble: false, execute this many actions of each chunk open loop before asking
# the policy again (ACT on its real robot; Diffusion Policy predicts 16 and executes 8); null = the
# first action of every chunk.
execute_k: null
# Which scenes the trials face: `fixed` (the evaluation set above) or `demos` (each recorded demo's
# own seed at placement range 1: the exact placement and camera timing of a demo the policy trained
# on, the in-distribution diagnostic). demo_recordings: the demos' dataset dir; null = the run's own
# recordings (the cache).
scenes: fixed
demo_recordings: null
# false: the follower tracks the predicted position only (the force error held at zero), a
# diagnostic of how much the rollout rides on the predicted torque. true: the four-channel law.
follower_force: true
# Write an mp4 (overhead | gripper) of these trial indices for every object; [] for none.
video_trials: []
device: cpu
# Trials stepped in lock-step, each in its own sim env, with ONE batched policy call per camera step
# (benchmarks/study_profile.py: batch 8 costs ~2 batch-1 calls). 1 = one trial at a time. Batched
# matmuls round differently (~1e-6), so a neural policy's trajectories can differ slightly from
# envs=1: a speed option, off by default. Memory: one PyBullet world per env.
envs: 1
# Hardware-in-the-loop (docs/real_robot.md): the policy in a server process (dabi_exp.serve) and the
# task's sim as the robot behind the client, over the socket; the same trials and results.json, bit
# for bit those of envs=1 in-process on CPU. One trial at a time whatever eval.envs says.
via_server: false
# The server's endpoint (tcp://HOST:PORT) when one is already running; null = start one for this
# evaluation, with its settings, and stop it at the end.
server: null
hil:
  # Wall seconds a server started for the evaluation may take to load its policy and print `serving`.
  start_timeout_s: 300.0
  # Wall seconds the sim-as-robot waits for each answer: its clock stops meanwhile (a real rig
  # waits one period), so a slow machine changes no trial.
  answer_timeout_s: 30.0
  # Unanswered periods in a row before the robot holds, and before the trial is aborted (the
  # evaluation then stops; the finished trials are journaled and a rerun resumes).
  watchdog_periods: 2
  abort_periods: 4
  # The robot's command limits (dabi_exp.deploy.limits: angle_lower, angle_upper, max_angle_step,
  # max_velocity, max_torque); null = none beyond the rollout's own joint-limit check.
  limits: null
