# Method 2 of the paper: R copies, robot samples from this frame until the next one (offsets 0..R-1).
_target_: dabi_exp.augment.Forward
ratio: ${window.ratio}
copies: ${window.copies}
stride: ${window.stride}
extra: ${window.extra}
