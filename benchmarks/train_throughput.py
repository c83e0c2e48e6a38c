"""Bi-ACT training throughput and inference latency on this machine (prints figures, asserts nothing).

For each model (bi_act_small, bi_act) and precision (32-true, bf16-mixed), at 2 cameras x 96x128,
batch 8, trains with the Lightning Trainer twice:
  (a) from the real DabiDataModule over a synthetic real-format recording (DABI augmentation), and
  (b) from one fixed, pre-collated in-memory batch (no loading cost at all),
and reports it/s, samples/s and the loader overhead (a vs b). Then the per-call latency of
BiActPolicy.__call__ for bi_act_small on 1 thread (the 100 Hz control loop needs < 10 ms).

    python benchmarks/train_throughput.py [--steps 30] [--threads 2] [--repeats 2] [--on-disk] [--models bi_act_small]

Targets: bi_act_small >= 5 it/s, loader overhead < 5 %, inference < 10 ms.
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from pathlib import Path

import lightning.pytorch as pl
import numpy as np
import torch
from omegaconf import OmegaConf
from torch.utils.data import DataLoader, Dataset

from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.policy import BiActLightningModule, BiActPolicy
from dabi_exp.source.synthetic import synthetic_episode

IMAGE_SHAPE = (96, 128)
BATCH = 8


class StepTimer(pl.Callback):
    """Per step after warm-up: ``gap`` = batch end -> next batch start (fetching the batch, plus
    Lightning's own bookkeeping) and ``compute`` = batch start -> end (forward, backward, step).
    The loader's cost is the gap's growth over the fixed-batch run; measuring it inside the step
    keeps it robust to the noise of a shared CPU, which moves compute time far more."""

    def __init__(self, warmup: int) -> None:
        self.warmup = warmup
        self.gap: list[float] = []
        self.compute: list[float] = []
        self._end: float | None = None
        self._start = 0.0

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        self._start = time.perf_counter()
        if self._end is not None and trainer.global_step >= self.warmup:
            self.gap.append(self._start - self._end)

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        self._end = time.perf_counter()
        if trainer.global_step > self.warmup:
            self.compute.append(self._end - self._start)


class FixedBatch(Dataset):
    def __init__(self, batch: dict, n: int) -> None:
        self.batch, self.n = batch, n

    def __len__(self):
        return self.n

    def __getitem__(self, i):
        return self.batch


def make_datamodule(chunk_size: int, on_disk: bool, tmp: Path):
    from dabi_exp.augment import Dabi
    from dabi_exp.data import DabiDataModule

    episodes = [synthetic_episode(duration=2.0, image_shape=IMAGE_SHAPE, seed=i) for i in range(5)]
    if on_disk:
        from dabi_exp.formats.recording import load_dataset, save_episode, write_dataset_info

        write_dataset_info(tmp, robot_hz=1000, cameras={"overhead": 100, "gripper": 100})
        for i, ep in enumerate(episodes):
            save_episode(ep, tmp / f"episode_{i:04d}")
        episodes = load_dataset(tmp)
    dm = DabiDataModule(episodes, Dabi(), chunk_size=chunk_size, batch_size=BATCH, val_fraction=0.0)
    dm.setup("fit")
    return dm


def time_training(model_cfg, dm, precision: str, steps: int, warmup: int, fixed: bool) -> tuple[float, float]:
    module = BiActLightningModule(model_cfg, dm.camera_names, dm.image_shape, stats=dm.stats)
    if fixed:
        loader_batch = next(iter(dm.train_dataloader()))
        loader = DataLoader(FixedBatch(loader_batch, steps + warmup + 2), batch_size=None)
    else:
        loader = dm.train_dataloader()
    timer = StepTimer(warmup)
    trainer = pl.Trainer(accelerator="cpu", devices=1, precision=precision, max_steps=steps + warmup,
                         logger=False, enable_checkpointing=False, enable_progress_bar=False,
                         enable_model_summary=False, gradient_clip_val=10.0, limit_val_batches=0,
                         callbacks=[timer])
    trainer.fit(module, train_dataloaders=loader)
    # mean fetch gap (an occasional slow read is a real cost); median compute (robust to other
    # processes stealing the CPU for a moment, which is noise, not the model's speed)
    return float(np.mean(timer.gap)), float(np.median(timer.compute))


def inference_latency(model_cfg, dm, n: int = 200) -> tuple[float, float]:
    torch.set_num_threads(1)
    module = BiActLightningModule(model_cfg, dm.camera_names, dm.image_shape, stats=dm.stats)
    policy = BiActPolicy(module)
    item = dm.train_dataset[0]
    images, state = item["images"].numpy(), item["state"].numpy()
    for _ in range(10):
        policy(images, state)
    times = []
    for _ in range(n):
        t = time.perf_counter()
        policy(images, state)
        times.append(time.perf_counter() - t)
    return float(np.median(times)) * 1e3, float(np.percentile(times, 95)) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=30, help="timed steps for bi_act_small (bi_act: steps/5)")
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=2, help="runs per setting; the best is reported")
    ap.add_argument("--models", nargs="+", default=["bi_act_small", "bi_act"])
    ap.add_argument("--precisions", nargs="+", default=["32-true", "bf16-mixed"])
    ap.add_argument("--on-disk", action="store_true", help="go through save_episode/load_dataset (memmaps)")
    args = ap.parse_args()
    warnings.filterwarnings("ignore")
    import logging

    logging.getLogger("lightning.pytorch").setLevel(logging.ERROR)
    torch.set_num_threads(args.threads)
    pl.seed_everything(0, workers=True, verbose=False)

    print(f"torch {torch.__version__}, {args.threads} threads, batch {BATCH}, 2 cams x "
          f"{IMAGE_SHAPE[0]}x{IMAGE_SHAPE[1]}")
    print(f"{'model':<14}{'precision':<12}{'loader':<10}{'it/s':>8}{'samples/s':>11}{'overhead':>10}{'fetch ms':>10}")
    with tempfile.TemporaryDirectory() as tmp:
        small_dm = None
        for name in args.models:
            cfg = OmegaConf.to_container(OmegaConf.load(CONF_DIR / "model" / f"{name}.yaml"), resolve=True)
            steps = args.steps if name == "bi_act_small" else max(3, args.steps // 5)
            dm = make_datamodule(cfg["chunk_size"], args.on_disk, Path(tmp) / name)
            if name == "bi_act_small":
                small_dm = (cfg, dm)
            for precision in args.precisions:
                # Alternate fixed / datamodule runs and keep the best of --repeats each: on a shared
                # CPU another process can stall a whole run; the best run is the machine's speed.
                runs = {True: [], False: []}
                for _ in range(args.repeats):
                    for fixed in (True, False):
                        runs[fixed].append(time_training(cfg, dm, precision, steps, args.warmup, fixed))
                gap_f, comp_f = min(runs[True], key=sum)
                gap_r, comp_r = min(runs[False], key=sum)
                # loader cost = growth of the fetch gap over the fixed-batch run, relative to a step
                overhead = 100.0 * max(gap_r - gap_f, 0.0) / (min(comp_f, comp_r) + gap_r)
                for label, t in (("fixed", comp_f + gap_f), ("datamod", comp_r + gap_r)):
                    extra = f"{overhead:9.1f}%" if label == "datamod" else ""
                    print(f"{name:<14}{precision:<12}{label:<10}{1 / t:8.2f}{BATCH / t:11.1f}{extra:>10}"
                          f"{1e3 * (gap_f if label == 'fixed' else gap_r):10.2f}", flush=True)
        if small_dm is not None:
            med, p95 = inference_latency(*small_dm)
            print(f"inference bi_act_small, 1 thread: median {med:.2f} ms, p95 {p95:.2f} ms per call "
                  f"(budget 10 ms)")


if __name__ == "__main__":
    main()
