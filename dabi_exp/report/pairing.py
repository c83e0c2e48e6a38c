"""A picture of the pairing: one recording's robot and camera timestamps on one timeline, and which
robot sample each augmented copy pairs with each frame (the augmenter's plans, DESIGN §4)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dabi_exp.augment.base import Augmenter
from dabi_exp.formats.recording import Episode


def plot_pairing(episode: Episode, augmenter: Augmenter, out: str | Path, method: str = "",
                 camera: str | None = None, start_s: float | None = None, periods: int = 3,
                 title: str = "") -> Path:
    """Write a PNG: the top panel zooms into ``periods`` camera periods from ``start_s`` (default:
    the middle of the episode) with every robot tick, every camera's frames, and one row per copy
    linking each frame to its paired robot sample; the bottom panel shows, over the whole episode,
    each copy's pairing offset (paired robot time - frame time) in robot ticks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cams = list(episode.cameras)
    camera = camera or cams[0]
    if camera not in episode.cameras:
        raise ValueError(f"camera {camera!r} is not in the recording (cameras: {cams})")
    robot_t = episode.robot_t
    frame_t = episode.cameras[camera].t
    plans = augmenter.plans(robot_t, frame_t)
    tick = float(np.median(np.diff(robot_t)))
    period = float(np.median(np.diff(frame_t)))
    ratio = period / tick
    if start_s is None:
        start_s = float(frame_t[len(frame_t) // 2])
    t0 = start_s - 0.5 * period
    t1 = t0 + periods * period
    n_copies = len(plans)

    fig = plt.figure(figsize=(13, 3.2 + 0.32 * (n_copies + len(cams)) + 2.6), dpi=110)
    grid = fig.add_gridspec(2, 1, height_ratios=[1.6 + 0.2 * (n_copies + len(cams)), 1.2], hspace=0.32)
    ax = fig.add_subplot(grid[0])
    ms = 1000.0
    # rows from the top: robot ticks, each camera, then the copies
    rows = ["robot"] + [f"camera {c}" for c in cams] + [f"copy {k}" for k in range(n_copies)]
    y = {name: len(rows) - 1 - i for i, name in enumerate(rows)}
    in_view = (robot_t >= t0 - period) & (robot_t <= t1 + period)  # the x limits are set below
    ax.vlines(robot_t[in_view] * ms, y["robot"] - 0.3, y["robot"] + 0.3, color="0.35", lw=0.8)
    colors = plt.get_cmap("tab10")
    for c in cams:
        ft = episode.cameras[c].t
        sel = (ft >= t0) & (ft <= t1)
        ax.plot(ft[sel] * ms, np.full(sel.sum(), y[f"camera {c}"]), "s", ms=9, color="tab:blue" if c == camera else "tab:cyan",
                label=None)
    frames_in_view = np.flatnonzero((frame_t >= t0) & (frame_t <= t1))
    for i in frames_in_view:  # guide lines from each frame of the paired camera down through the copies
        ax.axvline(frame_t[i] * ms, color="tab:blue", lw=0.6, ls=":", zorder=0)
    offsets_ticks = []
    for k, plan in enumerate(plans):
        yk = y[f"copy {k}"]
        col = colors(k % 10)
        valid = plan >= 0
        off = np.where(valid, (robot_t[np.clip(plan, 0, None)] - frame_t) / tick, np.nan)
        offsets_ticks.append(off)
        for i in frames_in_view:
            if plan[i] < 0:
                ax.plot(frame_t[i] * ms, yk, "x", color="0.5", ms=7)
                continue
            rt = robot_t[plan[i]]
            ax.plot([frame_t[i] * ms, rt * ms], [yk, yk], "-", color=col, lw=1.4)
            ax.plot(rt * ms, yk, "o", color=col, ms=6)
        med = np.nanmedian(off) if np.isfinite(off).any() else np.nan
        rows[len(rows) - 1 - yk] = f"copy {k}  ({med:+.0f} ticks)" if np.isfinite(med) else f"copy {k}"
    ax.set_yticks([y[name] for name in y], [rows[len(rows) - 1 - y[name]] for name in y], fontsize=9)
    paired = [robot_t[p[i]] for p in plans for i in frames_in_view if p[i] >= 0]
    lo = min([t0, *paired]) - 0.5 * tick
    hi = max([t1, *paired]) + 0.5 * tick  # every line ends inside the view
    ax.set_xlim(lo * ms, hi * ms)
    ax.set_ylim(-0.8, len(rows) - 0.2)
    ax.set_xlabel("time on the robot clock [ms]")
    ax.grid(axis="x", color="0.9")
    head = title or (f"{episode.name}: {method or type(augmenter).__name__}, {n_copies} cop{'y' if n_copies == 1 else 'ies'}, "
                     f"robot {1 / tick:.0f} Hz, camera {camera} {1 / period:.1f} Hz (R = {ratio:.2f})")
    ax.set_title(head + "\nline: frame (square) -> its paired robot sample (dot) in each copy; x: frame dropped from the copy",
                 fontsize=10)

    ax2 = fig.add_subplot(grid[1])
    for k, off in enumerate(offsets_ticks):
        ok = np.isfinite(off)
        ax2.plot(frame_t[ok], off[ok], ".", ms=3, color=colors(k % 10), label=f"copy {k}")
    ax2.set_xlabel(f"frame time [s] (whole episode, camera {camera})")
    ax2.set_ylabel("paired robot time\n- frame time [ticks]", fontsize=9)
    ax2.grid(color="0.9")
    if n_copies <= 12:
        ax2.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.005, 1.02), frameon=False, markerscale=3)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.tmp.png")
    fig.savefig(tmp, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(out)
    return out
