# The study's sim (source=sim_study: object +-3 cm at any yaw, cabinet +-0.5 cm, today's camera
# timing, 40 demos) with the cameras framed for a policy that must see the object (issue: "a policy
# that sees"). At 48x64, measured on one demo (red bouncy ball): the overhead camera sees the
# object as 37 pixels, not ~8, and the gripper camera keeps it in view for 84 % of the approach
# frames (median 20 pixels) instead of 53 % (median 6). `python -m dabi_exp.record` prints the
# footprint for any framing. sim_study itself is unchanged, so its demos stay bit-identical.
defaults:
  - sim_study
  - _self_

scene:
  # framed on the work area (object placements, the pulled-out drawer, the handle), not the table:
  # 26 deg at 0.45 m covers about 21 x 28 cm, ~0.44 cm per pixel at 48x64
  overhead_eye: [0.19, 0.07, 0.45]
  overhead_target: [0.19, 0.07, 0.0]
  overhead_fov: 26.0
  # further back and higher on the wrist, tilted down more: the object stays in the lower half of
  # the view while the tool comes down on it
  gripper_cam_mount: [0.0, 0.0, 0.05]
  gripper_cam_tilt_deg: 35.0
