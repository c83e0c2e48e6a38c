"""A config's _target_ is resolved and type-checked before anything is called."""

import pytest
from omegaconf import OmegaConf

from dabi_exp.augment import Augmenter, Dabi
from dabi_exp.run.pipeline import build_augmenter
from dabi_exp.util.targets import TargetError, instantiate_checked, resolve_target

from test_configs import make_cfg


def test_builtins_open_is_refused_before_it_truncates_the_file(tmp_path):
    victim = tmp_path / "F"
    victim.write_text("precious")
    cfg = make_cfg(["augment._target_=builtins.open", f"+augment.file={victim}", "+augment.mode=w"])
    with pytest.raises(TargetError, match=r"augment._target_='builtins.open' is a builtin_function_or_method"):
        build_augmenter(cfg.augment)
    assert victim.read_text() == "precious"


@pytest.mark.parametrize("target,match", [
    ("os.system", "not a subclass of dabi_exp.augment.base.Augmenter"),
    ("collections.OrderedDict", "is a class collections.OrderedDict, not a subclass"),
    ("no_such_module.Thing", "cannot import it"),
    ("dabi_exp.augment.NoSuchClass", "cannot import it"),
])
def test_wrong_targets_name_the_key(target, match):
    with pytest.raises(TargetError, match=match):
        resolve_target({"_target_": target}, Augmenter, "augment")


def test_missing_target_is_named():
    with pytest.raises(TargetError, match="augment: the config has no _target_"):
        resolve_target({"ratio": 10}, Augmenter, "augment")


def test_nested_targets_must_be_classes(tmp_path):
    victim = tmp_path / "G"
    victim.write_text("keep")
    cfg = OmegaConf.create({"_target_": "dabi_exp.augment.Dabi",
                            "extra": {"_target_": "builtins.open", "file": str(victim), "mode": "w"}})
    with pytest.raises(TargetError, match=r"augment.extra._target_='builtins.open' .* not a class"):
        instantiate_checked(cfg, Augmenter, "augment")
    assert victim.read_text() == "keep"


def test_a_real_augmenter_builds_and_constructor_errors_keep_their_message():
    assert isinstance(instantiate_checked({"_target_": "dabi_exp.augment.Dabi", "copies": 5}, Augmenter, "augment"),
                      Dabi)
    with pytest.raises(ValueError, match=r"augment \(dabi_exp.augment.Dabi\): window.copies must be >= 1"):
        instantiate_checked({"_target_": "dabi_exp.augment.Dabi", "copies": 0}, Augmenter, "augment")
