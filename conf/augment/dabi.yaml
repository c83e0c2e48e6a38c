# Method 3 of the paper (DABI): R copies, robot samples symmetric around the frame (-4..+5 for R=10).
defaults:
  - _windowed
  - _self_

off_slot: ${window.off_slot}  # index pairing: refuse | pair an off-slot stream
_target_: dabi_exp.augment.Dabi
