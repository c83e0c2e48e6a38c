# Method 2 of the paper: R copies, robot samples from this frame until the next one (offsets 0..R-1).
defaults:
  - _windowed
  - _self_

_target_: dabi_exp.augment.Forward
