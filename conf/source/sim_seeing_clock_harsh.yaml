# The calibrated sim (sim_seeing) under a harsh camera clock, for the timing study
# (docs/results/study/PLAN.md): each exposure moves +-2.5 ms (with the 2 ms stamp jitter, just
# under half a period), the cameras really run at 99.83 Hz (a rate measured on real bags; a 15 s
# demo's last frame is 25 ms, 2.5 periods, behind its index slot) and drop 0.2 % of frames (about
# 3 per camera per demo, each moving every later frame a period further off its index slot).
# The index methods run here only with window.off_slot=pair (they refuse such a stream by default).
defaults:
  - sim_seeing
  - _self_

camera:
  capture_jitter_s: 0.0025
  actual_hz: 99.83
  drop_prob: 0.002
