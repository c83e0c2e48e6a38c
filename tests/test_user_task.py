"""A user's task from their own package and config dir, like a user's augmenter: one env class and
one YAML file, nothing changed in dabi_exp. The pipeline trains on real-format recordings
(source=real) and evaluates in the task's env; results.json and the tables carry the task's own
stages and objects."""

import csv
import json
import sys
import textwrap

import pytest

TOY_ENV = '''
import numpy as np
from types import SimpleNamespace
from dabi_exp.tasks.seam import TaskEnv

class ReachEnv(TaskEnv):
    """The follower's first joint must pass 'reach_at' rad ('reach'), then stay there 3 steps ('hold')."""
    camera_names = ("overhead", "gripper")
    camera_hz = 100.0
    joint_limits = (np.full(5, -3.0), np.full(5, 3.0))

    def __init__(self, source_cfg=None, reach_at=-10.0, image_shape=(48, 64)):
        self.reach_at, self.shape, self.closed = float(reach_at), tuple(image_shape), False

    def _obs(self):
        img = np.full(self.shape + (3,), 100, np.uint8)
        return SimpleNamespace(images={c: img for c in self.camera_names},
                               state=self.state.astype(np.float32), t=0.01 * self.k)

    def reset(self, object_name, seed):
        self.state, self.k, self.held = np.zeros(15), 0, 0
        self.flags = {"reach": False, "hold": False}
        return self._obs()

    def step(self, action):
        self.k += 1
        self.state = np.asarray(action, dtype=float)
        if self.state[0] > self.reach_at:
            self.flags["reach"] = True
            self.held += 1
        self.flags["hold"] = self.flags["hold"] or self.held >= 3
        return self._obs(), dict(self.flags)

    def close(self):
        self.closed = True
'''

TOY_TASK = '''
name: reach
stages: [reach, hold]
objects:
  cube: {trained: true, label: Cube}
  sphere: {trained: false}
paper_table: null
env:
  _target_: toy_tasks.ReachEnv
  reach_at: -10.0
'''


@pytest.fixture
def user_task(tmp_path, monkeypatch):
    pkg = tmp_path / "userpkg"
    pkg.mkdir()
    (pkg / "toy_tasks.py").write_text(textwrap.dedent(TOY_ENV))
    monkeypatch.syspath_prepend(str(pkg))
    conf = tmp_path / "user_conf"
    (conf / "task").mkdir(parents=True)
    (conf / "task" / "reach.yaml").write_text(TOY_TASK)
    yield conf
    sys.modules.pop("toy_tasks", None)


def compose(conf, overrides):
    from dabi_exp.util.config_dir import compose_config

    return compose_config(overrides=[f"hydra.searchpath=[file://{conf}]", *overrides])


def test_user_task_trains_on_real_recordings_and_evaluates_in_its_env(tmp_path, user_task):
    from dabi_exp.run.pipeline import run_pipeline
    from dabi_exp.source.synthetic import write_synthetic_dataset

    rec = write_synthetic_dataset(tmp_path / "rec", n_episodes=2, duration=1.0, image_shape=(48, 64))
    cfg = compose(user_task, [
        "task=reach", "source=real", f"source.root={rec}", f"cache_dir={tmp_path / 'cache'}",
        "experiment=table2_smoke", "augment=dabi", "method=dabi", "trainer.max_steps=2", "trainer.val_check_interval=2",
        "eval.objects=null", "eval.trials=2", "eval.max_seconds=0.1", "threads=1",
    ])
    run = tmp_path / "run"
    results = run_pipeline(cfg, run)

    saved = json.loads((run / "eval" / "results.json").read_text())
    assert saved == results
    assert saved["task"] == "reach" and saved["stages"] == ["reach", "hold"]
    assert [o["object"] for o in saved["objects"]] == ["cube", "sphere"]  # the task's objects
    assert [o["trained"] for o in saved["objects"]] == [True, False]
    for obj in saved["objects"]:
        assert len(obj["trials"]) == 2
        for trial in obj["trials"]:
            assert set(trial["stages"]) == {"reach", "hold"}
            assert trial["stages"] == {"reach": True, "hold": True}  # every reference passes -10 rad
            assert trial["steps"] == 3 and trial["reason"] == "completed"  # held 3 steps: the last stage
    with open(run / "table2.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["method", "object", "trained", "reach", "hold", "total", "trials"]
    assert [(r["object"], r["reach"], r["total"]) for r in rows] == [("cube", "100", "100"),
                                                                  ("sphere", "100", "100")]
    md = (run / "table2.md").read_text()
    assert "Cube" in md and "Sphere" in md and "Hold" in md and "Close" not in md


def test_unknown_eval_object_names_the_task(user_task):
    from dabi_exp.run.pipeline import check_config

    cfg = compose(user_task, ["task=reach", "eval.objects=[cube,foam_ball]"])
    with pytest.raises(ValueError, match=r"eval\.objects: unknown object\(s\) \['foam_ball'\] for task 'reach'"):
        check_config(cfg)


def test_env_target_must_be_a_task_env(user_task):
    from dabi_exp.run.pipeline import check_config

    cfg = compose(user_task, ["task=reach", "task.env._target_=collections.OrderedDict"])
    with pytest.raises(ValueError, match=r"task\.env\._target_.*not a subclass of dabi_exp\.tasks\.seam\.TaskEnv"):
        check_config(cfg)


@pytest.mark.parametrize("override,match", [
    ("task.stages=[]", r"task\.stages must be a non-empty list"),
    ("task.stages=[reach,reach]", r"task\.stages has duplicates"),
    ("task.objects.cube.trained=maybe", r"task\.objects\.cube\.trained must be true or false"),
])
def test_bad_task_config_names_the_key(user_task, override, match):
    from dabi_exp.run.pipeline import check_config

    with pytest.raises(ValueError, match=match):
        check_config(compose(user_task, ["task=reach", override]))


def test_put_in_drawer_task_agrees_with_the_sim_objects():
    from dabi_exp.util.config_dir import compose_config
    from dabi_exp.tasks.put_in_drawer.objects import STAGES, TABLE_I
    from dabi_exp.tasks.seam import Task

    task = Task.from_cfg(compose_config().task)
    assert task.name == "put_in_drawer" and task.stages == STAGES
    assert [(o.name, o.trained, o.label) for o in task.objects.values()] == \
        [(s.name, s.trained, s.label) for s in TABLE_I]


def test_reports_take_stages_and_objects_from_the_results(tmp_path):
    from dabi_exp.report.aggregate import collect
    from dabi_exp.report.render import format_csv
    from dabi_exp.formats.results import write_results

    def trial(reach, hold):
        return {"seed": 1, "stages": {"reach": reach, "hold": hold}}

    toy = {"method": "dabi", "seed": 0, "task": "reach", "task_title": "Reach", "stages": ["reach", "hold"],
           "paper_table": None,
           "objects": [{"object": "sphere", "trained": False, "trials": [trial(True, False)]},
                       {"object": "cube", "trained": True, "label": "Cube", "trials": [trial(True, True),
                                                                                       trial(False, False)]}]}
    write_results(toy, tmp_path / "a" / "eval" / "results.json")
    with pytest.raises(ValueError, match=r"'objects\[0\]\.trials\[0\]\.stages' has unknown stage\(s\) \['close'\]"):
        write_results({**toy, "objects": [{"object": "cube", "trained": True,
                                           "trials": [{"seed": 1, "stages": {"reach": True, "close": True}}]}]},
                      tmp_path / "bad.json")
    pid = {"method": "dabi", "seed": 1, "objects": [{"object": "foam_ball", "trained": True, "trials": [
        {"seed": 1, "stages": {s: True for s in ("open", "pick", "move", "place", "close")}}]}]}
    write_results(pid, tmp_path / "b" / "eval" / "results.json")

    col = collect([tmp_path / "a", tmp_path / "b"])
    assert col.task == "reach" and col.stages == ("reach", "hold") and col.paper_table is None
    assert col.objects("dabi") == ["cube", "sphere"]  # trained first, then the results' order
    assert [c.label for c in col.rows()] == ["Cube", "sphere"]
    assert any("task 'put_in_drawer'" in p and "not tabled" in p for p in col.problems)
    assert format_csv(col).splitlines() == ["method,object,trained,reach,hold,total,trials",
                                            "dabi,cube,true,50,50,50,2", "dabi,sphere,false,100,0,0,1"]
    # a file without "stages" is Put-in-Drawer's, with the paper's numbers beside ours
    col = collect([tmp_path / "b"])
    assert col.stages == ("open", "pick", "move", "place", "close") and col.paper_table is not None
    assert col.rows()[0].label == "Foam ball" and col.rows()[0].paper() is not None
