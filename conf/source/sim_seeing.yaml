# The calibrated sim of a policy that sees (docs/results/calibration/README.md): sim_study's demos
# and variation, sim_framed's overhead view framed on the work area, and the gripper camera back
# on top of the palm, tilted 20 deg (sim_study's mount), which shows the object larger between the
# fingers at the grasp than sim_framed's mount (9.1 against 6.4 px for the foam ball at 48x64) and
# picked more in calibration (the `see_wrist_*` runs). The same demos as
#   source=sim_framed source.scene.gripper_cam_mount=[0.07,0.0,0.03] source.scene.gripper_cam_tilt_deg=20.0
defaults:
  - sim_framed
  - _self_

scene:
  gripper_cam_mount: [0.07, 0.0, 0.03]
  gripper_cam_tilt_deg: 20.0
