# Method 1 of the paper: downsample the 1000 Hz robot data to the camera rate, no augmentation.
_target_: dabi_exp.augment.Downsample
ratio: ${window.ratio}
off_slot: ${window.off_slot}
