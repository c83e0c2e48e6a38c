"""Samples/s from AugmentedDataset (random access) and from the DataLoader (batches of 8).

    python benchmarks/loader_throughput.py [--episodes 5 --seconds 10 --height 96 --width 128]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--height", type=int, default=96)
    p.add_argument("--width", type=int, default=128)
    p.add_argument("--chunk", type=int, default=20)
    p.add_argument("--samples", type=int, default=20000)
    args = p.parse_args()
    torch.set_num_threads(1)
    from dabi_exp.augment import Dabi
    from dabi_exp.data import AugmentedDataset, DabiDataModule
    from dabi_exp.formats.recording import load_dataset
    from dabi_exp.source.synthetic import write_synthetic_dataset

    with tempfile.TemporaryDirectory() as tmp:
        root = write_synthetic_dataset(Path(tmp) / "rec", n_episodes=args.episodes, duration=args.seconds,
                                       image_shape=(args.height, args.width))
        episodes = load_dataset(root)
        ds = AugmentedDataset(episodes, Dabi(), chunk_size=args.chunk)
        print(ds.describe())
        order = np.random.default_rng(0).permutation(len(ds))[: args.samples]
        for i in order[:1000]:  # warm the page cache, as any epoch after the first
            ds[int(i)]
        t0 = time.perf_counter()
        for i in order:
            ds[int(i)]
        rate = len(order) / (time.perf_counter() - t0)
        print(f"  dataset __getitem__ (one process): {rate:,.0f} samples/s")
        for workers in (0, 1):
            dm = DabiDataModule(episodes, Dabi(), args.chunk, batch_size=8, val_fraction=0.0,
                                num_workers=workers)
            n = 0
            t0 = time.perf_counter()
            for batch in dm.train_dataloader():
                n += len(batch["state"])
                if n >= args.samples:
                    break
            rate = n / (time.perf_counter() - t0)
            print(f"  DataLoader batch 8, num_workers={workers}: {rate:,.0f} samples/s")


if __name__ == "__main__":
    main()
