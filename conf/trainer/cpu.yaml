# Lightning Trainer on CPU (trainer=cpu; the default): trainer/default.yaml as it is.
defaults:
  - default
  - _self_
