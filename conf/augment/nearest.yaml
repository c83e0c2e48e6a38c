# DABI's window matched on timestamps (robust to camera jitter, dropped frames, non-integer rates).
_target_: dabi_exp.augment.Nearest
ratio: ${window.ratio}
copies: ${window.copies}
stride: ${window.stride}
extra: ${window.extra}
