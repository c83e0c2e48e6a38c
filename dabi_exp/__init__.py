"""dabi-exp: ablation studies of data augmentation for bilateral-control imitation learning.

Data flow, one sub-package per stage: ``source`` (record demos at native rates) -> ``augment``
(index plans per copy) -> ``data`` (augmented training view) -> ``policy`` (Bi-ACT, Lightning)
-> ``evaluation`` (sim rollouts, per-stage flags) -> ``report`` (Table II).
"""

__version__ = "0.1.0"
