# The sim as it was before placement variation and camera timing: the cabinet never moves, the
# object moves +-1 cm, the operator varies only its segment timing and waypoints, and the cameras
# are ideal (no latency, jitter or drops). Reproduces the tables recorded with it; give
# eval.placement_seed=null eval.placement_range=1 for its evaluation seeds too.
defaults:
  - sim
  - _self_

camera: {latency_s: 0.0, jitter_s: 0.0, drop_prob: 0.0}
operator:
  speed_range: [1.0, 1.0]
  path_noise: 0.0
  pause_prob: 0.0
  correction_prob: 0.0
scene:
  cabinet_jitter: 0.0
  object_jitter: 0.01
