# The calibrated sim (sim_seeing) under a mildly imperfect camera clock, for the timing study
# (docs/results/study/PLAN.md): each exposure moves +-1 ms (capture jitter, so what a frame shows
# moves with its stamp) and the cameras really run at 99.95 Hz on the robot's clock (0.05 %: a
# 15 s demo's last frame is 7.5 ms behind its index slot, under one camera period). No drops.
# Index pairing is off by up to about a period here; timestamps are off by the 2 ms stamp jitter.
defaults:
  - sim_seeing
  - _self_

camera:
  capture_jitter_s: 0.001
  actual_hz: 99.95
