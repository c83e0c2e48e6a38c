"""dabi-evaluate names what it evaluated: the run's method and training seed."""

from omegaconf import OmegaConf

from dabi_exp.evaluate import run_dir_of, training_seed


def test_results_name_the_runs_training_seed_not_the_apps_default(tmp_path):
    trained = OmegaConf.create({"seed": 3, "method": "downsample"})
    assert training_seed(trained, 0) == 3  # a seed-3 run evaluated without seed= is seed 3
    assert training_seed(None, 5) == 5  # a bare checkpoint: the seed= given
    assert training_seed(OmegaConf.create({"method": "x"}), 2) == 2


def test_a_checkpoint_in_a_run_dir_finds_its_run(tmp_path):
    ckpt = tmp_path / "run" / "checkpoints" / "last.ckpt"
    assert run_dir_of(ckpt) == tmp_path / "run"
    assert run_dir_of(tmp_path / "elsewhere" / "last.ckpt") is None
