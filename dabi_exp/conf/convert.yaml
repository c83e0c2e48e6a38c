# Config of `python -m dabi_exp.convert`: where the data comes from (input) and what to write
# (output), e.g. input=ros2 input.path=BAGS output.root=DIR. The conversion is atomic: a failed
# one leaves output.root absent (or empty) and names the bag, topic or file at fault.
defaults:
  - input: ros2
  - output: dabi
  - _self_

hydra:
  run:
    dir: outputs/convert/${now:%Y-%m-%d_%H-%M-%S}_${hydra:runtime.choices.input}_to_${hydra:runtime.choices.output}
  job:
    chdir: false
