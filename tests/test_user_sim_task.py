"""A user's simulated task from a folder outside the package: its own recorder, env, stages and
placements, reached through its task YAML (``env._target_``, ``sim.recorder``, ``sim.placements``).
It records, trains, evaluates (a policy and the blind replay) and tables with no change to any
file of ours: one Python file and two YAML files of the user's."""

import csv
import json
import sys
import textwrap

import pytest

TOY_SIM = '''
import numpy as np
from types import SimpleNamespace
from dabi_exp.formats.recording import CameraStream, Episode, save_episode, write_dataset_info
from dabi_exp.tasks import TaskEnv

def target_of(seed, scale=1.0):
    return float(0.2 + 0.1 * scale * np.random.default_rng(seed).uniform(-1, 1))

def placement(source_cfg, seed, scale):
    return {"target": round(target_of(seed, scale), 6)}

def record(source_cfg, out_dir, progress=True):
    """Demos that drive joint 0 up to a seeded target and hold it; the overhead image shows it."""
    h, w = int(source_cfg.image.height), int(source_cfg.image.width)
    robot_hz, camera_hz = float(source_cfg.robot_hz), float(source_cfg.camera_hz)
    write_dataset_info(out_dir, robot_hz=robot_hz, cameras={"overhead": camera_hz}, task="reach_sim")
    for i in range(int(source_cfg.demos)):
        goal = target_of(1000 + i)
        t = np.arange(int(robot_hz * 0.5) + 1) / robot_hz
        leader = np.zeros((len(t), 15), np.float32)
        leader[:, 0] = goal * np.minimum(1.0, t / 0.3)
        frame_t = np.arange(int(camera_hz * 0.5) + 1) / camera_hz
        frames = np.full((len(frame_t), h, w, 3), int(255 * goal), np.uint8)
        meta = {"object": "cube", "trained": True, "source": "sim", "target": goal}
        save_episode(Episode(t, leader, leader.copy(), {"overhead": CameraStream(frame_t, frames)}, meta),
                     out_dir / f"episode_{i:04d}")

class ReachSimEnv(TaskEnv):
    camera_names = ("overhead",)
    camera_hz = 100.0
    joint_limits = (np.full(5, -3.0), np.full(5, 3.0))

    def __init__(self, source_cfg=None):
        self.shape = (int(source_cfg.image.height), int(source_cfg.image.width))
        self.placement_range = 1.0

    def _obs(self):
        img = np.full(self.shape + (3,), int(255 * self.goal), np.uint8)
        return SimpleNamespace(images={"overhead": img}, state=self.state.astype(np.float32), t=0.01 * self.k)

    def reset(self, object_name, seed):
        self.goal = target_of(seed, self.placement_range)
        self.state, self.k = np.zeros(15), 0
        self.flags = {"move": False, "arrive": False}
        return self._obs()

    def step(self, action):
        self.k += 1
        self.state = np.asarray(action, dtype=float)
        self.flags["move"] = self.flags["move"] or self.state[0] > 0.01
        self.flags["arrive"] = self.flags["arrive"] or self.state[0] > -1.0  # any reference arrives
        return self._obs(), dict(self.flags)

    def close(self):
        pass
'''

TASK = '''
name: reach_sim
stages: [move, arrive]
objects:
  cube: {trained: true, label: Cube}
  ball: {trained: false, label: Ball}
paper_table: null
title: Reach (toy sim)
env: {_target_: toy_sim.ReachSimEnv}
sim:
  recorder: toy_sim.record
  placements: toy_sim.placement
'''

SOURCE = '''
kind: sim
robot_hz: 1000
camera_hz: 100
demos: 2
image: {height: 16, width: 16}
root: null
'''


@pytest.fixture
def user_sim(tmp_path, monkeypatch):
    pkg = tmp_path / "elsewhere"
    pkg.mkdir()
    (pkg / "toy_sim.py").write_text(textwrap.dedent(TOY_SIM))
    monkeypatch.syspath_prepend(str(pkg))
    conf = tmp_path / "my_conf"
    (conf / "task").mkdir(parents=True)
    (conf / "source").mkdir()
    (conf / "task" / "reach_sim.yaml").write_text(TASK)
    (conf / "source" / "reach_sim.yaml").write_text(SOURCE)
    yield conf
    sys.modules.pop("toy_sim", None)


def _cfg(conf, tmp_path, *overrides):
    from dabi_exp.util.config_dir import compose_config

    return compose_config(overrides=[
        f"hydra.searchpath=[file://{conf}]", "experiment=table2_smoke", "task=reach_sim", "source=reach_sim",
        f"cache_dir={tmp_path / 'cache'}", "trainer.max_steps=2", "trainer.val_check_interval=2",
        "eval.objects=null", "eval.trials=2", "eval.max_seconds=0.05", "threads=1", *overrides])


def test_a_user_sim_task_records_trains_evaluates_and_tables(tmp_path, user_sim):
    from dabi_exp.record import record
    from dabi_exp.report import run_table
    from dabi_exp.run.pipeline import run_pipeline

    summary = record(_cfg(user_sim, tmp_path, "augment=downsample"))  # the user's recorder, cached
    assert "objects: cube x2" in summary and "sources: sim x2" in summary
    runs = {}
    for method in ("downsample", "replay"):
        cfg = _cfg(user_sim, tmp_path, f"augment={method}", f"method={method}")
        runs[method] = run = tmp_path / method
        results = run_pipeline(cfg, run)
        assert results["task"] == "reach_sim" and results["stages"] == ["move", "arrive"]
        assert [o["object"] for o in results["objects"]] == ["cube", "ball"]
        for obj in results["objects"]:
            for trial in obj["trials"]:
                assert set(trial["stages"]) == {"move", "arrive"}
                assert 0.1 <= trial["placement"]["target"] <= 0.3  # the user's placements hook
    replayed = json.loads((runs["replay"] / "eval" / "results.json").read_text())
    assert all(t["stages"]["arrive"] for o in replayed["objects"] for t in o["trials"])
    assert {t["replayed_object"] for o in replayed["objects"] for t in o["trials"]} == {"cube"}
    recordings = [p for p in (tmp_path / "cache" / "recordings").glob("sim-*") if p.is_dir()]
    assert len(recordings) == 1  # recorded once by the user's recorder, reused by both jobs
    assert json.loads(json.dumps(__import__("yaml").safe_load(
        (next(recordings[0].glob("episode_0000")) / "meta.yaml").read_text())))["object"] == "cube"
    table = run_table(runs["downsample"])
    assert "Reach (toy sim)" in table and "Arrive" in table
    with open(runs["downsample"] / "table2.csv") as f:
        assert list(next(csv.DictReader(f))) == ["method", "object", "trained", "move", "arrive", "total", "trials"]


def test_a_task_without_a_simulator_refuses_source_sim(tmp_path, user_sim):
    from dabi_exp.source import prepare_recordings
    from dabi_exp.tasks import Task

    cfg = _cfg(user_sim, tmp_path, "augment=downsample", "task.sim=null")
    with pytest.raises(ValueError, match=r"task 'reach_sim' has no simulator"):
        prepare_recordings(cfg.source, tmp_path / "cache", progress=False, task=Task.from_cfg(cfg.task))


@pytest.mark.parametrize("sim,match", [
    ({"placements": "x.y"}, r"task\.sim must be null .* recorder"),
    ({"recorder": "toy_sim.record", "render": "x"}, r"task\.sim: unknown key\(s\) \['render'\]"),
    ({"recorder": 3}, r"task\.sim must be null"),
])
def test_bad_sim_hooks_name_the_key(sim, match):
    from dabi_exp.tasks import Task

    with pytest.raises(ValueError, match=match):
        Task.from_cfg({"name": "t", "stages": ["a"], "objects": {"o": {"trained": True}}, "sim": sim})


def test_a_hook_that_does_not_import_is_named(tmp_path):
    from dabi_exp.tasks import Task

    task = Task.from_cfg({"name": "t", "stages": ["a"], "objects": {"o": {"trained": True}},
                          "sim": {"recorder": "no_such_module.record"}})
    with pytest.raises(ValueError, match=r"task\.sim\.recorder='no_such_module\.record': cannot import it"):
        task.record_demos({}, tmp_path)


def test_a_task_config_from_before_the_hooks_gets_the_packaged_simulator():
    """An older run's config_resolved.yaml holds Put-in-Drawer without `sim:`; re-evaluating or
    probing it still finds the sim's hooks. An explicit `sim: null` means no simulator."""
    from dabi_exp.tasks import Task, load_task

    old = {"name": "put_in_drawer", "stages": ["open", "pick", "move", "place", "close"],
           "objects": {"foam_ball": {"trained": True}},
           "env": {"_target_": "dabi_exp.tasks.put_in_drawer.env.PutInDrawerEnv"}}
    assert Task.from_cfg(old).sim == load_task("put_in_drawer").sim is not None
    assert Task.from_cfg({**old, "sim": None}).sim is None
    assert Task.from_cfg({**old, "name": "mine"}).sim is None
