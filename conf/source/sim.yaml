# PyBullet Put-in-Drawer demonstrations recorded with simulated four-channel bilateral control
# (docs/design.md §5). The recording cache is keyed by a hash of this group, so anything here that
# changes the demos changes the hash.
kind: sim
# Where the demos go; null -> the shared cache dir chosen by the pipeline (config hash).
root: null
# Objects demonstrated (Table I names), one episode each x demos_per_object. The paper: 5 trained.
objects: [foam_ball, red_bouncy, pink_bouncy, black_bouncy, table_tennis]
demos_per_object: 1
# Demo seed (object pose jitter, operator timing/noise). Independent of the top-level training seed
# so every job of a sweep trains on the same demonstrations.
seed: 0
# A demo that misses a stage is discarded and re-recorded with the next seed, at most this often.
max_attempts: 5
robot_hz: 1000  # control/physics rate (Hz); physics timestep = 1/robot_hz
camera_hz: 100  # both cameras (Hz); must divide robot_hz (frames are synchronised with ticks)
image: {height: 96, width: 128}  # H x W per camera; the paper used 360 x 640
image_format: png  # png | jpg frames on disk

camera:
  # Timing of a real rig, for both cameras (each draws its own jitter and drops); the rollout env
  # applies the same timing to the policy's images (latest arrived frame, state at the query tick).
  latency_s: 0.03  # s: a frame shows the scene this long before its timestamp (USB cameras: 20-100 ms)
  jitter_s: 0.002  # s: +- uniform noise on each timestamp (host stamping); below half a period
  drop_prob: 0.0  # chance that a frame is missing from the stream (index methods refuse drops)
  # Two more clock faults, off unless set (add them with +source.camera.<key>=...; leaving them out
  # keeps this config's hash and its demos): capture_jitter_s (s, +- uniform shift of the exposure
  # itself, so of what a frame shows and its stamp together; with jitter_s below half a period)
  # and actual_hz (the rate the camera really runs at on the robot clock, e.g. 99.8 for a nominal
  # 100 Hz camera: its frames slide off the slots index pairing counts on). docs/design.md §5.

control:
  # Channels: joint1..joint4 (rad, N m) and the gripper (one finger's travel: m, N).
  # Position gains act on acceleration (1/s^2, 1/s); ~critically damped at ~35 rad/s per side.
  kp: [2500.0, 2500.0, 2500.0, 2500.0, 2500.0]
  kd: [100.0, 100.0, 100.0, 100.0, 100.0]
  # Force gain of the common mode (tau_l + tau_f -> 0); 1 = operator feels the scene 1:1.
  kf: [1.0, 1.0, 1.0, 1.0, 1.0]
  # Nominal inertia J_n (kg m^2; kg for the gripper) used by the DOB/RFOB and the position
  # channel; near pybullet's mass-matrix diagonal of the arm at typical poses.
  nominal_inertia: [0.009, 0.012, 0.005, 0.0008, 0.02]
  # Actuator saturation (XM430-W350 stall torque ~4.1 N m; gripper force in N).
  torque_limit: [4.1, 4.1, 4.1, 4.1, 8.0]
  # Observer cut-offs (rad/s). With quantised encoders, higher cut-offs pass more quantisation
  # noise into velocity and torque (300/100 gives ~0.1 N m tick-to-tick torque noise).
  velocity_cutoff: 100.0  # low-pass of the differentiated encoder angle
  dob_cutoff: 200.0  # disturbance observer
  rfob_cutoff: 40.0  # reaction-force observer (the recorded torque)
  # Arm encoders quantise the angle like the XM430's (4096 counts/rev, 1.5 mrad); velocity is
  # differentiated from these readings, as on the robot. 0 = ideal encoders.
  encoder_counts: 4096
  leader:
    # The leader is a model arm (no scene): per-channel inertia + viscous damping, gravity
    # compensated. Inertia equal to the follower's nominal one (same robot on both sides).
    inertia: [0.009, 0.012, 0.005, 0.0008, 0.02]
    damping: [0.01, 0.01, 0.005, 0.001, 0.2]  # N m s/rad (N s/m)

operator:
  # The scripted operator's hand: a PD spring on the leader towards a planned trajectory. Its
  # stiffness is given as a natural frequency (rad/s) of the teleoperated pair's inertia.
  hand_omega: [20.0, 20.0, 20.0, 20.0, 35.0]
  hand_zeta: 1.0
  # Gripper targets (m of finger travel): open for approach, fully closed to squeeze (the gap
  # between the target and the object's width sets the grip force via the hand spring).
  gripper_open: 0.016
  gripper_closed: -0.010
  gripper_hook: -0.008  # fingers closed while hooking the handle
  safe_z: 0.10  # m, tool height for moves over the scene
  carry_z: 0.11  # m, tool height while carrying the object
  open_target: 0.095  # m the operator pulls the drawer
  push_past: 0.008  # m the operator pushes past shut (presses the drawer against its stop)
  time_scale: 1.0  # nominal speed (durations below are multiplied by this)
  time_jitter: 0.1  # +- relative jitter of each segment's duration, per demo seed
  waypoint_noise: 0.002  # m, std of per-waypoint jitter in x/y
  force_noise: [0.003, 0.003, 0.002, 0.0005, 0.01]  # N m / N, std of the hand's tremor (low-passed)
  tremor_cutoff: 5.0  # rad/s, low-pass of the tremor noise
  settle: 0.3  # s at rest at the start
  # Person-like variation per demo (own random stream; neutral values give the demos recorded
  # before these keys existed): overall speed, bowed transfer paths, short pauses, corrections.
  speed_range: [0.8, 1.2]  # speed factor drawn per demo (segment durations divided by it)
  path_noise: 0.008  # m, std of the sideways/upward bow of moves between far points
  pause_prob: 0.15  # chance of a short pause before each segment
  pause_s: [0.1, 0.4]  # s, length of a pause
  correction_prob: 0.25  # chance a transfer move first misses its target and is corrected
  correction_error: 0.006  # m, size of that miss ([low, high]: drawn per miss)
  # correction_moves: [to_object, ...]  the moves that may miss (absent: the transfers between
  # far points; absent rather than null here so that the recordings cache keys stay as they were)

stages:
  open_min: 0.06  # m of drawer travel counted as open
  lift_min: 0.01  # m the object's bottom must be above the table to count as lifted
  close_max: 0.01  # m of travel that still counts as shut
  inside_margin: 0.002  # m the object centre must be inside the drawer walls
  rest_speed: 0.05  # m/s, a released object slower than this is resting

scene:
  cabinet_x: 0.215  # m, nominal world x of the cabinet front (robot base at the origin)
  cabinet_y: 0.0  # m, nominal world y of the cabinet's centre line
  # Placement variation per demo / rollout seed, so that the task needs the cameras: a demo
  # replayed open loop rarely hooks the handle or finds the object elsewhere (source=sim_fixed
  # is the scene before the cabinet moved: 0 / 0.01).
  cabinet_jitter: 0.02  # m, +- uniform jitter of the cabinet in x and y
  object_xy: [0.135, 0.145]  # m, nominal object position on the table
  object_jitter: 0.03  # m, +- uniform jitter in x and y per seed
  # m, least y distance from the object's centre to the pulled-out drawer's side wall: closer,
  # the open gripper touches the drawer; such a placement is drawn again (rarely: ~1 in 7)
  object_clearance: 0.045
  yaw_jitter: 3.1416  # rad, +- uniform yaw of the object (cylinders)
  table_friction: 0.8
  finger_friction: 1.6  # high: rubber finger pads
  finger_spinning_friction: 0.005
  drawer_mass: 0.25  # kg
  drawer_friction: 0.6  # N of Coulomb friction on the drawer runners
  drawer_surface_friction: 0.6
  finger_sync_stiffness: 800.0  # N/m coupling that mirrors the two fingers
  finger_sync_damping: 8.0  # N s/m
  solver_iterations: 50
  # Draw the (flat, uniformly lit) table as the background colour: identical frames, ~3x faster.
  table_as_background: true
  overhead_eye: [0.15, 0.0, 0.45]  # m
  overhead_target: [0.15, 0.0, 0.0]
  overhead_fov: 50.0  # deg (vertical)
  gripper_cam_mount: [0.07, 0.0, 0.03]  # m in the wrist (link5) frame: on top of the palm
  gripper_cam_tilt_deg: 20.0  # tilt from the tool axis towards the fingers
  gripper_fov: 75.0
