"""Our Bi-ACT against LeRobot's ACT at the same shapes, in one process, alternating blocks.

Both networks are built with the paper's configuration (ResNet-18 from scratch, hidden 512,
feed-forward 3200, 4 encoder + 4 style-encoder layers, 1 decoder layer, 8 heads, chunk 100,
latent 32, dropout 0.1), 15-dim state and actions, two cameras, batch 8, and trained with the same
plain loop (zero_grad, loss, backward, AdamW step) on the same random batch. Blocks of
``--steps`` steps alternate between the variants ``--repeats`` times; each variant's median step
(CPU seconds of the main thread at ``--threads 1``, else wall seconds) is compared with LeRobot's. Then batch-1 inference.

Variants: ``lerobot`` (its ACTPolicy, torch AdamW defaults), ``ours`` (our defaults: numerically
the same kind of step), and ours with the trainer options (``fused_optimizer`` +
``channels_last``), and ``--bf16`` adds both networks under bf16 autocast (fast only where the CPU
has native bf16).

Needs ``lerobot`` importable: it is not one of our dependencies (its pins clash with ours), so it
lives in a side environment (README, "Against LeRobot's ACT"). Elsewhere this script says so and
exits 0 (it gates nothing).

    /path/to/lerobot-venv/bin/python benchmarks/vs_lerobot.py [--threads 1] [--image 96 128] [--steps 3] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def lerobot_policy(args, torch):
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.policies.act.configuration_act import ACTConfig
    from lerobot.policies.act.modeling_act import ACTPolicy

    h, w = args.image
    cfg = ACTConfig(
        input_features={
            "observation.state": PolicyFeature(type=FeatureType.STATE, shape=(15,)),
            "observation.images.overhead": PolicyFeature(type=FeatureType.VISUAL, shape=(3, h, w)),
            "observation.images.gripper": PolicyFeature(type=FeatureType.VISUAL, shape=(3, h, w)),
        },
        output_features={"action": PolicyFeature(type=FeatureType.ACTION, shape=(15,))},
        chunk_size=args.chunk, n_action_steps=args.chunk, pretrained_backbone_weights=None,
        dim_model=512, n_heads=8, dim_feedforward=3200, n_encoder_layers=4, n_vae_encoder_layers=4,
        n_decoder_layers=1, latent_dim=32, dropout=0.1, kl_weight=10.0, device="cpu",
    )
    return ACTPolicy(cfg)


def our_module(args):
    from omegaconf import OmegaConf

    from dabi_exp.policy import BiActLightningModule

    conf = next(p for p in (ROOT / "dabi_exp" / "conf", ROOT / "conf") if (p / "model").is_dir())
    cfg = OmegaConf.to_container(OmegaConf.load(conf / "model" / "bi_act.yaml"), resolve=True)
    cfg["chunk_size"] = args.chunk
    cfg["backbone"]["weights"] = None
    return BiActLightningModule(cfg, ["overhead", "gripper"], tuple(args.image))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--image", type=int, nargs=2, default=[96, 128], metavar=("H", "W"))
    ap.add_argument("--chunk", type=int, default=100)
    ap.add_argument("--steps", type=int, default=3, help="timed steps per block")
    ap.add_argument("--repeats", type=int, default=3, help="alternating blocks per variant")
    ap.add_argument("--bf16", action="store_true", help="also both networks under bf16 autocast")
    args = ap.parse_args()
    try:
        import lerobot  # noqa: F401
        from lerobot.policies.act.modeling_act import ACTPolicy  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any import failure means: not set up here
        print(f"vs_lerobot: skipped, LeRobot's ACT is not importable here ({type(exc).__name__}: {exc}). "
              "Set up the side environment described in README.md ('Against LeRobot's ACT') and run "
              "this script with its python.")
        return 0
    import torch

    from dabi_exp.policy.speed import apply_speed_options

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    h, w, k, b = *args.image, args.chunk, 8
    images = torch.randint(0, 256, (b, 2, 3, h, w), dtype=torch.uint8)
    state, actions = torch.randn(b, 15), torch.randn(b, k, 15)
    is_pad = torch.zeros(b, k, dtype=torch.bool)
    is_pad[:, k - 10:] = True

    lr = lerobot_policy(args, torch).train()
    lr_batch = {"observation.state": state, "action": actions, "action_is_pad": is_pad,
                # LeRobot's processors normalise images to float before the policy; ours does it inside
                "observation.images.overhead": images[:, 0].float() / 255.0,
                "observation.images.gripper": images[:, 1].float() / 255.0}
    ours = our_module(args).train()
    fast = our_module(args).train()
    apply_speed_options(fast, {"fused_optimizer": True, "channels_last": True})
    our_batch = {"images": images, "state": state, "actions": actions, "is_pad": is_pad}
    n_lr = sum(p.numel() for p in lr.parameters())
    n_ours = sum(p.numel() for p in ours.model.parameters())

    def opt_of(module, **kw):
        return torch.optim.AdamW(module.parameters(), lr=1e-5, weight_decay=1e-4, **kw)

    variants = {
        "lerobot": (lambda: lr.forward(lr_batch)[0], opt_of(lr), False),
        "ours": (lambda: ours.compute_loss(our_batch)["loss"], ours.configure_optimizers(), False),
        "ours fused+cl": (lambda: fast.compute_loss(our_batch)["loss"], fast.configure_optimizers(), False),
    }
    if args.bf16:
        variants["lerobot bf16"] = (variants["lerobot"][0], variants["lerobot"][1], True)
        variants["ours fused+cl bf16"] = (variants["ours fused+cl"][0], variants["ours fused+cl"][1], True)

    def step(loss_fn, opt, bf16):
        opt.zero_grad(set_to_none=True)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            loss = loss_fn()
        loss.backward()
        opt.step()

    print(f"torch {torch.__version__}, {args.threads} thread(s), {torch.backends.cpu.get_cpu_capability()}, "
          f"load average {os.getloadavg()[0]:.2f}; batch {b}, 2 cams x {h}x{w}, chunk {k}; parameters: "
          f"LeRobot {n_lr:,}, ours {n_ours:,}; {args.repeats} alternating blocks x {args.steps} steps")
    # one thread: CPU seconds of the main thread (what the step costs, whatever else the machine
    # runs); more threads: wall seconds
    clock = time.thread_time if args.threads == 1 else time.perf_counter
    times: dict[str, list[float]] = {n: [] for n in variants}
    for v in variants.values():  # warm-up (allocator, oneDNN primitive caches)
        step(*v)
    for _ in range(args.repeats):
        for name, v in variants.items():
            for _ in range(args.steps):
                t = clock()
                step(*v)
                times[name].append(clock() - t)
    ref = statistics.median(times["lerobot"])
    print(f"{'training step':<22}{'s/step':>9}{'vs LeRobot':>12}   ({'CPU' if args.threads == 1 else 'wall'} s, median)")
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"{name:<22}{med:9.3f}{ref / med:11.2f}x")

    # batch-1 inference (z = 0), the evaluation's per-camera-step call
    lr.eval()
    ours.eval()
    one_lr = {key: v[:1] for key, v in lr_batch.items() if key.startswith("observation")}
    one_lr["observation.images"] = [one_lr["observation.images.overhead"], one_lr["observation.images.gripper"]]
    inf = {"lerobot": lambda: lr.model(one_lr), "ours": lambda: ours.predict_actions(images[:1], state[:1])}
    lat: dict[str, list[float]] = {n: [] for n in inf}
    with torch.inference_mode():
        for fn in inf.values():
            fn()
        for _ in range(args.repeats):
            for name, fn in inf.items():
                for _ in range(5):
                    t = clock()
                    fn()
                    lat[name].append(clock() - t)
    ref = statistics.median(lat["lerobot"])
    for name, ts in lat.items():
        med = statistics.median(ts)
        print(f"inference batch 1, {name:<9}{1e3 * med:9.1f} ms{ref / med:9.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
