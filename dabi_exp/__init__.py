"""dabi-exp: ablation studies of data augmentation for bilateral-control imitation learning.

Data flow, one sub-package per stage: ``source`` (record demos at native rates) -> ``augment``
(index plans per copy) -> ``data`` (augmented training view) -> ``policy`` (Bi-ACT, Lightning)
-> ``evaluation`` (rollouts, per-stage flags) -> ``report`` (Table II), with ``study`` (a study's
planned contrasts, power and archive) on top of the report. Beside them: ``tasks`` (the task seam
and Put-in-Drawer), ``run`` (the run loop), ``formats`` (files in and out) and ``util``. Only the apps (``python -m dabi_exp.<app>``) sit at this level.
"""

import importlib
import importlib.abc
import importlib.util
import sys

__version__ = "0.1.0"

# Names that other code relies on, kept through the move into sub-packages: the recording format's
# API is ``dabi_exp.recording`` (docs/design.md §3), whose code is ``dabi_exp.formats.recording``.
# The alias is the same module object, imported only when something asks for it.
_ALIASES = {"dabi_exp.recording": "dabi_exp.formats.recording"}


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, real: str) -> None:
        self.real = real

    def create_module(self, spec):
        return importlib.import_module(self.real)

    def exec_module(self, module) -> None:  # the real module is executed by its own import
        pass


class _AliasFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        real = _ALIASES.get(name)
        return None if real is None else importlib.util.spec_from_loader(name, _AliasLoader(real))


if not any(isinstance(f, _AliasFinder) for f in sys.meta_path):
    sys.meta_path.insert(0, _AliasFinder())
