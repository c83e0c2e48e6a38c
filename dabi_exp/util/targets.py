"""Resolve a config's ``_target_`` to a class and check its type *before* anything is built.

Hydra's ``instantiate`` imports and calls whatever ``_target_`` names, so a config is code:
``augment._target_=builtins.open +augment.file=F +augment.mode=w`` would truncate ``F`` before any
later type check ran. Every object the apps build from a config goes through
:func:`instantiate_checked`, which first resolves the dotted path (an import, no call), requires a
class that subclasses the expected base, requires every nested ``_target_`` to be a class too, and
only then instantiates.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

TARGET = "_target_"


class TargetError(ValueError):
    """A ``_target_`` is missing, cannot be imported, or is not the kind of class expected."""


def _locate(path: str, key: str) -> Any:
    # hydra.utils.get_class logs its own error line before raising; _locate (what instantiate
    # itself uses) only imports, so the message below is the only one the user sees.
    from hydra._internal.utils import _locate as hydra_locate

    try:
        return hydra_locate(path)
    except Exception as e:  # ImportError, AttributeError, ... from the user's module
        raise TargetError(f"{key}={path!r}: cannot import it ({type(e).__name__}: {e})") from None


def _describe(obj: Any) -> str:
    kind = "class" if isinstance(obj, type) else type(obj).__name__
    return f"{kind} {getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', repr(obj))}"


def resolve_target(cfg: Mapping | DictConfig, base: type | tuple[type, ...], key: str) -> type:
    """The class ``cfg._target_`` names, checked to subclass ``base``; raises :class:`TargetError`
    naming ``key`` (e.g. ``augment``) otherwise. Nothing is called."""
    target = cfg.get(TARGET) if cfg is not None else None
    if not isinstance(target, str) or not target:
        raise TargetError(f"{key}: the config has no {TARGET} (it must name a class)")
    cls = _locate(target, f"{key}.{TARGET}")
    bases = base if isinstance(base, tuple) else (base,)
    names = " or ".join(f"{b.__module__}.{b.__qualname__}" for b in bases)
    if not isinstance(cls, type) or not issubclass(cls, bases):
        raise TargetError(f"{key}.{TARGET}={target!r} is a {_describe(cls)}, not a subclass of {names}; "
                          "nothing was built")
    _check_nested(cfg, key, top=True)
    return cls


def _check_nested(node: Any, key: str, top: bool = False) -> None:
    """Nested ``_target_``s (built recursively by instantiate) must name classes, not functions."""
    if isinstance(node, (DictConfig, Mapping)):
        items = node.items_ex(resolve=False) if isinstance(node, DictConfig) else node.items()
        for k, v in items:
            if k == TARGET and not top:
                if not isinstance(v, str):
                    raise TargetError(f"{key}.{TARGET} must be a dotted class path, got {v!r}")
                obj = _locate(v, f"{key}.{TARGET}")
                if not isinstance(obj, type):
                    raise TargetError(f"{key}.{TARGET}={v!r} is a {_describe(obj)}, not a class; "
                                      "nothing was built")
            elif k != TARGET:
                _check_nested(v, f"{key}.{k}")
    elif isinstance(node, (ListConfig, list, tuple)):
        for i, v in enumerate(node):
            _check_nested(v, f"{key}[{i}]")


def instantiate_checked(cfg: DictConfig | Mapping, base: type | tuple[type, ...], key: str, **kwargs: Any):
    """``hydra.utils.instantiate(cfg, **kwargs)`` after :func:`resolve_target` accepted it.

    A ``ValueError`` raised by the class's constructor (a bad parameter) is re-raised as a
    ``ValueError`` prefixed with ``key`` and the target, without Hydra's wrapping."""
    from hydra.errors import InstantiationException
    from hydra.utils import instantiate

    resolve_target(cfg, base, key)
    if not isinstance(cfg, DictConfig):
        cfg = OmegaConf.create(dict(cfg))
    try:
        return instantiate(cfg, **kwargs)
    except InstantiationException as e:
        cause = e.__cause__
        if isinstance(cause, ValueError):
            raise ValueError(f"{key} ({cfg[TARGET]}): {cause}") from None
        raise ValueError(f"{key}: could not build {cfg[TARGET]}: {cause or e}") from None
