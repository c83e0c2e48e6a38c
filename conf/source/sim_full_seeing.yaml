# The full-variation sim (source=sim: cabinet +-2 cm, object +-3 cm at any yaw, the person-like
# operator, today's camera timing) with sim_seeing's cameras (the overhead view framed on the work
# area, the gripper camera on top of the palm as in sim) and its 40 demos (8 per object).
defaults:
  - sim
  - _self_

demos_per_object: 8
scene:
  overhead_eye: [0.19, 0.07, 0.45]
  overhead_target: [0.19, 0.07, 0.0]
  overhead_fov: 26.0
