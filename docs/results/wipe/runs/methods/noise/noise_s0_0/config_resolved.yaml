source:
  kind: sim
  root: null
  objects:
  - ink_blot
  - marker_red
  - marker_blue
  - coffee_ring
  - chalk_white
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
    - 25.0
    - 25.0
    - 25.0
    - 60.0
    - 35.0
    hand_zeta: 1.0
    grip: -0.004
    safe_z: 0.08
    hover: 0.012
    force_range:
    - 2.0
    - 3.5
    force_gain: 4.0
    approach_speed: 0.025
    stroke_speed:
    - 0.05
    - 0.08
    lane_overlap:
    - 0.15
    - 0.35
    margin: 0.008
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
  stages:
    reach_height: 0.015
    reach_margin: 0.03
    contact_window: 1.0
    touch_force: 0.2
    half: 0.5
    clean: 0.9
    lift_height: 0.03
  scene:
    patch_xy:
    - 0.17
    - 0.0
    patch_jitter: 0.03
    yaw_jitter: 3.1416
    force_min: 1.0
    force_max: 5.0
    eraser_mass: 0.01
    eraser_friction: 0.2
    table_friction: 0.8
    finger_sync_stiffness: 800.0
    finger_sync_damping: 8.0
    solver_iterations: 50
    table_as_background: true
    gripper_cam_mount:
    - 0.07
    - 0.0
    - 0.03
    gripper_cam_tilt_deg: 20.0
    gripper_fov: 75.0
    overhead_eye:
    - 0.17
    - 0.0
    - 0.45
    overhead_target:
    - 0.17
    - 0.0
    - 0.0
    overhead_fov: 28.0
task:
  name: wipe
  stages:
  - reach
  - contact
  - half
  - clean
  - lift
  objects:
    ink_blot:
      trained: true
      label: Ink blot
    marker_red:
      trained: true
      label: Red marker
    marker_blue:
      trained: true
      label: Blue marker
    coffee_ring:
      trained: true
      label: Coffee ring
    chalk_white:
      trained: true
      label: White chalk
    marker_green:
      trained: false
      label: Green marker
    crayon_purple:
      trained: false
      label: Purple crayon
    soot_grey:
      trained: false
      label: Grey soot
  paper_table: null
  title: Wipe
  env:
    _target_: dabi_exp.tasks.wipe.env.WipeEnv
  sim:
    recorder: dabi_exp.tasks.wipe.recorder.record_wipe_dataset
    placements: dabi_exp.tasks.wipe.rig.trial_placement
    footprint: null
augment:
  ratio: auto
  copies: auto
  stride: 1
  extra: after
  _target_: dabi_exp.augment.Noise
  scale: 1.0
  seed: 0
window:
  ratio: auto
  copies: auto
  stride: 1
  extra: after
model:
  name: bi_act_seeing
  _target_: dabi_exp.policy.BiActLightningModule
  chunk_size: 50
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
  use_cvae: true
  aux_targets:
  - patch_xy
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
trainer:
  _target_: lightning.pytorch.Trainer
  accelerator: cpu
  devices: 1
  strategy: auto
  precision: 32-true
  budget: steps
  max_steps: 12000
  epochs: null
  max_epochs: null
  val_check_interval: 1000
  check_val_every_n_epoch: null
  limit_val_batches: 50
  num_sanity_val_steps: 0
  checkpoint_every_n_steps: null
  gradient_clip_val: 10.0
  log_every_n_steps: 10
  enable_progress_bar: false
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
  trials: 9
  stall_seconds: 15
  base_seed: 2147483648
  placement_seed: 0
  placement_range: 1.2
  max_seconds: 25
  temporal_ensemble: true
  ensemble_m: 0.01
  video_trials: []
  device: cpu
  envs: 8
seed: 0
method: noise
cache_dir: /work/main/outputs/cache
threads: 1
logger:
- csv
resume: auto
data:
  chunk_size: 50
  batch_size: 8
  val_fraction: 0.0
  split_seed: 1234
  split: episodes
  sampling: frames
  num_workers: 0
training_run:
  budget:
    budget: steps
    epochs: null
    max_steps: 12000
    sampling: frames
    epoch_items: 315010
    steps_per_epoch: 39377
    planned_steps: 12000
  optimizer_steps: 12000
  epochs_run: 1
  epochs_equivalent: 0.305
