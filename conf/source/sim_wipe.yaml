# The wipe task's simulator (task=wipe): the Put-in-Drawer sim's arm, four-channel bilateral
# controller and camera clock (the same rates, control gains and camera timing as source=sim),
# a table with a patch of marks placed at random, and a scripted operator that wipes it while
# regulating the force it feels through the leader. Recorded as every sim source is:
#   python -m dabi_exp.record task=wipe source=sim_wipe
kind: sim
root: null
objects: [ink_blot, marker_red, marker_blue, coffee_ring, chalk_white]  # patches recorded (task.objects)
demos_per_object: 8
seed: 0
max_attempts: 5
robot_hz: 1000
camera_hz: 100
image: {height: 48, width: 64}
image_format: png

camera:  # as source=sim: USB-like latency and stamp jitter
  latency_s: 0.03
  jitter_s: 0.002
  drop_prob: 0.0

control:  # as source=sim (the same arm and controller)
  kp: [2500.0, 2500.0, 2500.0, 2500.0, 2500.0]
  kd: [100.0, 100.0, 100.0, 100.0, 100.0]
  kf: [1.0, 1.0, 1.0, 1.0, 1.0]
  nominal_inertia: [0.009, 0.012, 0.005, 0.0008, 0.02]
  torque_limit: [4.1, 4.1, 4.1, 4.1, 8.0]
  velocity_cutoff: 100.0
  dob_cutoff: 200.0
  rfob_cutoff: 40.0
  encoder_counts: 4096
  leader:
    inertia: [0.009, 0.012, 0.005, 0.0008, 0.02]
    damping: [0.01, 0.01, 0.005, 0.001, 0.2]

operator:
  hand_omega: [25.0, 25.0, 25.0, 60.0, 35.0]  # rad/s: a firm wrist keeps the eraser flat on the table
  hand_zeta: 1.0
  grip: -0.004  # finger travel while holding the eraser
  safe_z: 0.08  # m, tool height for moves over the table
  hover: 0.012  # m above the surface where the slow descent onto the patch starts
  force_range: [2.0, 3.5]  # N, the pressure a demo aims for (drawn per demo, inside the band)
  force_gain: 4.0  # 1/s, how fast the operator corrects its push by the force it feels
  approach_speed: 0.025  # m/s it moves down onto the table, then holds that height and pushes
  stroke_speed: [0.05, 0.08]  # m/s along a stroke, drawn per demo
  lane_overlap: [0.15, 0.35]  # share of the eraser's width each lane overlaps the last, per demo
  margin: 0.008  # m the eraser's face runs past the patch's edge at either end of a stroke
  time_scale: 1.0
  time_jitter: 0.1
  waypoint_noise: 0.002
  force_noise: [0.003, 0.003, 0.002, 0.0005, 0.01]
  tremor_cutoff: 5.0
  settle: 0.3

stages:
  reach_height: 0.015  # m of the eraser's face above the table that counts as reached (over the patch)
  reach_margin: 0.03  # m beyond the patch's half-diagonal that still counts as over it
  contact_window: 1.0  # s after first touching in which the force must enter the band
  touch_force: 0.2  # N that counts as touching
  half: 0.5  # share of the marks wiped
  clean: 0.9
  lift_height: 0.03  # m the eraser's face must rise after cleaning

scene:
  patch_xy: [0.17, 0.0]  # m, nominal centre of the patch
  patch_jitter: 0.03  # m, +- uniform jitter in x and y per seed
  yaw_jitter: 3.1416  # rad, +- uniform yaw of the patch
  force_min: 1.0  # N: lighter than this leaves the marks
  force_max: 5.0  # N: harder than this smears instead of wiping (and nears the joints' limits)
  eraser_mass: 0.01
  eraser_friction: 0.2
  table_friction: 0.8
  finger_sync_stiffness: 800.0
  finger_sync_damping: 8.0
  solver_iterations: 50
  table_as_background: true
  gripper_cam_mount: [0.07, 0.0, 0.03]  # m in the wrist frame: on top of the palm
  gripper_cam_tilt_deg: 20.0
  gripper_fov: 75.0
  overhead_eye: [0.17, 0.0, 0.45]
  overhead_target: [0.17, 0.0, 0.0]
  overhead_fov: 28.0
