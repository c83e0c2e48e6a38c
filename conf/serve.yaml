# Config of `python -m dabi_exp.serve checkpoint=PATH`: a trained policy served to a robot
# (docs/real_robot.md). The execution settings (eval.temporal_ensemble, eval.ensemble_m) are the
# training run's, from its config_resolved.yaml, unless this command line sets them; eval.device
# picks cpu or cuda; threads sets torch's threads (1 keeps the in-process evaluation's float path).
defaults:
  - config
  - _self_

# The checkpoint to serve (required), e.g. outputs/runs/<run>/checkpoints/last.ckpt.
checkpoint: ???
# Take the rates the policy was trained at (robot_hz, camera_hz) from the run's source config.
use_run_source: true
threads: 1

serve:
  # Interface and TCP port to listen on; port 0 = any free port (the `serving` line names it).
  # 127.0.0.1 serves this machine only; 0.0.0.0 every interface (put a robot's LAN only behind it).
  host: 127.0.0.1
  port: 5555
  # A camera frame older than this (s) relative to the state it comes with is refused (stale_stamp):
  # the sim's frames are at most latency + a dropped frame or two old.
  max_frame_age_s: 0.1
  # Steps closer than (1 - tolerance) camera periods are refused (wrong_rate); a gap longer than
  # (1 + tolerance) periods (the robot held) restarts the temporal ensembling.
  rate_tolerance: 0.25
  # Trials (client sessions) kept at once; the least recently reset is dropped past this.
  max_sessions: 16
  # A call past the camera period is logged at most once per this many seconds (with the count).
  warn_every_s: 1.0

hydra:
  run:
    dir: outputs/serve/${now:%Y-%m-%d_%H-%M-%S}
