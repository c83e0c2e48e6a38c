"""The blind replay stops for preemption and resumes per trial as a policy's evaluation does: a
SIGTERM during a trial lets that trial finish and be journaled, the replay then raises Preempted
(which the job process turns into exit status 75, "requeue"), and the rerun replays only the
missing trials, to a results.json equal to an uninterrupted one (wall-clock fields aside)."""

import json
import signal

import numpy as np
import pytest
from omegaconf import OmegaConf

from dabi_exp.evaluation import replay
from dabi_exp.formats.recording import CameraStream, Episode
from dabi_exp.formats.results import without_wall_clock
from dabi_exp.util import preemption

from test_evaluation_resume import EVAL, _task

RATIO, FRAMES = 10, 20


def _demo(peak: float, obj: str) -> Episode:
    """A leader whose first joint ramps to ``peak``: the toy env's 'reach' fires once it passes the
    trial's threshold (4.0 to 5.6), so demos and placements give different outcomes."""
    n = RATIO * FRAMES
    leader = np.zeros((n, 15), np.float32)
    leader[:, 0] = np.linspace(0.0, peak, n)
    frame_t = np.arange(FRAMES) / 100.0
    cams = {"overhead": CameraStream(frame_t, np.zeros((FRAMES, 4, 4, 3), np.uint8))}
    return Episode(np.arange(n) / 1000.0, leader, leader.copy(), cams, {"object": obj})


DEMOS = [_demo(6.0, "cube"), _demo(4.7, "cube")]


def _replay(out, demos=DEMOS):
    return replay.evaluate_replay(demos, OmegaConf.create({}), EVAL, out, method="replay", seed=0, task=_task())


@pytest.fixture
def preemption_handlers():
    previous = {sig: signal.getsignal(sig) for sig in preemption.SIGNALS}
    preemption.reset()
    preemption.install()
    yield
    preemption.reset()
    for sig, handler in previous.items():
        signal.signal(sig, handler)


def test_a_sigterm_stops_the_replay_after_the_running_trial_and_the_rerun_adds_only_the_rest(
        tmp_path, monkeypatch, preemption_handlers):
    want = _replay(tmp_path / "ref")
    reached = [t["stages"]["reach"] for o in want["objects"] for t in o["trials"]]
    assert any(reached) and not all(reached)  # the toy outcomes differ per trial: a mix-up would show
    assert not (tmp_path / "ref" / "trials").exists()

    real, calls = replay.run_trial, []

    def signalled_in_the_fourth(*args, **kwargs):
        calls.append(args[3])  # the object
        if len(calls) == 4:
            signal.raise_signal(signal.SIGTERM)  # as the launcher forwards it, mid-trial
        return real(*args, **kwargs)

    monkeypatch.setattr(replay, "run_trial", signalled_in_the_fourth)
    out = tmp_path / "eval"
    with pytest.raises(preemption.Preempted, match=r"SIGTERM: 4 of 6 trials are journaled .*status 75"):
        _replay(out)
    journaled = sorted(p.name for p in (out / "trials").glob("0*.json"))
    assert journaled == ["00000_cube_t0.json", "00001_cube_t1.json", "00002_cube_t2.json",
                         "00003_sphere_t0.json"]  # the running trial finished and was kept
    assert not (out / "results.json").exists()

    preemption.reset()
    calls.clear()
    got = _replay(out)
    assert calls == ["sphere", "sphere"]  # only the two missing trials were replayed
    assert without_wall_clock(got) == without_wall_clock(want)
    assert without_wall_clock(json.loads((out / "results.json").read_text())) == \
        without_wall_clock(json.loads((tmp_path / "ref" / "results.json").read_text()))
    assert not (out / "trials").exists()


def test_a_journal_of_other_demos_is_discarded(tmp_path, monkeypatch, preemption_handlers, caplog):
    changed = [_demo(6.0, "cube"), _demo(4.7, "cube")]
    changed[1].leader[-1, 0] += 0.5  # one sample of one demo
    assert replay.demos_digest(changed) != replay.demos_digest(DEMOS)

    real, calls = replay.run_trial, []

    def signalled_in_the_second(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            signal.raise_signal(signal.SIGTERM)
        return real(*args, **kwargs)

    monkeypatch.setattr(replay, "run_trial", signalled_in_the_second)
    out = tmp_path / "eval"
    with pytest.raises(preemption.Preempted):
        _replay(out)
    preemption.reset()

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(replay, "run_trial", counted)
    calls.clear()
    with caplog.at_level("WARNING"):
        _replay(out, changed)
    assert "2 finished trial(s) of another evaluation" in caplog.text
    assert len(calls) == 6  # every trial replayed again, with the new demos
