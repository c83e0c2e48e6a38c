"""Where a policy's Put-in-Drawer trials are lost: one block of rows per evaluation, from the
miss log every trial carries in ``results.json`` (``trials[].miss_log``).

    python scripts/diagnostic_table.py docs/results/calibration/diagnostics \
        --demos outputs/cache/recordings/sim-<hash>

Each ``<name>/results.json`` under the folder (or ``<name>/eval/results.json``) is one evaluation.
For each it prints:

- stage success [%], and the full task split as Table II splits it: trained objects inside the
  demos' placement range, trained outside it, and the untrained objects;
- where the trials were lost (``lost_at``) and why (``cause``), as counts;
- at the grasp (trials that closed the gripper): the median tool - object xy error and height, and
  the median follower and predicted-leader grip force, for the trials that picked and those that
  did not; with ``--demos`` the same grip forces over the recorded demos, for comparison;
- the aim: how far the tool's xy at the close follows the object's placement (gain 1: it goes
  where the object is; 0: to one spot whatever the placement);
- how much the executed chunks disagreed (``trials[].chunks``), averaged over trials;
- the evaluation's own CPU seconds (``timing.cpu_seconds``).

Nothing here changes a number: it reads the files an evaluation wrote.
"""

from __future__ import annotations

import argparse
import fnmatch
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dabi_exp.formats.results import load_results, result_stages


def find_results(folder: Path) -> list[tuple[str, Path]]:
    found = sorted(set(folder.glob("*/results.json")) | set(folder.glob("*/eval/results.json")))
    return [(p.parent.name if p.parent.name != "eval" else p.parent.parent.name, p) for p in found]


def _pct(n: int, d: int) -> str:
    return f"{100.0 * n / d:.1f}" if d else "—"


def _median(xs) -> str:
    return f"{float(np.median(xs)):.4f}" if len(xs) else "—"


def trials_of(data: dict) -> list[tuple[bool, dict]]:
    return [(bool(o.get("trained", True)), t) for o in data["objects"] for t in o["trials"]]


def success_row(name: str, data: dict) -> list[str]:
    stages = result_stages(data)
    trials = trials_of(data)
    last = stages[-1]
    cells = [_pct(sum(bool(t["stages"][s]) for _, t in trials), len(trials)) for s in stages]

    def full(select) -> str:
        chosen = [t for tr, t in trials if select(tr, t)]
        return f"{_pct(sum(bool(t['stages'][last]) for t in chosen), len(chosen))} ({len(chosen)})"

    def in_range(t):
        return bool((t.get("placement") or {}).get("in_demo_range", True))

    return [name, str(len(trials)), *cells,
            full(lambda tr, t: tr and in_range(t)), full(lambda tr, t: tr and not in_range(t)),
            full(lambda tr, t: not tr),
            f"{data.get('timing', {}).get('cpu_seconds', '—')}"]


def loss_counts(data: dict) -> tuple[Counter, Counter]:
    lost, cause = Counter(), Counter()
    for _, t in trials_of(data):
        log = t.get("miss_log") or {}
        lost[str(log.get("lost_at"))] += 1
        if log.get("cause"):
            cause[str(log["cause"])] += 1
    return lost, cause


def grasp_row(name: str, data: dict) -> list[str]:
    picked, missed = [], []
    for _, t in trials_of(data):
        g = (t.get("miss_log") or {}).get("grasp") or {}
        if g.get("closed"):
            (picked if t["stages"].get("pick") else missed).append(g)
    out = [name]
    for group in (picked, missed):
        forces = [g["grip_force"] for g in group if "grip_force" in g]
        out += [str(len(group)), _median([g["xy_error_m"] for g in group]),
                _median([g["tool_above_object_m"] for g in group]),
                _median([f["follower_n"] for f in forces]), _median([f["leader_n"] for f in forces])]
    return out


# a grasp counts for the aim only if the object was still where it was placed (the miss log gives
# the tool - object error at the close, and the object's placement at reset)
AIM_STILL_M = 0.005


def aim_row(name: str, data: dict) -> list[str]:
    """How far the tool follows the object: per table axis, the least-squares gain of the tool's xy
    at the close command on the object's placed xy (1 = goes where the object is, 0 = goes to
    one spot whatever the placement), its R², and the scatter left around that line."""
    placed, tool = [], []
    for _, t in trials_of(data):
        g = (t.get("miss_log") or {}).get("grasp") or {}
        p = t.get("placement") or {}
        if g.get("closed") and "object_xy" in p and g.get("object_moved_m", 1.0) < AIM_STILL_M:
            xy = np.asarray(p["object_xy"][:2], float)
            placed.append(xy)
            tool.append(xy + np.asarray(g["tool_minus_object_xy_m"], float))
    out = [name, str(len(placed))]
    if len(placed) < 3:
        return out + ["—"] * 6
    X, T = np.asarray(placed), np.asarray(tool)
    for ax in (0, 1):
        A = np.column_stack([X[:, ax], np.ones(len(X))])
        coef = np.linalg.lstsq(A, T[:, ax], rcond=None)[0]
        resid = T[:, ax] - A @ coef
        total = float(((T[:, ax] - T[:, ax].mean()) ** 2).sum())
        r2 = 1.0 - float((resid ** 2).sum()) / total if total > 0 else float("nan")
        out += [f"{coef[0]:.2f}", f"{r2:.2f}", f"{100 * float(resid.std()):.2f}"]
    return out


def chunk_row(name: str, data: dict) -> list[str]:
    keys = ("overlap_angle_std_rad", "overlap_torque_std", "newest_vs_action_angle_rad", "newest_weight",
            "requery_angle_jump_rad", "requery_torque_jump")
    vals = {k: [t["chunks"][k] for _, t in trials_of(data) if k in (t.get("chunks") or {})] for k in keys}
    return [name] + [f"{np.mean(v):.4f}" if v else "—" for v in vals.values()]


def demo_grip_forces(recordings: Path) -> list[dict]:
    """The recorded demos' grip force, over the same window after their close command as a
    rollout's (the leader's gripper angle crossing half-way between open and closed)."""
    from omegaconf import OmegaConf

    from dabi_exp.formats.recording import load_dataset
    from dabi_exp.tasks.put_in_drawer.miss_log import close_command_index, grip_forces

    resolved = recordings / "source_config.yaml"
    if not resolved.is_file():
        raise SystemExit(f"error: --demos {recordings}: no source_config.yaml (not a sim recordings dir)")
    op = OmegaConf.load(resolved).operator
    threshold = 0.5 * (float(op.gripper_open) + float(op.gripper_closed))
    out = []
    for ep in load_dataset(recordings):
        hz = 1.0 / float(np.median(np.diff(ep.robot_t)))
        k = close_command_index(np.asarray(ep.leader[:, 4], float), 0, threshold)
        f = grip_forces(k, np.asarray(ep.follower[:, 14], float), np.asarray(ep.leader[:, 14], float), hz)
        if f is not None:
            out.append(f)
    return out


def md(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", type=Path, help="a folder of <name>/results.json (or <name>/eval/results.json)")
    ap.add_argument("--demos", type=Path, default=None,
                    help="a sim recordings dir: print the demos' grip force beside the rollouts'")
    ap.add_argument("--only", default="*", metavar="GLOB",
                    help="only the evaluations whose folder name matches GLOB (e.g. 'grid_s0*')")
    args = ap.parse_args(argv)
    found = [(name, p) for name, p in find_results(args.folder) if fnmatch.fnmatchcase(name, args.only)]
    if not found:
        print(f"error: no */results.json or */eval/results.json under {args.folder}"
              + ("" if args.only == "*" else f" named like {args.only!r}"), file=sys.stderr)
        return 2
    loaded = [(name, load_results(p)) for name, p in found]
    stages = result_stages(loaded[0][1])
    print("## Success [%] (cumulative stages); full task by trained x in-range (trials)\n")
    print(md(["eval", "trials", *stages, "trained in range", "trained out of range", "untrained", "eval CPU s"],
             [success_row(n, d) for n, d in loaded]))
    print("\n## Where each trial was lost (first stage not reached) and why\n")
    counted = [(n, *loss_counts(d)) for n, d in loaded]
    lost_keys = [s for s in (*stages, "None") if any(c[1][s] for c in counted)]
    cause_keys = sorted({k for c in counted for k in c[2]})
    print(md(["eval", *[f"lost at {k}" if k != "None" else "completed" for k in lost_keys], *cause_keys],
             [[n, *[str(lost[k]) for k in lost_keys], *[str(cause[k]) for k in cause_keys]]
              for n, lost, cause in counted]))
    print("\n## At the grasp (trials that closed): medians, picked | not picked\n")
    sub = ["n", "xy err m", "tool above obj m", "follower grip N", "leader grip N"]
    print(md(["eval", *[f"picked {s}" for s in sub], *[f"missed {s}" for s in sub]],
             [grasp_row(n, d) for n, d in loaded]))
    if args.demos is not None:
        demo = demo_grip_forces(args.demos)
        print(f"\nRecorded demos ({len(demo)} with a close command): median follower grip "
              f"{_median([f['follower_n'] for f in demo])} N, leader grip {_median([f['leader_n'] for f in demo])} N")
    print(f"\n## Aim: the tool's xy at the close against the object's placement (trials that closed with the "
          f"object moved under {AIM_STILL_M * 1000:.0f} mm)\n")
    print(md(["eval", "n", "x gain", "x R²", "x scatter cm", "y gain", "y R²", "y scatter cm"],
             [aim_row(n, d) for n, d in loaded]))
    print("\n## How much the executed chunks disagree (mean over trials)\n")
    print(md(["eval", "overlap angle SD rad", "overlap torque SD", "newest - executed rad", "newest weight",
              "re-query angle jump rad", "re-query torque jump"], [chunk_row(n, d) for n, d in loaded]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
