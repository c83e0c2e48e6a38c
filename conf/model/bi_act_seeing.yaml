# bi_act_small made to look (model=bi_act_seeing): the same transformer, loss and chunk, with the
# options of a policy that must find a displaced object in its images (each one's off value is
# bi_act_small): a stride-8 feature map read out as spatial-softmax keypoints, random image shifts
# while training, the state token dropped for half of the training samples, and a training-only
# head that predicts the placement (object and cabinet xy) from the visual features.
defaults:
  - bi_act_small
  - _self_

name: bi_act_seeing
image_tokens: keypoints   # spatial softmax over the feature map: sub-cell object positions
keypoints: 16             # per camera
image_shift: 2            # px; the placement range moves the object ~+-8 px in the framed overhead view
state_dropout: 0.5        # break the copycat shortcut of steering by one's own state
state_input: true
use_cvae: true
aux_targets: [object_xy, cabinet_xy]
aux_weight: 1.0
backbone:
  name: small_cnn
  channels: [32, 64, 128]  # 3 stride-2 stages: a stride-8 map (6x8 at 48x64) for the keypoints
