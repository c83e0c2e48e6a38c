"""A served trial as a recording (dabi_exp.deploy.trial_recording): the robot loop hands every
period's observation and applied command to its recorder, and the trial saved from it loads with
load_dataset: the follower is what was sent, the leader what the robot applied (holds included),
each camera every distinct frame once."""

import numpy as np
import pytest
from test_deploy_client import PERIOD, ServerThread, state
from test_deploy_server import SPEC, frames

from dabi_exp.deploy.client import PolicyClient
from dabi_exp.deploy.robot_loop import LoopSettings, RobotLoop
from dabi_exp.deploy.trial_recording import TrialRecorder
from dabi_exp.formats.recording import load_dataset


@pytest.fixture
def served():
    s = ServerThread()
    yield s
    s.stop()


def test_a_served_trial_saves_as_a_recording_that_loads(served, tmp_path):
    with PolicyClient(served.endpoint, timeout_s=5.0) as client:
        spec, _ = client.hello()
        loop = RobotLoop(client, spec, LoopSettings(answer_timeout_s=5.0))
        loop.recorder = TrialRecorder(spec.camera_names, spec.camera_hz)
        loop.start()
        applied = []
        for k in range(6):
            t = k * PERIOD
            cams = frames(t, value=10 * k)
            if k == 3:  # the gripper camera sent no newer frame this period: its old one again
                cams["gripper"] = (2 * PERIOD, np.full((8, 12, 3), 20, np.uint8))
            if k == 4:  # a NaN state: the server refuses it and the robot holds
                applied.append(loop.tick(t, np.full(15, np.nan, np.float32), cams))
                continue
            applied.append(loop.tick(t, state(k), cams))
        assert [d.kind for d in applied] == ["command"] * 4 + ["hold", "command"]
        path = loop.recorder.save(tmp_path / "recordings", "episode_0000",
                                  {"object": "foam_ball", "trained": True, "trial": 1}, "put_in_drawer")
    (ep,) = load_dataset(tmp_path / "recordings")
    assert ep.path == path and ep.meta["object"] == "foam_ball" and ep.meta["source"] == "served_trial"
    # the NaN period has no row (the format holds finite numbers), and says so
    assert ep.meta["applied"] == {"command": 5} and ep.meta["periods"] == 5 and ep.meta["unrecorded_periods"] == 1
    np.testing.assert_allclose(ep.robot_t, np.array([0, 1, 2, 3, 5]) * PERIOD)
    np.testing.assert_array_equal(ep.leader, np.stack([d.command for i, d in enumerate(applied) if i != 4]))
    np.testing.assert_array_equal(ep.follower, np.stack([state(k) for k in (0, 1, 2, 3, 5)]))
    assert len(ep.cameras["overhead"].t) == len(ep.cameras["gripper"].t) == 5  # a frame per period
    assert ep.cameras["overhead"].frames[4].max() == 50
    assert ep.cameras["gripper"].frames[3].max() == 20  # the repeat, as the policy was given it
    # stamped by the period it was sent in; the camera's own stamps kept beside (the repeat twice)
    np.testing.assert_allclose(ep.cameras["gripper"].t, np.array([0, 1, 2, 3, 5]) * PERIOD)
    np.testing.assert_allclose(ep.meta["capture_t"]["gripper"], np.array([0, 1, 2, 2, 5]) * PERIOD, atol=1e-6)
    assert len(loop.recorder) == 5


def test_a_recording_folder_keeps_one_rate_and_needs_two_periods(tmp_path):
    rec = TrialRecorder(SPEC.camera_names, 100.0)
    rec.add(0.0, state(0), frames(0.0), state(0), "command")
    with pytest.raises(ValueError, match="at least 2 periods"):
        rec.save(tmp_path, "episode_0000", {"object": "x"}, "put_in_drawer")
    rec.add(0.0, state(1), frames(0.0), state(1), "command")  # a repeated stamp adds no row
    assert len(rec) == 1
    rec.add(0.01, state(1), frames(0.01), state(1), "command")
    rec.save(tmp_path, "episode_0000", {"object": "x"}, "put_in_drawer")
    other = TrialRecorder(SPEC.camera_names, 50.0)
    other.add(0.0, state(0), frames(0.0), state(0), "command")
    other.add(0.02, state(0), frames(0.02), state(0), "command")
    with pytest.raises(ValueError, match="recorded at 100.0 Hz"):
        other.save(tmp_path, "episode_0001", {"object": "x"}, "put_in_drawer")
