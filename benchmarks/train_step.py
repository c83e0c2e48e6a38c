"""One training step of Bi-ACT on CPU, variant against variant, in one process (prints, asserts nothing).

Trains through the real path (Lightning Trainer, DabiDataModule over synthetic recordings, DABI
augmentation) at ``table2_quick``'s shapes (bi_act_small, 2 cameras x 48x64, chunk 50, batch 8) or
``--shapes paper`` (bi_act: ResNet-18, hidden 512, chunk 100, at 96x128) or ``--shapes seeing``
(``calibrate_see``'s bi_act_seeing at 48x64, chunk 50, without its placement head). Variants run in
alternating blocks (``--repeats``), and each variant's median step CPU time (``time.thread_time``
of the main thread, pinned to ``--threads``) is compared with the first variant's:

- ``per-item loader``: the DataLoader collating item by item (how batches were made before);
- ``default``: this checkout's defaults (batched gather);
- ``fused_optimizer``, ``channels_last``, ``bf16-mixed``, ``compile`` (``--compile``): the
  trainer options, each alone (each changes the rounding, so none is on by default);
- ``all``: every option but bf16 and compile together;
- combinations by name: a variant whose name holds ``fused``, ``bf16-mixed`` or ``dropout0``
  (``model.dropout=0``, a model setting rather than a speed option) turns each on, e.g.
  ``--shapes seeing --variants fused fused+dropout0 fused+bf16-mixed fused+dropout0+bf16-mixed``.

It also prints the step's matmul/conv FLOPs (torch's FlopCounterMode), the achieved GFLOP/s, and
this machine's measured fp32 and bf16 matmul GFLOP/s on the same threads: how far from the
arithmetic limit a step is.

    python benchmarks/train_step.py [--threads 1] [--steps 40] [--repeats 2] [--shapes quick|paper|seeing]
        [--image H W] [--variants ...] [--compile]
"""

from __future__ import annotations

import argparse
import logging
import os
import time
import warnings

import lightning.pytorch as pl
import numpy as np
import torch

from dabi_exp.policy import BiActLightningModule
from dabi_exp.policy.speed import apply_speed_options
from dabi_exp.source.synthetic import synthetic_episode

SHAPES = {
    "quick": {"image": (48, 64), "model": "bi_act_small", "chunk": 50},
    "paper": {"image": (96, 128), "model": "bi_act", "chunk": 100},
    # calibrate_see's policy; its placement head is left off (synthetic demos carry no placement
    # labels), a linear layer on the pooled keypoints, so the step is timed without it
    "seeing": {"image": (48, 64), "model": "bi_act_seeing", "chunk": 50, "no_aux": True},
}


class StepCPU(pl.Callback):
    """CPU seconds of the main thread from one batch start to the next (fetch included)."""

    def __init__(self, warmup: int) -> None:
        self.warmup, self.times, self._t = warmup, [], None

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        now = time.thread_time()
        if self._t is not None and trainer.global_step > self.warmup:
            self.times.append(now - self._t)
        self._t = now


def model_cfg(shapes: dict) -> dict:
    from omegaconf import OmegaConf

    from dabi_exp.util.config_dir import compose_config

    # composed, not read as a file: a model YAML may extend another through its defaults list
    cfg = OmegaConf.to_container(compose_config(overrides=[f"model={shapes['model']}"]).model, resolve=True)
    cfg["chunk_size"] = shapes["chunk"]
    cfg["backbone"]["weights"] = None
    if shapes.get("no_aux"):
        cfg["aux_targets"], cfg["aux_weight"] = [], 0.0
    return cfg


def make_datamodule(shapes: dict):
    from dabi_exp.augment import Dabi
    from dabi_exp.data import DabiDataModule

    episodes = [synthetic_episode(duration=3.0, image_shape=shapes["image"], seed=i) for i in range(5)]
    dm = DabiDataModule(episodes, Dabi(), chunk_size=shapes["chunk"], batch_size=8, val_fraction=0.0)
    dm.setup("fit")
    return dm


def run_variant(name: str, cfg: dict, dm, steps: int, warmup: int) -> list[float]:
    from torch.utils.data import DataLoader

    pl.seed_everything(0, verbose=False)
    if "dropout0" in name:
        cfg = {**cfg, "dropout": 0.0}
    module = BiActLightningModule(cfg, dm.camera_names, dm.image_shape, stats=dm.stats)
    options = {"fused_optimizer": "fused" in name or name == "all",
               "channels_last": name in ("channels_last", "all"), "compile": name == "compile"}
    apply_speed_options(module, options)
    loader = DataLoader(dm.train_dataset, batch_size=8, shuffle=True) if name == "per-item loader" \
        else dm.train_dataloader()
    timer = StepCPU(warmup)
    trainer = pl.Trainer(accelerator="cpu", devices=1, max_steps=steps + warmup + 1, logger=False,
                         precision="bf16-mixed" if "bf16-mixed" in name else "32-true",
                         enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False,
                         gradient_clip_val=10.0, limit_val_batches=0, callbacks=[timer])
    trainer.fit(module, train_dataloaders=loader)
    return timer.times


def step_flops(cfg: dict, dm) -> float:
    from torch.utils.flop_counter import FlopCounterMode

    module = BiActLightningModule(cfg, dm.camera_names, dm.image_shape, stats=dm.stats).train()
    batch = next(iter(dm.train_dataloader()))
    with FlopCounterMode(display=False) as counter:
        module.compute_loss(batch)["loss"].backward()
    return float(counter.get_total_flops())


def matmul_gflops(dtype: torch.dtype, n: int = 1024, reps: int = 8) -> float:
    a, b = torch.randn(n, n).to(dtype), torch.randn(n, n).to(dtype)
    torch.mm(a, b)
    best = float("inf")
    for _ in range(reps):
        t = time.thread_time() if torch.get_num_threads() == 1 else time.perf_counter()
        torch.mm(a, b)
        best = min(best, (time.thread_time() if torch.get_num_threads() == 1 else time.perf_counter()) - t)
    return 2 * n ** 3 / best / 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=40, help="timed steps per block")
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=2, help="alternating blocks per variant")
    ap.add_argument("--shapes", choices=sorted(SHAPES), default="quick")
    ap.add_argument("--compile", action="store_true", help="also time torch.compile (slow to compile)")
    ap.add_argument("--variants", nargs="*", default=None)
    ap.add_argument("--image", nargs=2, type=int, default=None, metavar=("H", "W"),
                    help="camera image size instead of the shapes' own (e.g. 96 128)")
    args = ap.parse_args()
    warnings.filterwarnings("ignore")
    logging.getLogger("lightning.pytorch").setLevel(logging.ERROR)
    torch.set_num_threads(args.threads)
    shapes = dict(SHAPES[args.shapes])
    if args.image:
        if min(args.image) < 16:
            ap.error(f"--image {args.image[0]} {args.image[1]}: both sides must be at least 16 px")
        shapes["image"] = tuple(args.image)
    cfg, dm = model_cfg(shapes), make_datamodule(shapes)
    variants = args.variants or (["per-item loader", "default", "fused_optimizer", "channels_last",
                                  "bf16-mixed", "all"] + (["compile"] if args.compile else []))
    load = os.getloadavg()[0]
    print(f"torch {torch.__version__}, {args.threads} thread(s), CPU capability "
          f"{torch.backends.cpu.get_cpu_capability()}, load average {load:.2f}; {shapes['model']} at "
          f"2 cams x {shapes['image'][0]}x{shapes['image'][1]}, chunk {shapes['chunk']}, batch 8; "
          f"{args.repeats} alternating blocks x {args.steps} steps, CPU ms per step (median)")
    times: dict[str, list[float]] = {v: [] for v in variants}
    for _ in range(args.repeats):
        for v in variants:
            times[v] += run_variant(v, cfg, dm, args.steps, args.warmup)
    flops = step_flops(cfg, dm)
    mm32, mm16 = matmul_gflops(torch.float32), matmul_gflops(torch.bfloat16)
    ref = float(np.median(times[variants[0]]))
    print(f"{'variant':<18}{'ms/step':>9}{'p90 ms':>9}{'speed-up':>10}{'GFLOP/s':>9}")
    for v in variants:
        med = float(np.median(times[v]))
        print(f"{v:<18}{1e3 * med:9.1f}{1e3 * np.percentile(times[v], 90):9.1f}{ref / med:9.2f}x"
              f"{flops / med / 1e9:9.1f}")
    print(f"step: {flops / 1e9:.2f} GFLOP (matmul + conv, forward + backward); this machine's "
          f"1024x1024 matmul on {args.threads} thread(s): fp32 {mm32:.0f} GFLOP/s, bf16 {mm16:.0f} GFLOP/s")


if __name__ == "__main__":
    main()
