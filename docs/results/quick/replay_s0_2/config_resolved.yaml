source:
  kind: sim
  root: null
  objects:
  - foam_ball
  - red_bouncy
  - pink_bouncy
  - black_bouncy
  - table_tennis
  demos_per_object: 8
  seed: 0
  max_attempts: 5
  robot_hz: 1000
  camera_hz: 100
  image:
    height: 48
    width: 64
  image_format: png
  camera:
    latency_s: 0.03
    jitter_s: 0.002
    drop_prob: 0.0
  control:
    kp:
    - 2500.0
    - 2500.0
    - 2500.0
    - 2500.0
    - 2500.0
    kd:
    - 100.0
    - 100.0
    - 100.0
    - 100.0
    - 100.0
    kf:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    nominal_inertia:
    - 0.009
    - 0.012
    - 0.005
    - 0.0008
    - 0.02
    torque_limit:
    - 4.1
    - 4.1
    - 4.1
    - 4.1
    - 8.0
    velocity_cutoff: 100.0
    dob_cutoff: 200.0
    rfob_cutoff: 40.0
    encoder_counts: 4096
    leader:
      inertia:
      - 0.009
      - 0.012
      - 0.005
      - 0.0008
      - 0.02
      damping:
      - 0.01
      - 0.01
      - 0.005
      - 0.001
      - 0.2
  operator:
    hand_omega:
    - 20.0
    - 20.0
    - 20.0
    - 20.0
    - 35.0
    hand_zeta: 1.0
    gripper_open: 0.016
    gripper_closed: -0.01
    gripper_hook: -0.008
    safe_z: 0.1
    carry_z: 0.11
    open_target: 0.095
    push_past: 0.008
    time_scale: 1.0
    time_jitter: 0.1
    waypoint_noise: 0.002
    force_noise:
    - 0.003
    - 0.003
    - 0.002
    - 0.0005
    - 0.01
    tremor_cutoff: 5.0
    settle: 0.3
    speed_range:
    - 1.0
    - 1.0
    path_noise: 0.0
    pause_prob: 0.0
    pause_s:
    - 0.1
    - 0.4
    correction_prob: 0.0
    correction_error: 0.006
  stages:
    open_min: 0.06
    lift_min: 0.01
    close_max: 0.01
    inside_margin: 0.002
    rest_speed: 0.05
  scene:
    cabinet_x: 0.215
    cabinet_y: 0.0
    cabinet_jitter: 0.005
    object_xy:
    - 0.135
    - 0.145
    object_jitter: 0.03
    object_clearance: 0.045
    yaw_jitter: 3.1416
    table_friction: 0.8
    finger_friction: 1.6
    finger_spinning_friction: 0.005
    drawer_mass: 0.25
    drawer_friction: 0.6
    drawer_surface_friction: 0.6
    finger_sync_stiffness: 800.0
    finger_sync_damping: 8.0
    solver_iterations: 50
    table_as_background: true
    overhead_eye:
    - 0.19
    - 0.07
    - 0.45
    overhead_target:
    - 0.19
    - 0.07
    - 0.0
    overhead_fov: 26.0
    gripper_cam_mount:
    - 0.07
    - 0.0
    - 0.03
    gripper_cam_tilt_deg: 20.0
    gripper_fov: 75.0
task:
  name: put_in_drawer
  stages:
  - open
  - pick
  - move
  - place
  - close
  objects:
    foam_ball:
      trained: true
      label: Foam ball
    red_bouncy:
      trained: true
      label: Red bouncy
    pink_bouncy:
      trained: true
      label: Pink bouncy
    black_bouncy:
      trained: true
      label: Black bouncy
    table_tennis:
      trained: true
      label: Table tennis
    bottle_cap:
      trained: false
      label: Bottle cap
    eye_cream:
      trained: false
      label: Eye cream
    glue_jar:
      trained: false
      label: Glue jar
  paper_table: dabi_exp.report.paper.PAPER_TABLE2
  title: Put-in-Drawer
  env:
    _target_: dabi_exp.tasks.put_in_drawer.env.PutInDrawerEnv
  sim:
    recorder: dabi_exp.tasks.put_in_drawer.recorder.record_sim_dataset
    placements: dabi_exp.tasks.put_in_drawer.placement.trial_placement
    footprint: dabi_exp.tasks.put_in_drawer.footprint.pixel_footprint
augment:
  _target_: dabi_exp.augment.replay.BlindReplay
  ratio: auto
  off_slot: refuse
window:
  ratio: auto
  copies: auto
  stride: 1
  extra: after
  off_slot: refuse
model:
  name: bi_act_seeing
  _target_: dabi_exp.policy.BiActLightningModule
  chunk_size: 30
  action_stride: 5
  lr: 0.0002
  weight_decay: 0.0001
  kl_weight: 10.0
  hidden_dim: 128
  dim_feedforward: 512
  enc_layers: 2
  dec_layers: 1
  style_enc_layers: 2
  nheads: 8
  dropout: 0.1
  state_noise: 0.0
  image_tokens: keypoints
  keypoints: 16
  image_shift: 2
  state_dropout: 0.5
  state_input: true
  state_channels:
  - angle
  - velocity
  - torque
  action_weights:
    angle: 1.0
    velocity: 1.0
    torque: 1.0
  torque_contact_weight: 0.0
  use_cvae: true
  aux_targets:
  - object_xy
  - cabinet_xy
  aux_weight: 1.0
  latent_dim: 32
  state_dim: 15
  action_dim: 15
  backbone:
    name: small_cnn
    channels:
    - 32
    - 64
    - 128
    weights: null
    lr: 0.0002
    pretrain: none
    pretrain_steps: 3000
    pretrain_batch: 64
    pretrain_lr: 0.001
    pretrain_shift: 2
trainer:
  _target_: lightning.pytorch.Trainer
  accelerator: cpu
  devices: 1
  strategy: auto
  precision: 32-true
  budget: steps
  max_steps: 6000
  epochs: null
  max_epochs: null
  val_check_interval: 1000
  check_val_every_n_epoch: null
  limit_val_batches: 50
  num_sanity_val_steps: 0
  checkpoint_every_n_steps: null
  gradient_clip_val: 10.0
  log_every_n_steps: 10
  enable_progress_bar: true
  progress_refresh_rate: 20
  fused_optimizer: true
  channels_last: false
  compile: false
  deterministic: false
schedule:
  name: warmup_cosine
  warmup_steps: 200
  min_lr_ratio: 0.1
  ema_decay: null
eval:
  enabled: true
  checkpoint: last
  curve_steps: []
  env_source: null
  objects: null
  trials: 6
  stall_seconds: 15
  base_seed: 2147483648
  placement_seed: 1
  placement_range: 1.2
  max_seconds: 30
  temporal_ensemble: true
  ensemble_m: 0.01
  ensemble_last: null
  execute_k: null
  scenes: fixed
  demo_recordings: null
  follower_force: true
  video_trials: []
  device: cpu
  envs: 8
  via_server: false
  server: null
  hil:
    start_timeout_s: 300.0
    answer_timeout_s: 30.0
    watchdog_periods: 2
    abort_periods: 4
    limits: null
seed: 0
method: replay
cache_dir: /tmp/fresh/outputs/cache
threads: 1
record_workers: auto
logger:
- csv
resume: auto
data:
  chunk_size: 30
  batch_size: 8
  val_fraction: 0.0
  split_seed: 1234
  split: episodes
  sampling: frames
  num_workers: 0
