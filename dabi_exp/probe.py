"""``python -m dabi_exp.probe checkpoint=PATH [overrides]``: does a trained policy see?

Writes ``probe.json`` beside the checkpoint's run (``<run>/probe.json``) and prints it:
``pixel_footprint`` (the object's size and its placement range in pixels per camera, sim
sources), ``linear_probe_r2`` (a leave-one-demo-out linear probe of the object's placement from
the policy's frozen visual features) and ``swap_ratio`` (how far the prediction moves with
another placement's images, over how far the two demos really differ), each with its details in
``linear_probe`` and ``image_swap``. See ``dabi_exp/evaluation/probe.py``. Exit code 0 on success,
2 on bad input.
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig

from dabi_exp.tasks.seam import Task, default_task, describe_footprint
from dabi_exp.util.atomic_io import atomic_write_text
from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.util.config_values import need_int

log = logging.getLogger(__name__)
PROBE_NAME = "probe.json"


def run_of(checkpoint: Path) -> Path:
    """``<run>/checkpoints/x.ckpt`` -> ``<run>``; ValueError when it is not a training run's."""
    if not checkpoint.is_file():
        raise ValueError(f"checkpoint={checkpoint}: no such file")
    run = checkpoint.parent.parent
    if checkpoint.parent.name != "checkpoints" or not (run / "config_resolved.yaml").is_file():
        raise ValueError(f"checkpoint={checkpoint}: not in a training run's checkpoints/ (no "
                         f"{run / 'config_resolved.yaml'}); the probe needs the run's config")
    return run


def probe_run(checkpoint: Path, recordings: Path | None = None) -> dict:
    from omegaconf import OmegaConf

    # lazy: torch/lightning (dabi_exp.policy), and cv2 (formats.recording), not loaded for --help
    from dabi_exp.evaluation.probe import probe_policy
    from dabi_exp.formats.recording import load_dataset
    from dabi_exp.policy.inference import load_policy
    from dabi_exp.source.prepare import prepare_recordings, source_kind

    checkpoint = Path(checkpoint)
    run_dir = run_of(checkpoint)
    cfg = OmegaConf.load(run_dir / "config_resolved.yaml")
    if recordings is not None and not Path(recordings).is_dir():
        raise ValueError(f"recordings={recordings}: no such directory")
    task = Task.from_cfg(cfg.task) if cfg.get("task") is not None else default_task()
    root = recordings or prepare_recordings(cfg.source, cfg.cache_dir, task=task)
    episodes = load_dataset(root, progress=False)
    out: dict = {"run_dir": str(run_dir), "checkpoint": str(checkpoint), "recordings": str(root)}
    if source_kind(cfg.source) == "sim":
        footprint = task.footprint(cfg.source, str(episodes[0].meta.get("object")))
        if footprint is not None:
            out["pixel_footprint"] = footprint
    found = probe_policy(load_policy(checkpoint), episodes)
    out["linear_probe_r2"] = found["linear_probe"]["r2"]
    out["swap_ratio"] = found["image_swap"]["ratio"]
    out.update(found)
    return out


def describe(result: dict) -> str:
    lines = []
    if "pixel_footprint" in result:
        lines.append(describe_footprint(result["pixel_footprint"]))
    lp, sw = result["linear_probe"], result["image_swap"]
    lines.append(f"linear probe of object_xy from the visual features: R2 = {lp['r2']:.3f} "
                 f"({lp['demos']} demos left out one at a time, {lp['frames']} frames, {lp['features']} features)")
    lines.append(f"image swap: the prediction moves {sw['prediction_moved_rad']:.4f} rad, the demos differ "
                 f"{sw['demos_differ_rad']:.4f} rad: ratio {sw['ratio']:.3f} ({sw['pairs']} pairs)")
    for f, v in sw["by_fraction"].items():
        lines.append(f"  at {float(f):.0%} of the demo: ratio {v['ratio']:.3f}")
    gf = result.get("grasp_fit")
    if gf:
        fits = ", ".join(f"{float(s) * 1000:.0f} ms before: {v['median_cm']:.2f} cm"
                         for s, v in gf["by_lead_s"].items())
        lines.append(f"grasp fit on {gf['demos']} training demos (median tool-point error of the predicted "
                     f"pose at the grasp, chunk issued {fits})")
    return "\n".join(lines)


def probe(cfg: DictConfig) -> dict:
    import torch

    torch.set_num_threads(need_int(cfg.threads, "threads", 1))
    checkpoint = Path(str(cfg.checkpoint)).expanduser()
    result = probe_run(checkpoint, Path(str(cfg.recordings)).expanduser() if cfg.recordings else None)
    target = Path(result["run_dir"]) / PROBE_NAME
    atomic_write_text(target, json.dumps(result, indent=2) + "\n")
    print(describe(result))
    print(f"wrote {target}")
    return result


@hydra.main(config_path=str(CONF_DIR), config_name="probe", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from dabi_exp.formats.recording import RecordingError  # lazy: loads cv2, which --help need not

    try:
        probe(cfg)
    except (ValueError, RecordingError) as e:
        log.error("%s", e)
        sys.exit(2)


if __name__ == "__main__":
    main()
