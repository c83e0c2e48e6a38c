"""Peak memory of a 10x DABI dataset against the raw frames' bytes and against naive copying.

    python benchmarks/augment_memory.py [--episodes 5 --seconds 10 --height 96 --width 128]

Each mode runs in a fresh child process; the figure is the growth of peak RSS while every sample
of the dataset is read once, divided by the raw frames' bytes.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB


def child(root: str, mode: str) -> dict:
    from dabi_exp.augment import Dabi
    from dabi_exp.data import AugmentedDataset
    from dabi_exp.formats.recording import load_dataset

    episodes = load_dataset(root)
    raw = sum(np.asarray(c.frames).nbytes if not isinstance(c.frames, np.memmap) else c.frames.nbytes
              for e in episodes for c in e.cameras.values())
    base = peak_rss_bytes()
    if mode == "dabi":
        ds = AugmentedDataset(episodes, Dabi(), chunk_size=20)
        for i in range(len(ds)):
            ds[i]
        samples = len(ds)
    else:  # naive: materialise every copy's images, as a copy-per-copy dataset would
        copies = []
        for e in episodes:
            plans = Dabi().plans(e.robot_t, e.cameras["overhead"].t)
            for plan in plans:
                keep = plan >= 0
                copies.append([np.array(c.frames[keep]) for c in e.cameras.values()])
        samples = sum(len(c[0]) for c in copies)
    return {"mode": mode, "raw_bytes": raw, "growth_bytes": peak_rss_bytes() - base, "samples": samples}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--height", type=int, default=96)
    p.add_argument("--width", type=int, default=128)
    p.add_argument("--child", nargs=2, metavar=("ROOT", "MODE"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        print(json.dumps(child(*args.child)))
        return
    from dabi_exp.source.synthetic import write_synthetic_dataset

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "rec"
        write_synthetic_dataset(root, n_episodes=args.episodes, duration=args.seconds,
                                image_shape=(args.height, args.width))
        results = {}
        for mode in ("dabi", "naive"):
            out = subprocess.run([sys.executable, __file__, "--child", str(root), mode],
                                 check=True, capture_output=True, text=True).stdout
            results[mode] = json.loads(out.strip().splitlines()[-1])
    raw = results["dabi"]["raw_bytes"]
    print(f"{args.episodes} episodes x {args.seconds:g} s, 2 cameras at {args.height}x{args.width}: "
          f"raw frames {raw / 2**20:.1f} MiB")
    for mode, r in results.items():
        print(f"  {mode:5s}: {r['samples']} samples, peak memory growth {r['growth_bytes'] / 2**20:8.1f} MiB "
              f"= {r['growth_bytes'] / raw:.2f}x the raw frames")


if __name__ == "__main__":
    main()
