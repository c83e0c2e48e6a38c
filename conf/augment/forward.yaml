# Method 2 of the paper: R copies, robot samples from this frame until the next one (offsets 0..R-1).
defaults:
  - _windowed
  - _self_

off_slot: ${window.off_slot}  # index pairing: refuse | pair an off-slot stream
_target_: dabi_exp.augment.Forward
