# Config of `python -m dabi_exp.convert`: where the data comes from (input) and what to write
# (output), e.g. input=ros2 input.path=BAGS output.root=DIR. The conversion is atomic: a failed
# one leaves output.root absent (or empty) and names the bag, topic or file at fault.
defaults:
  - input: ros2
  - output: dabi
  - _self_

export:
  # output=lerobot: the augmenter (a conf/augment/ name) whose copies become LeRobot episodes:
  # downsample = one episode per demo; dabi / forward / nearest = R episodes per demo (5 -> 50).
  augment: downsample
  # its window parameters (DESIGN §4); null = window/default.yaml's (ratio auto, copies auto, ...)
  window:
    ratio: null
    copies: null
    stride: null
    extra: null

hydra:
  run:
    dir: outputs/convert/${now:%Y-%m-%d_%H-%M-%S}_${hydra:runtime.choices.input}_to_${hydra:runtime.choices.output}
  job:
    chdir: false
