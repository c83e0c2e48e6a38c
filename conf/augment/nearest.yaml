# DABI's window matched on timestamps (robust to camera jitter, dropped frames, non-integer rates).
defaults:
  - _windowed
  - _self_

_target_: dabi_exp.augment.Nearest
