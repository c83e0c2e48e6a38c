# Control: R copies of downsample with Gaussian noise on the state (copy 0 clean), its
# per-dimension size measured from the data as the spread within one camera period. Asks: is DABI
# just noise injection? (dabi_exp/augment/noise.py)
defaults:
  - _windowed
  - _self_

off_slot: ${window.off_slot}  # index pairing: refuse | pair an off-slot stream
_target_: dabi_exp.augment.Noise
# multiplies the measured within-period standard deviation
scale: 1.0
# fixes the noise of every (episode, copy, frame); moves with the training seed
seed: ${seed}
