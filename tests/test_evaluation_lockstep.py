"""Lock-step evaluation (eval.envs > 1) gives the results.json of sequential evaluation, trial for
trial, for a deterministic policy (one whose batched rows equal its single answers)."""

import json
from types import SimpleNamespace

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import open_dict

from dabi_exp.evaluation.evaluator import evaluate_policy
from dabi_exp.formats.results import without_wall_clock


def _conf_dir():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    return next(p for p in (root / "dabi_exp" / "conf", root / "conf") if (p / "config.yaml").is_file())


class DrivingPolicy:
    """Deterministic: pushes joint 0 and the gripper from the observed state, by an amount that
    depends on the images too (so every env's own renders must reach its own row)."""

    camera_names = ["overhead", "gripper"]
    chunk_size = 4

    def __init__(self, image_shape):
        self.image_shape = tuple(image_shape)
        self.config = SimpleNamespace(state_dim=15, action_dim=15)
        self.batch_sizes = []
        self.seen = []  # every observation asked about (images and state bytes)

    def __call__(self, images, state):
        state = np.asarray(state, dtype=np.float32)
        self.seen.append(hash((np.asarray(images).tobytes(), state.tobytes())))
        ref = state.copy()
        ref[5:] = 0.0
        ref[0] += 0.02 + 1e-4 * float(np.asarray(images, dtype=np.float32).mean()) / 255.0
        ref[4] -= 0.002
        return np.repeat(ref[None], self.chunk_size, axis=0)

    def predict_batch(self, images, states):
        self.batch_sizes.append(len(images))
        return np.stack([self(i, s) for i, s in zip(images, states)])


@pytest.fixture(scope="module")
def cfg():
    with initialize_config_dir(str(_conf_dir()), version_base=None):
        c = compose("config", overrides=["experiment=table2_smoke"])
    with open_dict(c):
        c.eval.objects = ["foam_ball", "bottle_cap"]
        c.eval.trials = 2
        c.eval.max_seconds = 0.25
        c.eval.stall_seconds = 0.15
    return c


def test_lockstep_equals_sequential(cfg, tmp_path):
    shape = (int(cfg.source.image.height), int(cfg.source.image.width))
    runs, seen = {}, {}
    for envs in (1, 3):  # 3 envs for 4 trials: slots are reused as trials end
        with open_dict(cfg):
            cfg.eval.envs = envs
        policy = DrivingPolicy(shape)
        evaluate_policy(policy, cfg.source, cfg.eval, tmp_path / f"envs{envs}", method="m", seed=0)
        seen[envs] = sorted(policy.seen[1:])  # [0]: the preflight call
        runs[envs] = json.loads((tmp_path / f"envs{envs}" / "results.json").read_text())
        if envs > 1:  # one call answers three trials, padded to 3 rows when fewer run
            assert set(policy.batch_sizes) == {3}
    assert runs[3]["timing"]["envs"] == 3 and runs[1]["timing"]["envs"] == 1
    assert without_wall_clock(runs[1]) == without_wall_clock(runs[3])
    # every env saw exactly the observations of the sequential run (no row mixed up between envs;
    # the padding rows repeat a running trial's observation)
    assert set(seen[1]) == set(seen[3]) and len(set(seen[1])) > len(seen[1]) // 2
    trials = [t for o in runs[1]["objects"] for t in o["trials"]]
    assert len(trials) == 4 and len({t["steps"] for t in trials} | {0}) >= 2  # the trials really ran


def test_bad_envs_names_the_key(cfg, tmp_path):
    with open_dict(cfg):
        cfg.eval.envs = 0
    with pytest.raises(ValueError, match="eval.envs"):
        evaluate_policy(DrivingPolicy((48, 64)), cfg.source, cfg.eval, tmp_path, method="m", seed=0)
