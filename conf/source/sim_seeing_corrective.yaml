# sim_seeing's scene and demos, with corrections in them (issue "a policy that succeeds"): the
# scripted operator fixes each move's end from the true pose, so no sim_seeing demo ever shows a
# view off the object followed by the move that fixes it, and a policy's arrival error is never
# corrected (the covariate shift DAgger and DART address). Here, in half the demos' approach to
# the object and descent onto it, the operator first misses by 0.8-1.5 cm in a random direction,
# then corrects to the object (CORRECTION_S, 0.4 s). Every other move is sim_seeing's.
defaults:
  - sim_seeing
  - _self_

operator:
  correction_prob: 0.5
  correction_error: [0.008, 0.015]
  correction_moves: [to_object, lower_object]
