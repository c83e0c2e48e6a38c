"""How much does a trained policy look? Its predicted leader angles for one demo's observation,
against the same state with the images of another demo of the same object (another placement),
and with blank images, next to how far the two demos' real leader streams differ.

    python scripts/vision_probe.py RUN/checkpoints/last.ckpt RECORDING_DIR [--object foam_ball]

RECORDING_DIR is the run's recordings (``train.log`` names it: ``outputs/cache/recordings/sim-<hash>``).
A policy that servos to what it sees changes its answer with the images by about as much as the
demos differ; one that steers by its own state barely does.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("recordings", type=Path)
    ap.add_argument("--object", default="foam_ball")
    ap.add_argument("--at", type=float, nargs="+", default=[0.25, 0.35, 0.45],
                    help="fractions of the demo's frames to probe")
    args = ap.parse_args(argv)

    import torch

    torch.set_num_threads(1)
    from dabi_exp.policy.inference import load_policy
    from dabi_exp.formats.recording import load_dataset

    policy = load_policy(args.checkpoint)
    demos = [e for e in load_dataset(args.recordings) if e.meta.get("object") == args.object]
    if len(demos) < 2:
        print(f"error: {args.recordings} has {len(demos)} demo(s) of {args.object}; need 2", file=sys.stderr)
        return 2
    a, b = demos[0], demos[1]
    cams = policy.camera_names
    stride = int(round(len(a.robot_t) / max(len(a.cameras[cams[0]].t), 1)))

    def observation(demo, k):
        images = np.stack([demo.cameras[c].frames[k].transpose(2, 0, 1) for c in cams])
        i = int(np.searchsorted(demo.robot_t, demo.cameras[cams[0]].t[k]))
        return images, demo.follower[i].astype(np.float32), demo.leader[i::stride][:, :4]

    print(f"{args.object}: {a.name} (object at {a.meta.get('object_xy')}) vs {b.name} "
          f"(at {b.meta.get('object_xy')}); mean |difference| of the 4 arm joints' leader angles "
          "over the predicted chunk [rad]")
    print(f"{'at':>5} {'policy vs truth':>16} {'images of b':>12} {'blank images':>13} {'demo a vs b':>12}")
    for frac in args.at:
        k = int(frac * len(a.cameras[cams[0]].t))
        images_a, state_a, truth_a = observation(a, k)
        images_b, _, truth_b = observation(b, k)
        own = policy(images_a, state_a)[:, :4]
        swapped = policy(images_b, state_a)[:, :4]
        blank = policy(np.zeros_like(images_a), state_a)[:, :4]
        n = min(len(own), len(truth_a), len(truth_b))
        print(f"{frac:5.2f} {np.abs(own[:n] - truth_a[:n]).mean():16.4f} {np.abs(swapped - own).mean():12.4f} "
              f"{np.abs(blank - own).mean():13.4f} {np.abs(truth_a[:n] - truth_b[:n]).mean():12.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
