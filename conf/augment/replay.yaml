# Blind open-loop replay of the training demos on the evaluation set: no training, no images, no
# state. Its row in Table II is the floor a trained policy must beat; every experiment sweeps it.
_target_: dabi_exp.augment.replay.BlindReplay
ratio: ${window.ratio}
off_slot: ${window.off_slot}
