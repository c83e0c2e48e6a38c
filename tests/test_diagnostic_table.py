"""scripts/diagnostic_table.py: where the trials were lost, read from each trial's miss log."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from test_report_helpers import results

from dabi_exp.formats.results import write_results

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import diagnostic_table


def _logged(data: dict) -> dict:
    """Give each trial a miss log and a placement, as an evaluation writes them."""
    for o in data["objects"]:
        for k, t in enumerate(o["trials"]):
            lost = next((s for s, ok in t["stages"].items() if not ok), None)
            closed = t["stages"]["open"]
            grasp = {"closed": closed}
            if closed:
                grasp.update(xy_error_m=0.002 if t["stages"]["pick"] else 0.03, tool_above_object_m=0.01,
                             grip_force={"follower_n": -0.8 if t["stages"]["pick"] else -0.2, "leader_n": -0.5})
            cause = None if lost is None else "closed_off_target" if lost == "pick" else f"lost_at_{lost}"
            t["miss_log"] = {"lost_at": lost, "cause": cause, "grasp": grasp}
            t["placement"] = {"in_demo_range": k % 2 == 0}
            t["chunks"] = {"overlap_angle_std_rad": 0.01 * (k + 1), "newest_weight": 0.05}
    data["timing"] = {"cpu_seconds": 123.4}
    return data


def test_rows_split_trained_range_and_count_losses(tmp_path, capsys):
    # foam_ball (trained): trials in range at k=0,2 (both full), out of range k=1,3 (one full);
    # glue_jar is untrained in the put-in-drawer set: 1 of 2 full
    data = _logged(results("downsample", 0, {"foam_ball": [5, 1, 5, 5], "glue_jar": [5, 0]}))
    write_results(data, tmp_path / "base" / "eval" / "results.json")

    assert diagnostic_table.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    # 6 trials: open 5/6, full 4/6; trained in range 2/2, trained out of range 1/2, untrained 1/2
    row = next(line for line in out.splitlines() if line.startswith("| base | 6 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2] == "83.3" and cells[-5] == "66.7"  # open, close (full task)
    assert cells[-4:-1] == ["100.0 (2)", "50.0 (2)", "50.0 (2)"]
    assert cells[-1] == "123.4"  # the evaluation's own CPU seconds
    assert "| base | 1 | 1 | 4 | 1 | 1 |" in out  # lost at open, at pick, completed; the two causes
    assert "closed_off_target" in out and "lost_at_open" in out
    # at the grasp: 4 picked (median xy error 2 mm, follower -0.8 N), 1 missed (3 cm, -0.2 N)
    assert "| base | 4 | 0.0020 | 0.0100 | -0.8000 | -0.5000 | 1 | 0.0300 |" in out


def test_no_results_is_an_error(tmp_path, capsys):
    assert diagnostic_table.main([str(tmp_path)]) == 2
    assert "no */results.json" in capsys.readouterr().err


def _aimed(gain: float, n: int = 8) -> dict:
    """Trials whose tool closes at ``gain`` x the object's offset from (0.13, 0.15)."""
    data = results("downsample", 0, {"foam_ball": [5] * n})
    for k, t in enumerate(data["objects"][0]["trials"]):
        off = np.array([0.01 * (k - n / 2), 0.004 * ((k * 3) % n - n / 2)])
        obj = np.array([0.13, 0.15]) + off
        err = (gain - 1.0) * off  # tool - object
        t["placement"] = {"object_xy": obj.tolist(), "in_demo_range": True}
        t["miss_log"] = {"lost_at": None, "cause": None,
                         "grasp": {"closed": True, "tool_minus_object_xy_m": err.tolist(), "object_moved_m": 0.0}}
    return data


def test_the_aim_gain_says_how_far_the_tool_follows_the_object():
    assert diagnostic_table.aim_row("a", _aimed(1.0))[1:] == ["8", "1.00", "1.00", "0.00", "1.00", "1.00", "0.00"]
    half = diagnostic_table.aim_row("b", _aimed(0.5))
    assert half[2] == "0.50" and half[5] == "0.50"
    pushed = _aimed(1.0)
    for t in pushed["objects"][0]["trials"][:6]:  # an object pushed away is no measure of the aim
        t["miss_log"]["grasp"]["object_moved_m"] = 0.02
    assert diagnostic_table.aim_row("c", pushed)[1:] == ["2"] + ["—"] * 6


def test_only_picks_the_evaluations_by_name(tmp_path, capsys):
    data = _logged(results("downsample", 0, {"foam_ball": [5, 1]}))
    for name in ("grid_s0_fixed72", "grid_s0_demos40", "torque_s0_fixed72"):
        write_results(data, tmp_path / name / "results.json")
    assert diagnostic_table.main([str(tmp_path), "--only", "grid_s0*"]) == 0
    out = capsys.readouterr().out
    assert "| grid_s0_fixed72 |" in out and "| grid_s0_demos40 |" in out and "torque_s0" not in out
    assert diagnostic_table.main([str(tmp_path), "--only", "sae*"]) == 2
    assert "named like 'sae*'" in capsys.readouterr().err
