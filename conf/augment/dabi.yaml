# Method 3 of the paper (DABI): R copies, robot samples symmetric around the frame (-4..+5 for R=10).
_target_: dabi_exp.augment.Dabi
ratio: ${window.ratio}
copies: ${window.copies}
stride: ${window.stride}
extra: ${window.extra}
