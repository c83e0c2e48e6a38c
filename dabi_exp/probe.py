"""``python -m dabi_exp.probe RUN_DIR [--checkpoint PATH] [--recordings DIR]``: does a trained
policy see?

Writes ``RUN_DIR/probe.json`` and prints it: the object's pixel footprint per camera (sim sources),
a leave-one-demo-out linear probe of the object's placement from the policy's frozen visual
features (R²), and the image-swap ratio (how far the prediction moves with another placement's
images, over how far the two demos really differ). See ``dabi_exp/evaluation/probe.py``.
Exit code 0 on success, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from dabi_exp.atomic_io import atomic_write_text

PROBE_NAME = "probe.json"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m dabi_exp.probe", description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", type=Path, help="a training run's dir (holds config_resolved.yaml and checkpoints/)")
    p.add_argument("--checkpoint", type=Path, default=None, help="default: RUN_DIR/checkpoints/last.ckpt")
    p.add_argument("--recordings", type=Path, default=None,
                   help="the demos to probe on; default: the run's own (its source config, from the cache)")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    return p


def probe_run(run_dir: Path, checkpoint: Path | None = None, recordings: Path | None = None) -> dict:
    from omegaconf import OmegaConf

    from dabi_exp.evaluation.probe import probe_policy
    from dabi_exp.policy.inference import load_policy
    from dabi_exp.recording import load_dataset
    from dabi_exp.source.prepare import prepare_recordings, source_kind

    run_dir = Path(run_dir)
    resolved = run_dir / "config_resolved.yaml"
    if not resolved.is_file():
        raise ValueError(f"{run_dir}: no config_resolved.yaml (not a training run dir)")
    cfg = OmegaConf.load(resolved)
    checkpoint = checkpoint or run_dir / "checkpoints" / "last.ckpt"
    if not Path(checkpoint).is_file():
        raise ValueError(f"--checkpoint {checkpoint}: no such file")
    root = recordings or prepare_recordings(cfg.source, cfg.cache_dir)
    episodes = load_dataset(root, progress=False)
    out: dict = {"run_dir": str(run_dir), "checkpoint": str(checkpoint), "recordings": str(root)}
    if source_kind(cfg.source) == "sim":
        from dabi_exp.source.sim.footprint import pixel_footprint

        out["footprint"] = pixel_footprint(cfg.source, str(episodes[0].meta.get("object")))
    out.update(probe_policy(load_policy(checkpoint), episodes))
    return out


def describe(result: dict) -> str:
    lines = []
    if "footprint" in result:
        from dabi_exp.source.sim.footprint import describe_footprint

        lines.append(describe_footprint(result["footprint"]))
    lp, sw = result["linear_probe"], result["image_swap"]
    lines.append(f"linear probe of object_xy from the visual features: R2 = {lp['r2']:.3f} "
                 f"({lp['demos']} demos left out one at a time, {lp['frames']} frames, {lp['features']} features)")
    lines.append(f"image swap: the prediction moves {sw['prediction_moved_rad']:.4f} rad, the demos differ "
                 f"{sw['demos_differ_rad']:.4f} rad: ratio {sw['ratio']:.3f} ({sw['pairs']} pairs)")
    for f, v in sw["by_fraction"].items():
        lines.append(f"  at {float(f):.0%} of the demo: ratio {v['ratio']:.3f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.threads < 1:
        print("error: --threads must be >= 1", file=sys.stderr)
        return 2
    import torch

    torch.set_num_threads(args.threads)
    from dabi_exp.recording import RecordingError

    try:
        result = probe_run(args.run_dir, args.checkpoint, args.recordings)
    except (ValueError, RecordingError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    atomic_write_text(Path(args.run_dir) / PROBE_NAME, json.dumps(result, indent=2) + "\n")
    print(describe(result))
    print(f"wrote {Path(args.run_dir) / PROBE_NAME}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
