# A sim-only diagnostic, never a study default: model=bi_act_seeing given the true placement as
# state. Every demo's object and cabinet xy (its meta.yaml, world m) is one more encoder token in
# training, and each evaluation trial hands the policy its own scene's true values, in the same
# frame and units. What it completes is the ceiling for perfect perception of the placement: the
# gap to bi_act_seeing is what seeing costs, and what it still misses is lost elsewhere (aiming,
# grasping, the force channel). A real recording has no such values, and neither has a real
# trial: a job with this model on them is refused before it runs.
defaults:
  - bi_act_seeing
  - _self_

name: bi_act_seeing_oracle
oracle_inputs: [object_xy, cabinet_xy]
