"""The policy server's message handling (no socket): every bad input gets a named error reply and
leaves the session as it was; the commands equal the in-process rollout's executor bit for bit."""

import msgpack
import numpy as np
import pytest

from dabi_exp.deploy.execution import CommandStream, ExecutionSettings
from dabi_exp.deploy.protocol import PolicySpec, encode_array, observation_message, pack, unpack
from dabi_exp.deploy.server import PolicyServer, ServeSettings
from dabi_exp.policy.inference import TemporalEnsembler

SPEC = PolicySpec(("overhead", "gripper"), (8, 12), 4, 15, 15, 1000.0, 100.0)


class FakePolicy:
    """A deterministic chunk from the state and the images' mean (so frames matter)."""
    camera_names, image_shape, chunk_size = list(SPEC.camera_names), SPEC.image_shape, SPEC.chunk_size

    def __init__(self):
        self.calls = 0

    def __call__(self, images, state):
        self.calls += 1
        base = np.asarray(state, np.float32) + np.float32(images.mean() / 255.0)
        return np.stack([base + np.float32(0.01 * i) for i in range(self.chunk_size)]).astype(np.float32)


def make_server(**execution):
    ex = ExecutionSettings(**{"temporal_ensemble": True, "ensemble_m": 0.01, **execution})
    return PolicyServer(FakePolicy(), SPEC, ex, ServeSettings(port=0))


def frames(t, value=100, shape=(8, 12, 3), cams=SPEC.camera_names):
    return {c: (t, np.full(shape, value, np.uint8)) for c in cams}


def call(server, message):
    return unpack(server.handle(pack(message)))


def step(server, k, state=None, session="s", **over):
    t = 0.01 * k
    msg = {"type": "step", "session": session, "seq": k,
           **observation_message(t, np.full(15, 0.1 * k, np.float32) if state is None else state, frames(t))}
    msg.update(over)
    return call(server, msg)


def reset(server, session="s", robot_hz=1000.0, camera_hz=100.0):
    return call(server, {"type": "reset", "session": session, "robot_hz": robot_hz, "camera_hz": camera_hz})


def test_hello_names_what_the_robot_must_send():
    reply = call(make_server(), {"type": "hello", "id": 7})
    assert reply["ok"] and reply["id"] == 7
    assert reply["policy"]["camera_names"] == ["overhead", "gripper"] and reply["policy"]["image_shape"] == [8, 12]
    assert reply["execution"] == {"temporal_ensemble": True, "ensemble_m": 0.01}


@pytest.mark.parametrize("execution", [{"temporal_ensemble": True, "ensemble_m": 0.01},
                                       {"temporal_ensemble": True, "ensemble_m": -0.05},
                                       {"temporal_ensemble": False, "ensemble_m": 0.01}])
def test_commands_equal_the_rollouts_executor_bit_for_bit(execution):
    server = make_server(**execution)
    assert reset(server)["ok"]
    policy = FakePolicy()
    ref = TemporalEnsembler(SPEC.chunk_size, m=execution["ensemble_m"]) if execution["temporal_ensemble"] else None
    for k in range(12):
        reply = step(server, k)
        assert reply["ok"], reply
        t = 0.01 * k
        images = np.stack([f for _, f in frames(t).values()]).transpose(0, 3, 1, 2)
        chunk = policy(images, np.full(15, 0.1 * k, np.float32))
        want = ref.update(chunk) if ref is not None else chunk[0]
        got = np.frombuffer(reply["command"]["data"], np.float32)
        assert got.tobytes() == np.asarray(want, np.float32).tobytes()


BAD = [
    ("wrong_shape", "state.data.shape", lambda m: m["state"].update(data=encode_array(np.zeros(14, np.float32)))),
    ("wrong_dtype", "state.data.dtype", lambda m: m["state"].update(data=encode_array(np.zeros(15, np.float64)))),
    ("not_finite", "state.data[3]", lambda m: m["state"].update(
        data=encode_array(np.where(np.arange(15) == 3, np.nan, 0).astype(np.float32)))),
    ("not_finite", "state.t", lambda m: m["state"].update(t=float("inf"))),
    ("unknown_camera", "cameras.wrist", lambda m: m["cameras"].update(
        wrist={"t": m["state"]["t"], "data": encode_array(np.zeros((8, 12, 3), np.uint8))})),
    ("missing_camera", "cameras.gripper", lambda m: m["cameras"].pop("gripper")),
    ("wrong_shape", "cameras.overhead.data.shape", lambda m: m["cameras"]["overhead"].update(
        data=encode_array(np.zeros((8, 13, 3), np.uint8)))),
    ("stale_stamp", "cameras.overhead.t", lambda m: m["cameras"]["overhead"].update(t=m["state"]["t"] - 0.5)),
    ("future_stamp", "cameras.gripper.t", lambda m: m["cameras"]["gripper"].update(t=m["state"]["t"] + 0.5)),
    ("missing_field", "state", lambda m: m.pop("state")),
    ("bad_value", "state.t", lambda m: m["state"].update(t="now")),
    ("no_session", "session", lambda m: m.update(session="never-reset")),
]


@pytest.mark.parametrize("code,field,spoil", BAD, ids=[f"{c}:{f}" for c, f, _ in BAD])
def test_bad_input_gets_a_named_error_and_the_session_goes_on(code, field, spoil):
    server = make_server()
    reset(server)
    assert step(server, 0)["ok"]
    t = 0.01
    msg = {"type": "step", "session": "s", "seq": 1, "id": 5,
           **observation_message(t, np.zeros(15, np.float32), frames(t))}
    spoil(msg)
    reply = call(server, msg)
    assert not reply["ok"] and reply["type"] == "error", reply
    assert (reply["error"], reply["field"]) == (code, field), reply
    assert reply["id"] == 5
    # a refused step changed nothing: the next period is served as if it never came
    fresh = make_server()
    reset(fresh)
    step(fresh, 0)
    assert step(server, 1)["command"] == step(fresh, 1)["command"]


def test_wrong_rates_are_refused():
    server = make_server()
    reply = reset(server, camera_hz=30.0)
    assert (reply["error"], reply["field"]) == ("wrong_rate", "camera_hz")
    reset(server)
    assert step(server, 0)["ok"]
    reply = call(server, {"type": "step", "session": "s", **observation_message(0.003, np.zeros(15, np.float32),
                                                                                 frames(0.003))})
    assert (reply["error"], reply["field"]) == ("wrong_rate", "state.t")
    reply = call(server, {"type": "step", "session": "s", **observation_message(0.0, np.zeros(15, np.float32),
                                                                                 frames(0.0))})
    assert (reply["error"], reply["field"]) == ("stale_stamp", "state.t")


def test_a_gap_in_the_stream_restarts_the_ensembling():
    server = make_server()
    reset(server)
    for k in range(3):
        step(server, k)
    reply = step(server, 10)  # the robot held for 7 periods
    assert reply["ok"] and reply.get("gap")
    fresh = make_server()
    reset(fresh)
    fresh_reply = call(fresh, {"type": "step", "session": "s", **observation_message(
        0.1, np.full(15, 1.0, np.float32), frames(0.1))})
    assert reply["command"] == fresh_reply["command"]


@pytest.mark.parametrize("payload", [b"", b"\x00\x01garbage", pack([1, 2, 3]), pack({"type": "dance"}),
                                     pack({"no": "type"}), msgpack.packb({1: 2}), b"\xdb\xff\xff\xff\xff"])
def test_bytes_that_are_not_a_request_get_bad_message(payload):
    reply = unpack(make_server().handle(payload))
    assert not reply["ok"] and reply["error"] == "bad_message"


def test_a_policy_that_answers_nan_is_refused_and_the_next_step_served():
    server = make_server()
    reset(server)
    real = server.policy
    server.policy = lambda images, state: np.full((4, 15), np.nan, np.float32)
    reply = step(server, 0)
    assert (reply["error"], reply["field"]) == ("policy_output_not_finite", "command")
    server.policy = real
    assert step(server, 1)["ok"]


def test_an_exception_inside_the_policy_is_internal_and_the_server_goes_on():
    server = make_server()
    reset(server)
    server.policy = lambda images, state: 1 / 0
    assert step(server, 0)["error"] == "internal"
    assert call(server, {"type": "stats"})["errors"] == {"internal": 1}


def test_latency_is_reported_per_call():
    server = make_server()
    reset(server)
    reply = step(server, 0)
    # a loaded machine may miss the period: the flag must say so, whichever it was
    assert reply["server_ms"] >= 0 and reply["missed_period"] is (reply["server_ms"] > 10.0)
    stats = call(server, {"type": "stats"})
    assert stats["calls"] == 1 and stats["missed_periods"] == int(reply["missed_period"])
    assert stats["period_ms"] == 10.0 and stats["p50_ms"] == pytest.approx(reply["server_ms"], abs=1e-3)


def test_chunk_execution_asks_the_policy_every_k_periods():
    from dabi_exp.policy import inference

    if not hasattr(inference, "ChunkExecutor"):
        with pytest.raises(ValueError, match="execute_k"):
            CommandStream(ExecutionSettings(False, 0.01, execute_k=2), 4)
        return
    server = make_server(temporal_ensemble=False, execute_k=2)
    reset(server)
    for k in range(6):
        assert step(server, k)["ok"]
    assert server.policy.calls == 3


def test_execution_settings_validate_their_keys():
    from omegaconf import OmegaConf

    with pytest.raises(ValueError, match="ensemble_m"):
        ExecutionSettings.from_eval_cfg(OmegaConf.create({"temporal_ensemble": True, "ensemble_m": 3}))
    with pytest.raises(ValueError, match="execute_k"):
        ExecutionSettings.from_eval_cfg(OmegaConf.create({"temporal_ensemble": True, "ensemble_m": 0.0,
                                                          "execute_k": 2}))


def test_stats_of_a_session_report_its_chunk_disagreement_as_the_in_process_ensembler_does():
    from dabi_exp.policy.inference import TemporalEnsembler

    server = make_server()
    reset(server)
    reference = TemporalEnsembler(SPEC.chunk_size, m=0.01)
    for k in range(6):
        assert step(server, k)["ok"]
        images = np.stack([f for _, f in frames(0.01 * k).values()]).transpose(0, 3, 1, 2)
        reference.update(FakePolicy()(images, np.full(15, 0.1 * k, np.float32)))
    got = call(server, {"type": "stats", "session": "s"})
    assert got["ok"] and got["chunks"] == reference.stats() and got["chunks"]
    assert "chunks" not in call(server, {"type": "stats"})  # the server-wide counters alone, as before
    bad = call(server, {"type": "stats", "session": "nobody"})
    assert not bad["ok"] and bad["error"] == "no_session"
    first_action = make_server(temporal_ensemble=False)
    reset(first_action)
    step(first_action, 0)
    assert call(first_action, {"type": "stats", "session": "s"})["chunks"] is None
