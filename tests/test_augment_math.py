"""The offsets of every method, pinned exactly (docs/design.md §4), and their property invariants."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from dabi_exp.augment import AugmentConfigError, Dabi, Downsample, Forward, Nearest
from dabi_exp.augment.base import RATIO_SPAN, measured_ratio


def streams(ratio: int, frames: int = 20, start: int = 0):
    robot_t = np.arange(frames * ratio + 1) / (100.0 * ratio)
    frame_t = (start + ratio * np.arange(frames)) / (100.0 * ratio)
    return robot_t, frame_t


def offsets(aug, ratio):
    """Offsets relative to the aligned sample, read off an interior frame of each plan."""
    robot_t, frame_t = streams(ratio)
    i = 10
    return [int(p[i] - i * ratio) for p in aug.plans(robot_t, frame_t)]


@pytest.mark.parametrize("ratio", [10, 4, 5])
def test_downsample_is_one_copy_at_zero(ratio):
    assert offsets(Downsample(), ratio) == [0]


@pytest.mark.parametrize("ratio,expected", [
    (10, list(range(10))), (4, [0, 1, 2, 3]), (5, [0, 1, 2, 3, 4])])
def test_forward_runs_until_next_frame(ratio, expected):
    assert offsets(Forward(), ratio) == expected


@pytest.mark.parametrize("ratio,extra,expected", [
    (10, "after", [-4, -3, -2, -1, 0, 1, 2, 3, 4, 5]),
    (10, "before", [-5, -4, -3, -2, -1, 0, 1, 2, 3, 4]),
    (4, "after", [-1, 0, 1, 2]),
    (4, "before", [-2, -1, 0, 1]),
    (5, "after", [-2, -1, 0, 1, 2]),   # odd copies: symmetric, extra has no effect
    (5, "before", [-2, -1, 0, 1, 2]),
])
def test_dabi_symmetric_window(ratio, extra, expected):
    assert offsets(Dabi(extra=extra), ratio) == expected


@pytest.mark.parametrize("copies,stride,extra,method,expected", [
    (5, 2, "after", Dabi, [-4, -2, 0, 2, 4]),
    (4, 2, "after", Dabi, [-2, 0, 2, 4]),
    (4, 2, "before", Dabi, [-4, -2, 0, 2]),
    (5, 2, "after", Forward, [0, 2, 4, 6, 8]),
    (3, 3, "after", Forward, [0, 3, 6]),
    (1, 1, "after", Dabi, [0]),
    (2, 1, "after", Dabi, [0, 1]),
    (2, 1, "before", Dabi, [-1, 0]),
])
def test_copies_and_stride(copies, stride, extra, method, expected):
    assert offsets(method(copies=copies, stride=stride, extra=extra), 10) == expected


@pytest.mark.parametrize("ratio", [10, 4, 5])
def test_nearest_matches_dabi_on_synchronised_streams(ratio):
    robot_t, frame_t = streams(ratio)
    for a, b in zip(Nearest().plans(robot_t, frame_t), Dabi().plans(robot_t, frame_t)):
        np.testing.assert_array_equal(a, b)


def test_dabi_gives_ten_copies_and_drops_frames_off_the_ends():
    robot_t, frame_t = streams(10, frames=5)
    plans = Dabi().plans(robot_t, frame_t)
    assert len(plans) == 10  # N + 1 = R copies: 5 demos -> 50
    assert plans[0][0] == -1  # offset -4 before the first robot sample
    assert plans[9][-1] == 45  # offset +5 at the last frame (40 + 5) is still recorded


def test_anchor_follows_a_late_camera_start():
    robot_t, frame_t = streams(10, start=3)
    assert Downsample().plans(robot_t, frame_t)[0][:3].tolist() == [3, 13, 23]


def test_explicit_ratio_overrides_measurement():
    robot_t, frame_t = streams(10)
    assert len(Dabi(ratio=10, copies=3).plans(robot_t, frame_t)) == 3
    assert Forward(ratio=5).plans(robot_t, frame_t)[0][:3].tolist() == [0, 5, 10]


@pytest.mark.parametrize("kwargs,match", [
    ({"copies": 0}, "window.copies must be >= 1"),
    ({"copies": 2.5}, "window.copies must be a whole number"),
    ({"stride": 0}, "window.stride must be >= 1"),
    ({"extra": "middle"}, "window.extra"),
    ({"ratio": 2.5}, "augment=nearest"),
    ({"ratio": -1}, "window.ratio must be positive"),
    ({"ratio": "ten"}, "window.ratio must be 'auto' or a number"),
])
def test_bad_window_parameters_fail_at_construction(kwargs, match):
    with pytest.raises(AugmentConfigError, match=match):
        Dabi(**kwargs)


@pytest.mark.parametrize("method", [Forward, Dabi, Nearest])
@pytest.mark.parametrize("copies,stride", [(10, 100), ("auto", 2), (5, 3), (11, 1)])
def test_window_wider_than_a_camera_period_is_refused(method, copies, stride):
    robot_t, frame_t = streams(10)
    with pytest.raises(AugmentConfigError, match=r"window.stride=\d+ with window.copies=.*one camera period"):
        method(copies=copies, stride=stride).plans(robot_t, frame_t)


def test_window_too_wide_for_an_explicit_ratio_fails_at_construction():
    with pytest.raises(AugmentConfigError, match="window.stride <= 2"):
        Dabi(ratio=10, copies=5, stride=3)
    Dabi(ratio=10, copies=5, stride=2)  # 9 samples: fits


def test_non_integer_measured_ratio_points_to_nearest():
    robot_t = np.arange(1000) / 1000.0
    frame_t = np.arange(30) * 0.0265  # 26.5 samples per frame
    with pytest.raises(AugmentConfigError, match="augment=nearest"):
        Dabi().plans(robot_t, frame_t)
    plans = Nearest().plans(robot_t, frame_t)
    assert len(plans) == 26 or len(plans) == 27  # round(26.5) copies by default


@settings(max_examples=60, deadline=None)
@given(ratio=st.integers(2, 12), frames=st.integers(2, 40), copies=st.integers(1, 12),
       stride=st.integers(1, 3), extra=st.sampled_from(["after", "before"]),
       method=st.sampled_from([Downsample, Forward, Dabi, Nearest]))
def test_plans_in_range_and_monotone(ratio, frames, copies, stride, extra, method):
    assume(method is Downsample or stride * (copies - 1) < ratio)  # wider windows are refused
    robot_t, frame_t = streams(ratio, frames)
    kwargs = {} if method is Downsample else {"copies": copies, "stride": stride, "extra": extra}
    plans = method(**kwargs).plans(robot_t, frame_t)
    assert len(plans) == (1 if method is Downsample else copies)
    for plan in plans:
        assert plan.dtype == np.int64 and plan.shape == frame_t.shape
        assert ((plan == -1) | ((plan >= 0) & (plan < len(robot_t)))).all()
        valid = plan[plan >= 0]
        assert (np.diff(valid) > 0).all()


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), jitter=st.floats(0.0, 0.4), drop=st.floats(0.0, 0.3))
def test_nearest_picks_the_nearest_sample_under_jitter(seed, jitter, drop):
    rng = np.random.default_rng(seed)
    robot_t = np.cumsum(rng.uniform(0.9e-3, 1.1e-3, 2000))  # jittery 1 kHz clock
    frame_t = np.arange(1, 18) * 0.01 + rng.uniform(-jitter, jitter, 17) * 0.01
    frame_t = np.sort(frame_t[rng.uniform(size=17) >= drop])  # dropped frames
    if len(frame_t) < 2 or np.any(np.diff(frame_t) <= 0):
        return
    aug = Nearest(ratio=10)
    dt = np.median(np.diff(robot_t))
    for j, plan in zip(aug.symmetric_offsets(10), aug.plans(robot_t, frame_t)):
        target = frame_t + j * dt
        brute = np.abs(robot_t[None, :] - target[:, None]).argmin(1)
        inside = (target >= robot_t[0] - dt / 2) & (target <= robot_t[-1] + dt / 2)
        np.testing.assert_array_equal(plan[inside], brute[inside])
        assert (plan[~inside] == -1).all()


def jittered_stream(jitter_periods, frames=1500, seed=0):
    """1 kHz robot, 100 Hz camera whose timestamps wander +-jitter_periods of a period."""
    rng = np.random.default_rng(seed)
    robot_t = np.arange(10 * frames + 10) * 1e-3
    frame_t = np.arange(frames) * 0.01 + rng.uniform(-jitter_periods, jitter_periods, frames) * 0.01
    frame_t[0] = max(frame_t[0], 0.0)
    return robot_t, frame_t


@pytest.mark.parametrize("method", [Downsample, Forward, Dabi])
def test_index_methods_take_jitter_up_to_half_a_period(method):
    # 0.45 periods: neighbours can sit 1.9 periods apart, which a gap check took for a drop
    robot_t, frame_t = jittered_stream(0.45)
    assert np.diff(frame_t).max() > 1.5 * 0.01
    plans = method().plans(robot_t, frame_t)
    at_frame = plans[4] if method is Dabi else plans[0]  # the copy at offset 0: the anchors
    # counts, not timestamps: frame i on sample 10 i (frame 0's own jitter moves the start only)
    np.testing.assert_array_equal(at_frame - at_frame[0], 10 * np.arange(len(frame_t)))


def test_the_ratio_under_half_period_jitter_is_measured_well_within_the_integer_check():
    # frame-to-frame periods put 5 of these 40 streams more than 1 % off 10 (seeds 4, 17, 25, 29,
    # 37), and index pairing refused them as a non-integer ratio
    for seed in range(40):
        robot_t, frame_t = jittered_stream(0.45, seed=seed)
        assert measured_ratio(robot_t, frame_t, RATIO_SPAN) == pytest.approx(10, rel=3e-3), seed
        Downsample().plans(robot_t, frame_t)


def test_timestamp_matching_counts_copies_from_frame_to_frame_periods_despite_drops():
    robot_t, frame_t = jittered_stream(0.2)
    kept = frame_t[np.random.default_rng(1).random(len(frame_t)) > 0.1]  # a tenth of the frames dropped
    assert measured_ratio(robot_t, kept, RATIO_SPAN) > 10.5  # most 10-frame spans hold a drop: 11 copies
    assert measured_ratio(robot_t, kept) == pytest.approx(10, rel=0.03)
    assert len(Nearest().plans(robot_t, kept)) == 10


@pytest.mark.parametrize("method", [Downsample, Forward, Dabi])
def test_index_methods_refuse_one_dropped_frame_under_jitter(method):
    robot_t, frame_t = jittered_stream(0.45)
    dropped = np.delete(frame_t, 1000)
    with pytest.raises(AugmentConfigError, match=r"steps \+\d.\d\d periods at frame 1000\).*dropped frames.*augment=nearest"):
        method().plans(robot_t, dropped)
    early = np.delete(frame_t, 100)  # a drop early on: the frames before it are off the majority's slot
    with pytest.raises(AugmentConfigError, match=r"steps \+\d.\d\d periods at frame 100\)"):
        method().plans(robot_t, early)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("at", [20, 777, 1480])
def test_the_refusal_names_the_frame_after_the_drop(seed, at):
    robot_t, frame_t = jittered_stream(0.4, seed=seed)
    with pytest.raises(AugmentConfigError, match=rf"periods at frame {at}\)"):
        Downsample().plans(robot_t, np.delete(frame_t, at))


def test_index_methods_refuse_a_camera_clock_that_drifts_half_a_period():
    robot_t = np.arange(15_010) * 1e-3
    steady = np.arange(1500) * 0.01
    Downsample().plans(robot_t, steady * (1 + 1e-4))  # 0.15 periods over 15 s: pairing still right
    with pytest.raises(AugmentConfigError, match="drifts") as refused:
        Downsample().plans(robot_t, steady * (1 + 1e-3))  # 1.5 periods: later frames on the wrong sample
    assert "steps" not in str(refused.value)  # a drift has no step, so no drop is located


@pytest.mark.parametrize("method", [Downsample, Forward, Dabi])
def test_off_slot_pair_pairs_a_dropped_stream_by_index_as_the_paper_would(method):
    """window.off_slot=pair: the frames after a drop keep their index anchors (so each sits one
    period past its sample), exactly as if no check had run; the frames that went wrong are counted."""
    robot_t, frame_t = streams(10, frames=40)
    dropped = np.delete(frame_t, 25)
    aug = method(off_slot="pair")
    plans = aug.plans(robot_t, dropped)
    anchor = 10 * np.arange(len(dropped))  # a0 = 0: index i -> sample 10 i, drop or not
    offsets_ = [int(p[5] - anchor[5]) for p in plans]
    for p, off in zip(plans, offsets_):
        inside = p >= 0
        np.testing.assert_array_equal(p[inside], (anchor + off)[inside])
    # frame 25 of the dropped stream was taken at sample 260, and is paired with 250 + offset
    assert robot_t[plans[0][25] - offsets_[0]] == pytest.approx(dropped[25] - 0.01)
    assert aug.off_slot_frames > 0
    with pytest.raises(AugmentConfigError, match="window.off_slot=pair"):
        method().plans(robot_t, dropped)  # the default still refuses, and names the way out


def test_off_slot_pair_counts_a_drifting_clock_and_a_bad_rule_is_refused():
    robot_t = np.arange(15_010) * 1e-3
    drifting = np.arange(1500) * 0.01 * (1 + 1e-3)
    aug = Downsample(off_slot="pair")
    aug.plans(robot_t, drifting)
    assert 0 < aug.off_slot_frames < 1500
    with pytest.raises(AugmentConfigError, match=r"window.off_slot must be one of refuse, pair, got 'skip'"):
        Dabi(off_slot="skip")


@pytest.mark.parametrize("name", ["downsample", "forward", "dabi", "replay"])
def test_every_index_method_reads_window_off_slot(name):
    from dabi_exp.augment.by_name import augmenter_by_name
    assert augmenter_by_name(name).off_slot == "refuse"
    assert augmenter_by_name(name, {"off_slot": "pair"}).off_slot == "pair"


def test_noise_reads_window_off_slot_from_its_config():
    from omegaconf import OmegaConf
    from dabi_exp.util.config_dir import CONF_DIR
    noise = OmegaConf.load(CONF_DIR / "augment" / "noise.yaml")
    assert OmegaConf.to_container(noise)["off_slot"] == "${window.off_slot}"
    from dabi_exp.augment.noise import Noise
    assert Noise(off_slot="pair").off_slot == "pair"


def test_a_users_augmenter_gets_the_window_check_against_the_sims_rates():
    """The pipeline checks any augmenter's window at start (not only the built-in classes)."""
    import numpy as np
    import pytest
    from omegaconf import OmegaConf

    from dabi_exp.augment import Augmenter
    from dabi_exp.augment.base import AugmentConfigError
    from dabi_exp.run.pipeline import check_sim_window

    class Wide(Augmenter):  # a user's: copies spread by the window parameters, like Forward
        def plans(self, robot_t, frame_t):
            return [np.zeros(len(frame_t), dtype=np.int64)]

    class NoWindow(Augmenter):  # takes no window parameters: nothing to check
        def __init__(self):
            pass

        def plans(self, robot_t, frame_t):
            return [np.zeros(len(frame_t), dtype=np.int64)]

    sim = OmegaConf.create({"robot_hz": 1000, "camera_hz": 100})
    check_sim_window(Wide(copies=10, stride=1), sim)  # 10 samples per frame: fits
    with pytest.raises(AugmentConfigError, match="window.stride=2 with window.copies=10"):
        check_sim_window(Wide(copies=10, stride=2), sim)
    with pytest.raises(AugmentConfigError, match="integer robot/camera ratio"):
        check_sim_window(Wide(), OmegaConf.create({"robot_hz": 1000, "camera_hz": 30}))
    check_sim_window(NoWindow(), sim)
