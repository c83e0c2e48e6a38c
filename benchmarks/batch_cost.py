"""What a training step costs at each batch size, for a model config (prints, asserts nothing).

The step count and the batch size of a calibration are hyperparameters; their product is the
number of training samples. On a CPU a small model's step is mostly per-op overhead, so a larger
batch may buy samples cheaply. This times forward + backward + AdamW (fused, as the study
experiments run it) on synthetic batches of the model's shapes, each batch size in alternating
blocks, and prints the median step CPU time (``time.thread_time``, torch pinned to ``--threads``),
the time per sample and both as ratios to the first batch size.

    python benchmarks/batch_cost.py [--model bi_act_seeing] [--batches 8 16 32] [--threads 1] [--steps 30]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch


def build(model: str, height: int, width: int, chunk: int):
    from omegaconf import OmegaConf

    from dabi_exp.policy import BiActLightningModule
    from dabi_exp.util.config_dir import compose_config

    cfg = compose_config(overrides=[f"model={model}", f"model.chunk_size={chunk}"])
    model_cfg = OmegaConf.to_container(cfg.model, resolve=True)
    model_cfg.pop("_target_", None)
    model_cfg.pop("name", None)
    aux = len(model_cfg.get("aux_targets") or []) * 2 if float(model_cfg.get("aux_weight", 0)) > 0 else 0
    stats = {"state_mean": np.zeros(15), "state_std": np.ones(15), "action_mean": np.zeros(15),
             "action_std": np.ones(15)}
    if aux:
        stats.update(label_mean=np.zeros(aux), label_std=np.ones(aux))
    module = BiActLightningModule(model_cfg, ["overhead", "gripper"], (height, width), stats=stats,
                                  load_backbone_weights=False)
    module.optimizer_options = {"fused": True}
    return module, aux


def batch(b: int, height: int, width: int, chunk: int, aux: int, rng) -> dict:
    out = {"images": torch.from_numpy(rng.integers(0, 256, (b, 2, 3, height, width), dtype=np.uint8)),
           "state": torch.randn(b, 15), "actions": torch.randn(b, chunk, 15),
           "is_pad": torch.zeros(b, chunk, dtype=torch.bool)}
    if aux:
        out["labels"] = torch.randn(b, aux)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default="bi_act_seeing")
    ap.add_argument("--batches", type=int, nargs="+", default=[8, 16, 32])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--steps", type=int, default=30, help="timed steps per block")
    ap.add_argument("--repeats", type=int, default=2, help="alternating blocks per batch size")
    ap.add_argument("--image", type=int, nargs=2, default=[48, 64], metavar=("H", "W"))
    ap.add_argument("--chunk", type=int, default=50)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    h, w = args.image
    module, aux = build(args.model, h, w, args.chunk)
    module.train()
    optimizer = module.configure_optimizers()
    optimizer = optimizer[0][0] if isinstance(optimizer, tuple) else optimizer
    times: dict[int, list[float]] = {b: [] for b in args.batches}
    for _ in range(args.repeats):
        for b in args.batches:
            data = [batch(b, h, w, args.chunk, aux, rng) for _ in range(4)]
            for i in range(args.steps + 3):
                t0 = time.thread_time()
                loss = module.compute_loss(data[i % 4])["loss"]
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                if i >= 3:  # warm-up steps of each block untimed
                    times[b].append(time.thread_time() - t0)
    base = statistics.median(times[args.batches[0]])
    print(f"model={args.model}, {h}x{w}, chunk {args.chunk}, torch threads {args.threads}, "
          f"{args.steps} x {args.repeats} timed steps per batch size (median step CPU time)")
    print(f"{'batch':>6} {'ms/step':>9} {'x step':>8} {'us/sample':>10} {'x sample':>9}")
    for b in args.batches:
        med = statistics.median(times[b])
        print(f"{b:>6} {1e3 * med:>9.1f} {med / base:>8.2f} {1e6 * med / b:>10.0f} "
              f"{(med / b) / (base / args.batches[0]):>9.2f}")


if __name__ == "__main__":
    main()
