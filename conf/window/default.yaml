# How augmented copies are laid out inside one camera period (docs/design.md §4).
# ratio: robot samples per camera frame; `auto` infers it from the timestamps' median periods.
ratio: auto
# copies: augmented copies per episode; `auto` = ratio (10 for 1000 Hz robot / 100 Hz camera).
copies: auto
# stride: spacing of the offsets in robot samples (copies=5, stride=2 spreads 5 copies over 10).
stride: 1
# extra: which side of the frame gets the odd sample when the window is even (`after`|`before`).
extra: after
# off_slot: what an index method (downsample, forward, dabi, noise, replay) does with a stream whose
# frames are not all on their index slot (a dropped frame, or a camera clock drifting half a period
# from the robot's): `refuse` (stop, naming the frame) | `pair` (pair by index anyway, as the
# paper's method would on such a camera, and warn; for timing studies). nearest ignores it.
off_slot: refuse
