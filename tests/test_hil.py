"""Hardware-in-the-loop (``eval.via_server=true``): a tiny checkpoint trained here, served by a
``dabi_exp.serve`` process, with the PyBullet sim as the robot behind the client. On the same
fixed trials it applies the commands of the in-process evaluation bit for bit (so the same
results.json), and a server killed mid-trial aborts that trial, keeps the finished ones in the
journal, and a rerun against a new server resumes to the same results."""

import json

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf, open_dict
from test_policy_training import make_cfg

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.deploy.server_process import ServerProcess
from dabi_exp.evaluation import evaluator
from dabi_exp.evaluation.hil import ServerLost
from dabi_exp.formats.results import without_wall_clock
from dabi_exp.policy import train_policy
from dabi_exp.policy.synthetic import SyntheticDataModule
from dabi_exp.util.config_dir import CONF_DIR


@pytest.fixture(scope="module")
def cfg():
    with initialize_config_dir(str(CONF_DIR), version_base=None):
        c = compose("config", overrides=["experiment=table2_smoke"])
    with open_dict(c):
        c.eval.objects = ["foam_ball", "bottle_cap"]
        c.eval.trials = 1
        c.eval.max_seconds = 0.3
    return c


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory, cfg):
    shape = (int(cfg.source.image.height), int(cfg.source.image.width))
    data = SyntheticDataModule(image_shape=shape, n_val=0)
    ds = data.train_dataset  # its targets scaled into the sim's joint range, so trials run their time
    ds.state, ds.actions = 0.01 * (ds.state - 5.0), 0.01 * (ds.actions - 5.0)
    data.stats = ds.normalization_stats()
    return train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=2)), data, tmp_path_factory.mktemp("run"))


@pytest.fixture
def applied(monkeypatch):
    """Every command the sim applied, per evaluation (the env records its own step() calls)."""
    log: list[np.ndarray] = []
    _record_steps(monkeypatch, log)
    return log


@pytest.fixture(scope="module")
def local(checkpoint, cfg, tmp_path_factory):
    """The in-process evaluation (envs=1) and every command its sim applied: what HIL must equal."""
    steps: list[np.ndarray] = []
    with pytest.MonkeyPatch.context() as mp:
        _record_steps(mp, steps)
        results = _evaluate(checkpoint, cfg, tmp_path_factory.mktemp("local"))
    return results, steps


def _record_steps(mp, log):
    make = evaluator.make_eval_env

    def recording_env(task, source_cfg, eval_cfg):
        env = make(task, source_cfg, eval_cfg)
        step = env.step

        def logged(action):
            log.append(np.array(action, dtype=np.float32, copy=True))
            return step(action)

        env.step = logged
        return env

    mp.setattr(evaluator, "make_eval_env", recording_env)


def _evaluate(checkpoint, cfg, out, **eval_over):
    e = OmegaConf.create(OmegaConf.to_container(cfg.eval, resolve=True))
    with open_dict(e):
        for k, v in eval_over.items():
            OmegaConf.update(e, k, v, force_add=True)
    return evaluator.evaluate_checkpoint(checkpoint, cfg.source, e, out, method="m", seed=0)


# per-trial diagnostics only the in-process rollout records: none. The miss log is the env's and
# the chunk disagreement the server session's (asked at each trial's end): both must match.
IN_PROCESS_ONLY = ()


def _trial(record):
    return {k: v for k, v in record.items() if k not in IN_PROCESS_ONLY}


def _comparable(results):
    out = without_wall_clock({k: v for k, v in results.items() if k != "via_server"})
    for obj in out.get("objects", []):
        obj["trials"] = [_trial(t) for t in obj["trials"]]
    return out


def test_hil_applies_the_in_process_commands_bit_for_bit(checkpoint, cfg, tmp_path, applied, local):
    local, local_steps = local
    hil = _evaluate(checkpoint, cfg, tmp_path / "hil", via_server=True)
    assert len(local_steps) == len(applied) > 10  # the trials really ran
    np.testing.assert_array_equal(np.stack(local_steps), np.stack(applied))
    assert _comparable(hil) == _comparable(local)
    assert all("miss_log" in t for o in hil["objects"] for t in o["trials"])  # where each served trial was lost
    assert all(t["chunks"] for o in hil["objects"] for t in o["trials"])  # and how much its chunks disagreed
    on_disk = json.loads((tmp_path / "hil" / "results.json").read_text())
    served = on_disk["via_server"]
    assert served["execution"] == {"temporal_ensemble": True, "ensemble_m": 0.01}
    assert served["server"]["calls"] == len(applied) and served["server"]["p99_ms"] > 0
    assert (tmp_path / "hil" / "server.log").read_text().count("serving tcp://127.0.0.1:") == 1


def test_a_client_that_reconnects_mid_trial_continues_it_bit_for_bit(checkpoint, cfg, tmp_path, monkeypatch,
                                                                     applied, local):
    from dabi_exp.deploy import robot_loop

    want, want_steps = local
    ticks_per_trial = len(want_steps) // 2
    tick = robot_loop.RobotLoop.tick
    count = {"n": 0, "reconnects": 0}

    def tick_after_reconnect(self, *a, **k):  # a new connection in the middle of each trial
        count["n"] += 1
        if count["n"] % ticks_per_trial == ticks_per_trial // 2:
            self.client.reconnect()
            count["reconnects"] += 1
        return tick(self, *a, **k)

    monkeypatch.setattr(robot_loop.RobotLoop, "tick", tick_after_reconnect)
    hil = _evaluate(checkpoint, cfg, tmp_path / "hil", via_server=True)
    assert count["reconnects"] == 2
    np.testing.assert_array_equal(np.stack(want_steps), np.stack(applied))
    assert _comparable(hil) == _comparable(want)
    assert hil["via_server"]["server"]["calls"] == len(want_steps)  # no period lost or served twice


def test_a_server_killed_mid_trial_aborts_it_and_a_rerun_resumes(checkpoint, cfg, tmp_path, monkeypatch,
                                                                  local):
    from dabi_exp.deploy import robot_loop

    want, want_steps = local
    ticks_per_trial = len(want_steps) // 2
    server = ServerProcess(checkpoint, tmp_path / "s1.log", ["threads=1"])
    endpoint = server.start()
    tick = robot_loop.RobotLoop.tick
    count = {"n": 0}

    def tick_then_kill(self, *a, **k):  # the server dies in the middle of the second trial
        count["n"] += 1
        if count["n"] == ticks_per_trial + ticks_per_trial // 2:
            server.kill()
        return tick(self, *a, **k)

    monkeypatch.setattr(robot_loop.RobotLoop, "tick", tick_then_kill)
    over = {"via_server": True, "server": endpoint, "hil.answer_timeout_s": 0.5, "hil.abort_periods": 4}
    try:
        with pytest.raises(ServerLost, match="stopped answering in trial bottle_cap"):
            _evaluate(checkpoint, cfg, tmp_path / "hil", **over)
    finally:
        server.stop()
    trials = tmp_path / "hil" / "trials"
    aborted = json.loads((trials / next(p.name for p in trials.iterdir() if p.name.startswith("aborted_"))).read_text())
    assert aborted["object"] == "bottle_cap" and aborted["aborted"] and aborted["outcome"]["reason"].startswith("aborted")
    # the robot held within the watchdog's two periods of the last answer
    loop = aborted["loop"]
    assert loop["hold_started"][0] - loop["last_answer_period"] <= 2
    assert not (tmp_path / "hil" / "results.json").exists()
    # the finished first trial is journaled as the uninterrupted evaluation has it
    kept = json.loads((trials / "00000_foam_ball_t0.json").read_text())["record"]
    assert _trial(without_wall_clock(kept)) == _trial(without_wall_clock(want["objects"][0]["trials"][0]))

    monkeypatch.setattr(robot_loop.RobotLoop, "tick", tick)
    with ServerProcess(checkpoint, tmp_path / "s2.log", ["threads=1"]) as second:
        over["server"] = second.endpoint
        resumed = _evaluate(checkpoint, cfg, tmp_path / "hil", **over)
    assert resumed["via_server"]["server"]["calls"] == ticks_per_trial  # only the aborted trial ran again
    assert _comparable(resumed) == _comparable(want)
    # results.json says a trial was aborted before the rerun (its outcome was never counted)
    assert [(a["object"], a["reason"][:7]) for a in resumed["via_server"]["aborted_trials"]] == \
        [("bottle_cap", "aborted")]


def test_a_server_with_other_execution_settings_is_refused(checkpoint, cfg, tmp_path):
    with ServerProcess(checkpoint, tmp_path / "s.log", ["threads=1", "eval.ensemble_m=0.1"]) as server, \
            pytest.raises(ValueError, match="start the server with the same settings"):
        _evaluate(checkpoint, cfg, tmp_path / "hil", via_server=True, server=server.endpoint)
