"""Scoring real trials (``dabi-evaluate checkpoint=PATH eval=real``): the sheet is validated row by
row, answers typed at the terminal are journaled as they come and a crashed session resumes, and
a scored 8 objects x 5 trials session -- made by the app with the sim as the robot and typed-in
outcomes -- becomes results.json, a sheet, and Table II through dabi-table."""

import functools
import json

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf, open_dict

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.evaluation.real_trials import (
    SheetError,
    parse_outcome,
    read_sheet,
    score_real_trials,
    trial_list,
)
from dabi_exp.tasks.seam import default_task
from dabi_exp.util.config_dir import CONF_DIR

STAGES = ("open", "pick", "move", "place", "close")


@functools.lru_cache(maxsize=1)
def _real_eval_composed():
    with initialize_config_dir(str(CONF_DIR), version_base=None):
        return OmegaConf.to_container(compose("config", overrides=["eval=real"]).eval, resolve=True)


def real_eval(**over):
    """conf/eval/real.yaml as composed, with ``over`` (dotted keys) on top."""
    e = OmegaConf.create(_real_eval_composed())
    with open_dict(e):
        for k, v in over.items():
            OmegaConf.update(e, k, v, force_add=True)
    return e


def write_csv(path, rows, header=("object", "trial", *STAGES)):
    path.write_text("\n".join(",".join(map(str, r)) for r in [header, *rows]) + "\n")
    return path


def passes(k):  # the first k stages passed
    return [1 if i < k else 0 for i in range(len(STAGES))]


@pytest.fixture
def two_objects():
    task = default_task()
    e = real_eval(objects=["foam_ball", "bottle_cap"], trials=2)
    return task, e, trial_list(e, task, seed=0)


def test_a_valid_sheet_gives_every_trial_in_list_order(tmp_path, two_objects):
    task, _, trials = two_objects
    sheet = write_csv(tmp_path / "s.csv", [("bottle_cap", 2, *passes(0)), ("foam_ball", 1, *passes(5)),
                                           ("foam_ball", 2, *passes(2)), ("bottle_cap", 1, *passes(3))])
    got = read_sheet(sheet, task, trials)
    assert [t.object_name for t in trials] == ["foam_ball", "foam_ball", "bottle_cap", "bottle_cap"]
    assert [sum(got[t.index]["stages"].values()) for t in trials] == [5, 2, 3, 0]
    assert got[3]["row"] == 2  # bottle_cap trial 2 is on line 2 of the file


@pytest.mark.parametrize("rows, message", [
    ([("foam_ball", 1, *passes(1)), ("teapot", 2, *passes(1))], r"row 3 \(teapot,2\): unknown object 'teapot'"),
    ([("foam_ball", 1, *passes(1)), ("foam_ball", "", *passes(1))], r"row 3 \(foam_ball,\): missing trial number"),
    ([("foam_ball", 3, *passes(1))], r"row 2 \(foam_ball,3\): trial 3 is not in the trial list"),
    ([("foam_ball", 1, 1, 0, 1, 0, 0)], r"row 2 \(foam_ball,1\): stage 'move' passes after 'pick' failed"),
    ([("foam_ball", 1, 1, 2, 0, 0, 0)], r"row 2 \(foam_ball,1\): column 'pick' must be 0 or 1, got '2'"),
    ([("foam_ball", 1, *passes(1)), ("foam_ball", 1, *passes(2))],
     r"row 3 \(foam_ball,1\): trial 1 of foam_ball again \(first on row 2\)"),
    ([("foam_ball", 1, 1, 1)], r"row 2: 4 cells, the header has 7"),
    ([("glue_jar", 1, *passes(1))], r"row 2 \(glue_jar,1\): object 'glue_jar' is not in this evaluation's list"),
    ([("foam_ball", 1, *passes(1)), ("foam_ball", 2, *passes(1)), ("bottle_cap", 1, *passes(1))],
     r"no row for trial\(s\) bottle_cap,2"),
])
def test_a_bad_sheet_names_the_row(tmp_path, two_objects, rows, message):
    task, _, trials = two_objects
    with pytest.raises(SheetError, match=message):
        read_sheet(write_csv(tmp_path / "s.csv", rows), task, trials)


def test_a_bad_header_names_the_column(tmp_path, two_objects):
    task, _, trials = two_objects
    with pytest.raises(SheetError, match=r"row 1 \(the header\): column 4 is 'grasp', expected 'pick'"):
        read_sheet(write_csv(tmp_path / "s.csv", [], header=("object", "trial", "open", "grasp")), task, trials)
    with pytest.raises(SheetError, match="empty"):
        read_sheet(write_csv(tmp_path / "e.csv", [], header=()), task, trials)


def test_typed_outcomes_are_counts_or_one_digit_per_stage():
    assert parse_outcome("3", STAGES) == dict(zip(STAGES, [True, True, True, False, False]))
    assert parse_outcome("1 1 0 0 0", STAGES) == dict(zip(STAGES, [True, True, False, False, False]))
    for bad, why in (("6", "the task has 5"), ("10100", "'move' passes after 'pick' failed"),
                     ("yes", "how many stages passed"), ("", "how many stages passed")):
        with pytest.raises(ValueError, match=why):
            parse_outcome(bad, STAGES)


def test_bad_real_keys_are_named(tmp_path, two_objects):
    from dabi_exp.evaluation.real_trials import check_real_cfg

    task = two_objects[0]
    for over, why in (({"robot": "ros"}, "eval.robot must be one of"),
                      ({"markers": ["A"]}, "eval.markers must have one entry per trial number"),
                      ({"markers": ["A", "A"]}, "eval.markers must name each trial's marker once"),
                      ({"markers_in_demo_range": [True, "no"]}, r"eval.markers_in_demo_range\[1\]"),
                      ({"sheet": str(tmp_path / "none.csv")}, "eval.sheet=.*no such file"),
                      ({"trials": 0}, "eval.trials must be an integer >= 1")):
        with pytest.raises(ValueError, match=why):
            check_real_cfg(real_eval(**{"objects": ["foam_ball", "bottle_cap"], "trials": 2, **over}), task)


# -- the app, with a checkpoint in a run dir ----------------------------------------------------
@pytest.fixture(scope="module")
def smoke_cfg():
    with initialize_config_dir(str(CONF_DIR), version_base=None):
        return compose("config", overrides=["experiment=table2_smoke"])


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, smoke_cfg):
    """A tiny trained checkpoint in a run dir whose config names the method, task and source."""
    from test_policy_training import make_cfg

    from dabi_exp.policy import train_policy
    from dabi_exp.policy.synthetic import SyntheticDataModule

    run = tmp_path_factory.mktemp("real_run")
    shape = (int(smoke_cfg.source.image.height), int(smoke_cfg.source.image.width))
    data = SyntheticDataModule(image_shape=shape, n_val=0)
    ds = data.train_dataset  # targets inside the sim's joint range, so the sim trials run their time
    ds.state, ds.actions = 0.01 * (ds.state - 5.0), 0.01 * (ds.actions - 5.0)
    data.stats = ds.normalization_stats()
    train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=2)), data, run)
    OmegaConf.save(OmegaConf.create({"method": "dabi", "seed": 0, "task": smoke_cfg.task,
                                     "source": smoke_cfg.source, "eval": smoke_cfg.eval}), run / "config_resolved.yaml")
    return run


def scripted(answers):
    """input() that answers in turn and records its prompts; EOFError when the answers run out."""
    prompts = []

    def ask(prompt):
        prompts.append(prompt)
        if not answers:
            raise EOFError
        return answers.pop(0)

    ask.prompts = prompts
    return ask


def test_a_terminal_session_is_journaled_and_resumes_after_a_crash(tmp_path, run_dir, two_objects):
    task, e, _ = two_objects
    out = tmp_path / "eval"
    ckpt = run_dir / "checkpoints" / "last.ckpt"
    first = scripted(["5", "nope", "2"])  # the second answer is refused and asked again; then the terminal closes
    lines = []
    with pytest.raises(ValueError, match=r"terminal closed before trial bottle_cap,1 was scored; 2 of 4"):
        score_real_trials(ckpt, None, e, out, "dabi", 0, task, input_fn=first, print_fn=lines.append)
    assert any("not recorded: type how many stages passed" in s for s in lines)
    assert sorted(p.name for p in (out / "trials").glob("0*.json")) == ["00000_foam_ball_t0.json",
                                                                        "00001_foam_ball_t1.json"]
    assert not (out / "results.json").exists()
    second = scripted(["11100", "0"])
    results = score_real_trials(ckpt, None, e, out, "dabi", 0, task, input_fn=second, print_fn=lines.append)
    assert len(second.prompts) == 2 and "bottle_cap, marker 1, trial 1" in second.prompts[0]  # only what was left
    got = [[sum(t["stages"].values()) for t in o["trials"]] for o in results["objects"]]
    assert got == [[5, 2], [3, 0]]
    assert not (out / "trials").exists()  # results.json holds every trial now
    # the session's sheet, fed back, gives the same results
    again = score_real_trials(ckpt, None, real_eval(objects=["foam_ball", "bottle_cap"], trials=2,
                                                    sheet=str(out / "scores.csv")), tmp_path / "again", "dabi", 0, task)
    strip = ("timing", "scored_from")
    assert [o["trials"][i]["stages"] for o in again["objects"] for i in range(2)] == \
        [o["trials"][i]["stages"] for o in results["objects"] for i in range(2)]
    assert {k: v for k, v in again.items() if k not in strip and k != "objects"} == \
        {k: v for k, v in results.items() if k not in strip and k != "objects"}


@pytest.mark.parametrize("robot", ["external", pytest.param("sim", marks=pytest.mark.slow)])
def test_eight_objects_by_five_trials_scored_at_the_terminal_give_table2(tmp_path, run_dir, monkeypatch, robot):
    """The scoring app, 8 x 5 typed-in outcomes -> eval/scores.csv; that sheet through ``eval=real
    eval.sheet`` -> results.json -> dabi-table -> table2.md with the typed numbers. ``sim`` (slow:
    40 trials and a server): each trial really runs with the sim as the robot through a policy
    server before its outcome is typed; ``external``: the rig would run them."""
    import builtins

    from dabi_exp import evaluate as evaluate_app
    from dabi_exp import table

    task = default_task()
    objects = list(task.objects)
    assert len(objects) == 8
    typed = [str((i * 7) % 6) for i in range(8 * 5)]  # 0 .. 5 stages, a different pattern per object
    ask = scripted(list(typed))
    monkeypatch.setattr(builtins, "input", ask)
    ckpt = run_dir / "checkpoints" / "last.ckpt"

    def app(*over):
        with initialize_config_dir(str(CONF_DIR), version_base=None):
            cfg = compose("evaluate", overrides=[f"checkpoint={ckpt}", "eval=real", "threads=1", *over])
        return evaluate_app.evaluate(cfg)

    session = tmp_path / "session"
    app(f"eval.robot={robot}", "eval.max_seconds=0.05", "eval.hil.start_timeout_s=3600", f"out_dir={session}",
        "eval.markers=[A,B,C,D,E]")
    assert len(ask.prompts) == 40 and "marker A, trial 1" in ask.prompts[0]
    scored = json.loads((session / "results.json").read_text())
    if robot == "sim":  # each trial ran on the sim, through the server, before it was scored
        assert "the sim's own flags" in ask.prompts[0]
        assert all(t["robot"]["steps"] == 5 for o in scored["objects"] for t in o["trials"])
        assert (session / "server.log").read_text().count("serving tcp://") == 1
        # and each was recorded, before it was scored, as a recording that loads (to replay or view)
        from dabi_exp.formats.recording import load_dataset

        recorded = load_dataset(session / "recordings")
        assert len(recorded) == 40 and all(len(ep.robot_t) == 5 for ep in recorded)
        assert [t["robot"]["recording"] for o in scored["objects"] for t in o["trials"]] == \
            [f"recordings/{ep.path.name}" for ep in recorded]
        assert recorded[0].meta["object"] == scored["objects"][0]["object"] and recorded[0].meta["trial"] == 1
    sheet = session / "scores.csv"
    assert sheet.read_text().splitlines()[0] == "object,trial,open,pick,move,place,close"
    assert len(sheet.read_text().splitlines()) == 41

    results = app(f"eval.sheet={sheet}", "eval.markers=[A,B,C,D,E]")  # into the run dir: <run>/eval/results.json
    assert json.loads((run_dir / "eval" / "results.json").read_text())["objects"] == results["objects"]
    assert results["method"] == "dabi" and results["source"] == "real" and "cpu_seconds" in results["timing"]
    assert [t["placement"]["marker"] for t in results["objects"][0]["trials"]] == ["A", "B", "C", "D", "E"]

    assert table.main([str(run_dir), "--out", str(tmp_path / "table")]) == 0
    md = (tmp_path / "table" / "table2.md").read_text()
    rows = list(__import__("csv").DictReader((tmp_path / "table" / "table2.csv").open()))
    assert len(rows) >= 8 and "dabi" in md
    for o, name in enumerate(objects):
        ks = [int(typed[o * 5 + t]) for t in range(5)]
        row = next(r for r in rows if r["object"] == name and r["method"] == "dabi")
        for s, stage in enumerate(STAGES):
            assert float(row[stage]) == pytest.approx(100.0 * sum(k > s for k in ks) / 5)
        assert int(float(row["trials"])) == 5
