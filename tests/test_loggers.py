"""logger: [csv, tensorboard] -- TensorBoard event files beside the contract metrics.csv, same numbers."""

import csv
import importlib.util

import pytest
import torch

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.policy import train_policy
from dabi_exp.policy.loggers import build_loggers
from dabi_exp.policy.synthetic import SyntheticDataModule
from tests.test_policy_training import make_cfg


@pytest.fixture(autouse=True)
def _restore_torch_determinism():
    before = torch.are_deterministic_algorithms_enabled()
    yield
    torch.use_deterministic_algorithms(before)


def test_tensorboard_logs_the_same_losses_as_metrics_csv(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    cfg = make_cfg(max_steps=6)
    cfg.logger = ["csv", "tensorboard"]
    train_policy(TrainingPlan.from_cfg(cfg), SyntheticDataModule(), tmp_path)
    with (tmp_path / "metrics.csv").open() as fh:
        rows = [r for r in csv.DictReader(fh) if r.get("train/loss")]
    events = list((tmp_path / "tensorboard").glob("events.out.tfevents.*"))
    assert events, list(tmp_path.rglob("*"))
    acc = EventAccumulator(str(tmp_path / "tensorboard"))
    acc.Reload()
    assert {"train/loss", "val/loss"} <= set(acc.Tags()["scalars"])
    tb = {e.step: e.value for e in acc.Scalars("train/loss")}
    csv_losses = {int(float(r["step"])): float(r["train/loss"]) for r in rows}
    assert tb.keys() == csv_losses.keys() and len(tb) >= 5
    for step, value in csv_losses.items():
        assert tb[step] == pytest.approx(value, rel=1e-6)


def test_logger_spec_errors_name_the_entry(tmp_path):
    assert build_loggers(None, tmp_path) == [] and build_loggers(["csv"], tmp_path) == []
    with pytest.raises(ValueError, match=r"logger\[1\]: unknown logger 'tensorbored'"):
        build_loggers(["csv", "tensorbored"], tmp_path)
    with pytest.raises(ValueError, match=r"logger\[0\]: a mapping entry needs _target_"):
        build_loggers([{"name": "x"}], tmp_path)
    for name in ("wandb", "mlflow"):
        if importlib.util.find_spec(name) is None:
            with pytest.raises(ValueError, match=rf"pip install 'dabi-exp\[{name}\]'"):
                build_loggers([name], tmp_path)


def test_mapping_entry_is_instantiated_in_the_run_dir(tmp_path):
    (lg,) = build_loggers([{"_target_": "lightning.pytorch.loggers.TensorBoardLogger", "name": "tb2"}], tmp_path)
    assert lg.log_dir.startswith(str(tmp_path / "tb2"))


def test_logger_key_composes_and_is_checked_before_any_work():
    from hydra import compose, initialize_config_dir

    from dabi_exp.augment.by_name import conf_dir
    from dabi_exp.policy.loggers import check_logger_spec

    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        assert list(compose("config").logger) == ["csv"]
        cfg = compose("config", overrides=["logger=[csv,tensorboard]"])
    check_logger_spec(cfg.logger)
    with pytest.raises(ValueError, match=r"logger\[0\]: unknown logger 'tb'"):
        check_logger_spec(["tb"])
