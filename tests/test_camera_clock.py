"""The camera model's clock faults beyond timestamp jitter: a moving exposure (capture jitter) and
a camera that really runs at another rate than its nominal one (drift). These are the faults that
move a frame off the slot index pairing assumes; what each pairing method does with them."""

import numpy as np
import pytest

from dabi_exp.augment import AugmentConfigError, Dabi, Downsample, Forward, Nearest
from dabi_exp.source.sim.camera_timing import CameraTiming, LiveCamera

ROBOT_HZ, CAMERA_HZ = 1000.0, 100.0
N_TICKS = 15_001  # a 15 s demo


def timing(**kw) -> CameraTiming:
    return CameraTiming(robot_hz=ROBOT_HZ, camera_hz=CAMERA_HZ, **kw)


def test_without_the_new_faults_the_draws_are_those_of_before():
    # the exact path: every frame on its slot, stamps jittered, drops drawn from the same pairs
    base = timing(latency_s=0.03, jitter_s=0.002, drop_prob=0.1)
    same = timing(latency_s=0.03, jitter_s=0.002, drop_prob=0.1, capture_jitter_s=0.0, actual_hz=100.0)
    a, b = base.schedule(N_TICKS, 5, 1), same.schedule(N_TICKS, 5, 1)
    for x, y in ((a.t, b.t), (a.content_tick, b.content_tick), (a.frame_number, b.frame_number)):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(a.content_tick, np.maximum(a.frame_number * 10 - 30, 0))
    assert not same.drifts and base.frames_due(N_TICKS) == 1501


def test_capture_jitter_moves_what_a_frame_shows_and_its_stamp_with_it():
    t = timing(latency_s=0.03, jitter_s=0.001, capture_jitter_s=0.003)
    s = t.schedule(200_001, seed=2, camera_index=0)
    i = s.frame_number
    moved = (s.content_tick + 30 - 10 * i)[5:-5]  # ticks the exposure moved off its slot
    assert np.abs(moved).max() <= 3 and moved.std() == pytest.approx(3.0 / np.sqrt(3), rel=0.05)
    # the stamp follows the exposure: off the shown scene by the latency and the stamp jitter only
    lag = (s.t - (s.content_tick + 30) / ROBOT_HZ)[5:-5]
    assert np.abs(lag).max() <= 0.001 + 0.0005 + 1e-12
    assert np.all(np.diff(s.t) > 0) and np.all(np.diff(s.content_tick) >= 0)


def test_a_drifting_camera_takes_fewer_frames_and_slides_off_its_slots():
    t = timing(actual_hz=99.8)
    s = t.schedule(N_TICKS, seed=0, camera_index=0)
    assert t.frames_due(N_TICKS) == len(s.t) == 1498  # 15 s at 99.8 Hz: 3 frames fewer than at 100 Hz
    assert timing().frames_due(N_TICKS) == 1501
    np.testing.assert_array_equal(s.content_tick, np.rint(np.arange(1498) / 99.8 * ROBOT_HZ).astype(np.int64))
    assert s.t[-1] - 1497 / CAMERA_HZ == pytest.approx(1497 * (1 / 99.8 - 1 / 100))  # 30 ms late by the end
    assert t.meta(N_TICKS, {"overhead": s})["actual_hz"] == 99.8
    assert "actual_hz" not in timing().meta(N_TICKS, {"overhead": s})  # old demos keep their meta


def test_a_rollout_camera_hands_over_the_frames_a_recording_keeps():
    t = timing(latency_s=0.02, jitter_s=0.001, capture_jitter_s=0.002, actual_hz=100.24, drop_prob=0.1)
    n = 3001
    sched = t.schedule(n, seed=9, camera_index=1)
    ticks = []
    cam = LiveCamera(t, 9, 1, render=lambda: np.array([ticks[-1]]))
    got = {}
    for k in range(n):
        ticks.append(k)
        cam.tick(k)
        cam.arrived(k)
        got[cam.latest_t] = int(cam.latest[0])
    stamps = np.array(sorted(got))[1:]  # frame 0 is handed over at t = 0 in a rollout
    shown = np.array([got[s] for s in stamps])
    keep = np.isin(sched.t, stamps)
    assert keep.sum() >= len(sched.t) - 2  # the last frames' stamps may be clamped at the span's end
    np.testing.assert_array_equal(shown[np.isin(stamps, sched.t[keep])], sched.content_tick[keep])


def stream(t: CameraTiming, seed=1):
    s = t.schedule(N_TICKS, seed, 0)
    return np.arange(N_TICKS) / ROBOT_HZ, s


@pytest.mark.parametrize("method", [Downsample(), Forward(), Dabi()])
def test_index_methods_refuse_a_drifting_clock_and_point_to_timestamps(method):
    robot_t, s = stream(timing(actual_hz=99.8))
    with pytest.raises(AugmentConfigError, match="augment=nearest"):
        method.plans(robot_t, s.t)


def test_index_pairing_follows_the_count_where_timestamps_follow_the_scene():
    # a mild drift (0.02 %: 3 ms by the end of 15 s) and capture jitter stay inside the half
    # period the index methods check, so they run, and pair by count what has slid off
    robot_t, s = stream(timing(actual_hz=99.98, capture_jitter_s=0.002))
    shown_t = s.content_tick / ROBOT_HZ  # when the scene each frame shows happened (no latency here)
    by_count = Downsample().plans(robot_t, s.t)[0]
    by_stamp = Nearest(copies=1).plans(robot_t, s.t)[0]
    count_err = np.abs(robot_t[by_count] - shown_t)
    stamp_err = np.abs(robot_t[by_stamp] - shown_t)
    assert stamp_err.max() <= 0.0006  # the nearest sample to the stamp: within half a tick
    assert count_err.max() > 0.004 and np.mean(count_err) > 3 * np.mean(stamp_err)


@pytest.mark.parametrize("camera, key", [
    ({"capture_jitter_s": -0.001}, "capture_jitter_s"),
    ({"capture_jitter_s": 0.003, "jitter_s": 0.002}, "capture_jitter_s"),  # together half a period
    ({"actual_hz": 80}, "actual_hz"),
    ({"actual_hz": "fast"}, "actual_hz"),
])
def test_bad_clock_settings_name_the_key(camera, key):
    with pytest.raises(ValueError, match=f"source.camera.{key}"):
        CameraTiming.from_cfg(camera, ROBOT_HZ, CAMERA_HZ)


def test_a_demo_recorded_on_a_faulty_clock_is_a_valid_recording(tmp_path):
    pytest.importorskip("pybullet")
    from test_sim_common import sim_cfg

    from dabi_exp.formats.recording import load_episode, save_episode, write_dataset_info
    from dabi_exp.tasks.put_in_drawer.recorder import to_episode
    from dabi_exp.tasks.put_in_drawer.teleop import Teleop

    cfg = sim_cfg(**{"camera.capture_jitter_s": 0.002, "camera.actual_hz": 99.0})
    rig = Teleop(cfg)
    try:
        r = rig.run("foam_ball", 4, render=True, max_seconds=0.5)
    finally:
        rig.close()
    write_dataset_info(tmp_path, robot_hz=1000, cameras={"overhead": 100, "gripper": 100})
    ep = load_episode(save_episode(to_episode(r, 0, 0), tmp_path / "episode_0000"))  # the format's checks
    assert ep.meta["camera_timing"]["actual_hz"] == 99.0
    assert ep.meta["camera_timing"]["capture_jitter_s"] == 0.002
    for c in ("overhead", "gripper"):
        assert len(ep.cameras[c].t) == len(ep.cameras[c].frames) == 50  # 0.5 s at 99 Hz: 50 frames, not 51
        assert np.all(np.diff(ep.cameras[c].t) > 0)


def study_timing(name: str) -> CameraTiming:
    """The camera timing of a timing-study source config, composed as the app does."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).parent))
    from test_configs import make_cfg
    cfg = make_cfg([f"source={name}"])
    return CameraTiming.from_cfg(cfg.source.camera, cfg.source.robot_hz, cfg.source.camera_hz)


def index_slot_spread(schedule) -> int:
    """How far apart (robot ticks) the kept frames' scenes fall from the samples index pairing gives
    them, after one common offset (the first frames, whose scene the latency clamps to tick 0, left out)."""
    k = np.arange(len(schedule.content_tick))
    err = (schedule.content_tick - 10 * k)[5:]
    return int(err.max() - err.min())


def test_the_timing_studys_mild_clock_keeps_index_pairs_within_a_period_and_harsh_does_not():
    robot_t = np.arange(N_TICKS) / ROBOT_HZ
    mild, harsh = study_timing("sim_seeing_clock_mild"), study_timing("sim_seeing_clock_harsh")
    m, h = mild.schedule(N_TICKS, 3, 0), harsh.schedule(N_TICKS, 3, 0)
    assert index_slot_spread(m) <= 10  # drift 7.5 ms + 1 ms exposure: within one period
    assert len(m.t) == mild.frames_due(N_TICKS)  # no drops
    assert index_slot_spread(h) >= 25  # 2.5 periods of drift, and drops on top
    assert len(h.t) < harsh.frames_due(N_TICKS) or harsh.drop_prob > 0
    with pytest.raises(AugmentConfigError, match="window.off_slot=pair"):
        Dabi().plans(robot_t, h.t)  # refused by default ...
    paired = Dabi(off_slot="pair")
    assert len(paired.plans(robot_t, h.t)) == 10 and paired.off_slot_frames > 0  # ... paired when asked
    assert len(Nearest().plans(robot_t, h.t)) == 10  # timestamps: no question asked
