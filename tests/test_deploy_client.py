"""The robot side over a real socket (a server thread on 127.0.0.1): requests and replies, the
watchdog (hold within 2 periods of silence), the limits, a reconnect mid-trial, and fuzzed bytes
that never stop the server."""

import dataclasses
import threading
import time

import numpy as np
import pytest
from test_deploy_server import SPEC, FakePolicy, frames

from dabi_exp.deploy.client import NoAnswer, PolicyClient, ServerError
from dabi_exp.deploy.execution import ExecutionSettings
from dabi_exp.deploy.limits import CommandLimits
from dabi_exp.deploy.robot_loop import LoopSettings, RobotLoop
from dabi_exp.deploy.server import PolicyServer, ServeSettings

PERIOD = 1.0 / SPEC.camera_hz


class ServerThread:
    def __init__(self, port=0, policy=None):
        self.server = PolicyServer(policy or FakePolicy(), SPEC, ExecutionSettings(True, 0.01),
                                   ServeSettings(port=port))
        self.server.bind()
        self.endpoint = self.server.endpoint
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self.server.serve, args=(self._stop.is_set,), daemon=True)
        self.thread.start()

    def stop(self):
        self._stop.set()
        self.thread.join(timeout=10)
        assert not self.thread.is_alive()


@pytest.fixture
def served():
    s = ServerThread()
    yield s
    s.stop()


def state(k):
    return np.full(15, 0.01 * k, np.float32)


def test_a_robot_loop_gets_one_command_per_period(served):
    with PolicyClient(served.endpoint, timeout_s=5.0) as client:
        spec, execution = client.hello()
        assert spec == SPEC and execution["temporal_ensemble"] is True
        loop = RobotLoop(client, spec, LoopSettings(answer_timeout_s=5.0))
        loop.start()
        for k in range(5):
            d = loop.tick(k * PERIOD, state(k), frames(k * PERIOD))
            assert d.kind == "command" and d.command.shape == (15,) and d.server_ms is not None
        assert loop.log.commands == 5 and loop.log.hold_periods == 0


def test_a_refused_observation_is_a_named_error_and_the_robot_holds(served):
    with PolicyClient(served.endpoint, timeout_s=5.0) as client:
        loop = RobotLoop(client, SPEC, LoopSettings(answer_timeout_s=5.0))
        loop.start()
        good = loop.tick(0.0, state(0), frames(0.0))
        bad = loop.tick(PERIOD, state(1), frames(PERIOD, cams=("overhead", "wrist")))
        assert bad.kind == "hold" and "unknown_camera" in bad.reason
        # the hold: the last accepted command's angles and torques, zero velocity
        np.testing.assert_array_equal(bad.command[:5], good.command[:5])
        np.testing.assert_array_equal(bad.command[5:10], 0)
        np.testing.assert_array_equal(bad.command[10:], good.command[10:])
        assert loop.tick(2 * PERIOD, state(2), frames(2 * PERIOD)).kind == "command"  # the server kept serving
        with pytest.raises(ServerError, match="wrong_rate"):
            client.reset("other", 500.0, 100.0)


def test_limits_refuse_a_command_and_the_robot_holds(served):
    limits = CommandLimits.from_cfg({"angle_upper": 0.05, "max_torque": 10.0})
    with PolicyClient(served.endpoint, timeout_s=5.0) as client:
        loop = RobotLoop(client, SPEC, LoopSettings(answer_timeout_s=5.0), limits)
        loop.start()
        assert loop.tick(0.0, state(0), frames(0.0, value=0)).kind == "command"
        d = loop.tick(PERIOD, state(1), frames(PERIOD, value=255))  # the fake policy adds the images' mean
        assert d.kind == "hold" and "limits: command.angle[0]" in d.reason and "above its upper limit" in d.reason
        assert loop.log.refused_by_limits == 1


def test_limits_name_their_channel_and_check_the_rate():
    lim = CommandLimits.from_cfg({"max_angle_step": [0.1] * 5, "max_velocity": 2.0})
    ok = np.zeros(15, np.float32)
    assert lim.violation(ok, None) is None
    jump = ok.copy()
    jump[2] = 0.3
    assert "command.angle[2] moves 0.3" in lim.violation(jump, ok)
    fast = ok.copy()
    fast[6] = -3.0
    assert "command.velocity[1]" in lim.violation(fast, ok)
    assert "not finite" in lim.violation(np.full(15, np.nan), ok)
    with pytest.raises(ValueError, match="unknown key"):
        CommandLimits.from_cfg({"max_speed": 1})
    with pytest.raises(ValueError, match="list of 5"):
        CommandLimits.from_cfg({"angle_lower": [0, 1]})


def test_the_watchdog_holds_within_two_periods_of_silence():
    served = ServerThread()
    client = PolicyClient(served.endpoint, timeout_s=PERIOD)
    try:
        # the first answer (warm-up) may take long on a loaded machine: wait for it generously,
        # then wait one period for each answer, as a real rig does
        loop = RobotLoop(client, SPEC, LoopSettings(answer_timeout_s=5.0, watchdog_periods=2, abort_periods=6))
        loop.start(timeout_s=5.0)
        k = 0
        while loop.tick(k * PERIOD, state(k), frames(k * PERIOD)).kind != "command":
            k += 1
            assert k < 500
        loop.settings = dataclasses.replace(loop.settings, answer_timeout_s=PERIOD)
        served.stop()  # the server dies
        t0 = time.monotonic()
        kinds = []
        for _ in range(7):
            k += 1
            kinds.append(loop.tick(k * PERIOD, state(k), frames(k * PERIOD)).kind)
            if kinds[-1] == "hold" and len(kinds) == 2:
                held_after = time.monotonic() - t0
        # period 1 without an answer keeps the last command, period 2 holds, period 6 aborts
        assert kinds == ["keep", "hold", "hold", "hold", "hold", "abort", "abort"], kinds
        assert held_after < 2 * PERIOD + 0.25  # two answer timeouts of one period each (+ scheduling slack)
        assert loop.aborted and loop.log.unanswered == 6
    finally:
        client.close()


def test_a_client_that_reconnects_mid_trial_continues_it(served):
    with PolicyClient(served.endpoint, timeout_s=5.0) as client:
        loop = RobotLoop(client, SPEC, LoopSettings(answer_timeout_s=5.0), session="trial-1")
        loop.start()
        got = [loop.tick(k * PERIOD, state(k), frames(k * PERIOD)).command.copy() for k in range(3)]
        client.reconnect()  # a new connection (a new ZeroMQ identity), the same session name
        got += [loop.tick(k * PERIOD, state(k), frames(k * PERIOD)).command.copy() for k in range(3, 6)]
    with PolicyClient(served.endpoint, timeout_s=5.0) as client:  # the same trial without the reconnect
        loop = RobotLoop(client, SPEC, LoopSettings(answer_timeout_s=5.0), session="trial-2")
        loop.start()
        want = [loop.tick(k * PERIOD, state(k), frames(k * PERIOD)).command.copy() for k in range(6)]
    np.testing.assert_array_equal(np.stack(got), np.stack(want))


def test_a_server_that_comes_back_is_found_again():
    first = ServerThread()
    port = int(first.endpoint.rsplit(":", 1)[1])
    client = PolicyClient(first.endpoint, timeout_s=0.05)
    try:
        client.hello(timeout_s=5.0)
        first.stop()
        with pytest.raises(NoAnswer):
            client.hello()
        second = ServerThread(port=port)
        try:
            client.hello(timeout_s=5.0)  # ZeroMQ reconnects by itself; a stale reply is never taken
        finally:
            second.stop()
    finally:
        client.close()


def test_fuzzed_messages_all_get_an_error_reply_and_the_server_lives(served):
    from dabi_exp.deploy.fuzz import fuzz_server

    report = fuzz_server(served.endpoint, n=300, seed=0, timeout_s=5.0)
    assert report["sent"] == 300 and report["error_replies"] == 300, report
    assert report["server_alive"]
