"""Stage detector: pure cases over snapshots, cumulative as in Table II."""

import pytest

from dabi_exp.tasks.put_in_drawer.stages import SimSnapshot, StageThresholds, empty_stages, update_stages

TH = StageThresholds()
INNER = (0.13, 0.24, -0.064, 0.064, 0.015, 0.055)  # drawer open ~0.09 m


def snap(**kw):
    base = dict(drawer_q=0.0, object_pos=(0.13, 0.15, 0.015), object_speed=0.0, object_half_height=0.015,
                finger_contacts=0, touching_table=True, touching_drawer=False, drawer_inner=INNER,
                opening_x_max=0.215)
    base.update(kw)
    return SimSnapshot(**base)


OPEN = snap(drawer_q=0.09)
HELD = snap(drawer_q=0.09, object_pos=(0.13, 0.15, 0.06), finger_contacts=2, touching_table=False)
OVER = snap(drawer_q=0.09, object_pos=(0.17, 0.0, 0.06), finger_contacts=2, touching_table=False)
PLACED = snap(drawer_q=0.09, object_pos=(0.17, 0.0, 0.031), touching_table=False, touching_drawer=True)
SHUT = snap(drawer_q=0.004, object_pos=(0.26, 0.0, 0.031), touching_table=False, touching_drawer=True,
            drawer_inner=(0.221, 0.33, -0.064, 0.064, 0.015, 0.055))


def run(*snaps):
    flags = empty_stages()
    for s in snaps:
        flags = update_stages(flags, s, TH)
    return flags


def test_full_sequence():
    assert all(run(snap(), OPEN, HELD, OVER, PLACED, SHUT).values())


def test_cumulative_requires_order():
    # Picking before the drawer is open credits nothing; a later open credits only open.
    held_closed = snap(object_pos=(0.13, 0.15, 0.06), finger_contacts=2, touching_table=False)
    f = run(held_closed, OPEN)
    assert f == {"open": True, "pick": False, "move": False, "place": False, "close": False}
    # placed without a move -> no place/close
    f = run(OPEN, HELD, PLACED, SHUT)
    assert f["pick"] and not f["move"] and not f["place"] and not f["close"]


@pytest.mark.parametrize("bad", [
    snap(drawer_q=0.09, object_pos=(0.13, 0.15, 0.06), finger_contacts=1, touching_table=False),  # one finger
    snap(drawer_q=0.09, object_pos=(0.13, 0.15, 0.02), finger_contacts=2, touching_table=False),  # not lifted
    snap(drawer_q=0.09, object_pos=(0.13, 0.15, 0.06), finger_contacts=2, touching_table=True),
])
def test_pick_needs_hold_and_lift(bad):
    assert not run(OPEN, bad)["pick"]


def test_move_needs_over_opening():
    not_over = snap(drawer_q=0.09, object_pos=(0.23, 0.0, 0.09), finger_contacts=2, touching_table=False)
    assert not run(OPEN, HELD, not_over)["move"]  # above the part still inside the cabinet


def test_place_needs_release_rest_inside():
    moving = snap(drawer_q=0.09, object_pos=(0.17, 0.0, 0.031), touching_table=False, touching_drawer=True,
                  object_speed=0.3)
    outside = snap(drawer_q=0.09, object_pos=(0.17, 0.1, 0.015), touching_table=True)
    gripped = snap(drawer_q=0.09, object_pos=(0.17, 0.0, 0.031), finger_contacts=2, touching_table=False,
                   touching_drawer=True)
    for s in (moving, outside, gripped):
        assert not run(OPEN, HELD, OVER, s)["place"]


def test_close_needs_object_inside_and_drawer_shut():
    half_shut = snap(drawer_q=0.03, object_pos=(0.23, 0.0, 0.031), touching_drawer=True, touching_table=False,
                     drawer_inner=(0.195, 0.30, -0.064, 0.064, 0.015, 0.055))
    lost = snap(drawer_q=0.0, object_pos=(0.1, 0.15, 0.015))
    assert not run(OPEN, HELD, OVER, PLACED, half_shut)["close"]
    assert not run(OPEN, HELD, OVER, PLACED, lost)["close"]


def test_thresholds_from_cfg_validate():
    with pytest.raises(ValueError, match="close_max"):
        StageThresholds.from_cfg({"open_min": 0.01, "close_max": 0.02})
    with pytest.raises(ValueError, match="lift_min"):
        StageThresholds.from_cfg({"lift_min": -1})


def test_detector_sees_a_failed_grasp_in_the_sim():
    """Slippery fingers: the object is not lifted, so nothing after Open is credited."""
    pytest.importorskip("pybullet")
    from test_sim_common import sim_cfg

    from dabi_exp.tasks.put_in_drawer.teleop import Teleop

    rig = Teleop(sim_cfg(**{"scene.finger_friction": 0.02}))
    try:
        r = rig.run("red_bouncy", 0, render=False)
    finally:
        rig.close()
    assert r.stages == {"open": True, "pick": False, "move": False, "place": False, "close": False}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["foam_ball", "red_bouncy", "pink_bouncy", "black_bouncy", "table_tennis",
                                  "bottle_cap", "eye_cream", "glue_jar"])
def test_scripted_operator_succeeds_for_every_object(name):
    pytest.importorskip("pybullet")
    from test_sim_common import sim_cfg

    from dabi_exp.tasks.put_in_drawer.teleop import Teleop

    rig = Teleop(sim_cfg())
    try:
        wins = sum(rig.run(name, seed, render=False).success for seed in range(3))
    finally:
        rig.close()
    assert wins == 3
