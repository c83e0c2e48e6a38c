"""``python -m dabi_exp.view DATASET [--augment dabi] [--episode 0] [--out pairing.png]``.

Draws one episode's robot and camera timestamps on one timeline and, for the chosen augmenter
(a conf/augment/ name), which robot sample each copy pairs with each frame; writes a PNG.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dabi_exp.augment.base import AugmentConfigError
from dabi_exp.formats.recording import RecordingError, episode_dirs, load_dataset_info, load_episode


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m dabi_exp.view",
                                description="Picture of a recording's timestamps and each copy's pairing (PNG).")
    p.add_argument("dataset", type=Path, help="recording directory (dataset.yaml + episode_*/)")
    p.add_argument("--augment", default="dabi", help="augmenter config name (default: dabi)")
    p.add_argument("--episode", default="0", help="episode number or directory name (default: 0)")
    p.add_argument("--camera", default=None, help="camera the augmenter pairs (default: the first)")
    p.add_argument("--start", type=float, default=None, help="start of the zoomed view in s (default: middle)")
    p.add_argument("--periods", type=int, default=3, help="camera periods in the zoomed view (default: 3)")
    p.add_argument("--window", action="append", default=[], metavar="KEY=VALUE",
                   help="window parameter, e.g. --window copies=5 --window stride=2")
    p.add_argument("--out", type=Path, default=None, help="PNG path (default: DATASET/pairing_<augment>.png)")
    return p


def _window(items: list[str]) -> dict:
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise AugmentConfigError(f"--window {item!r}: expected KEY=VALUE (ratio, copies, stride, extra)")
        if key not in ("ratio", "copies", "stride", "extra"):
            raise AugmentConfigError(f"--window {item!r}: unknown key {key!r} (ratio, copies, stride, extra)")
        out[key] = yaml.safe_load(value)
    return out


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from dabi_exp.augment.by_name import augmenter_by_name
    from dabi_exp.report.pairing import plot_pairing

    try:
        info = load_dataset_info(args.dataset)
        dirs = episode_dirs(args.dataset)
        by_name = {d.name: d for d in dirs}
        if args.episode in by_name:
            ep_dir = by_name[args.episode]
        elif args.episode.isdigit() and int(args.episode) < len(dirs):
            ep_dir = dirs[int(args.episode)]
        else:
            raise RecordingError(f"{args.dataset}: no episode {args.episode!r} ({len(dirs)} episodes)")
        augmenter = augmenter_by_name(args.augment, _window(args.window), key="--augment")
        episode = load_episode(ep_dir, info)
        out = args.out or args.dataset / f"pairing_{args.augment}.png"
        plot_pairing(episode, augmenter, out, method=args.augment, camera=args.camera, start_s=args.start,
                     periods=args.periods)
    except (RecordingError, AugmentConfigError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
