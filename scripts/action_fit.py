"""How well a trained policy fits each leader channel on its own training demos: the mean absolute
error of its predicted chunk against the demo's leader samples, per channel, in the channel's units
and as a share of the channel's SD over the demos.

    python scripts/action_fit.py RUN/checkpoints/last.ckpt RECORDINGS_DIR [--samples 6] [--seed 0]

Every second demo, ``--samples`` random camera frames each (seeded), one torch thread.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("recordings", type=Path)
    ap.add_argument("--samples", type=int, default=6, help="frames per demo")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    from dabi_exp.evaluation.probe import _frame_obs, frame_stride, leader_chunk
    from dabi_exp.formats.recording import QUANTITIES, load_dataset
    from dabi_exp.policy.inference import load_policy

    policy = load_policy(args.checkpoint)
    episodes = load_dataset(args.recordings, progress=False)
    cams = policy.camera_names
    rng = np.random.default_rng(args.seed)
    sd = np.concatenate([e.leader for e in episodes]).std(0)
    errors = []
    for ep in episodes[::2]:
        cam_t = ep.cameras[cams[0]].t
        stride = frame_stride(ep, cams)
        for k in rng.integers(0, max(1, len(cam_t) - 60), args.samples):
            images, state, i = _frame_obs(ep, cams, int(k))
            chunk = policy(images, state)
            truth = leader_chunk(ep, i, stride, len(chunk))
            m = min(len(truth), len(chunk))
            errors.append(np.abs(chunk[:m] - truth[:m]).mean(0))
    err = np.mean(errors, 0)
    per = len(err) // len(QUANTITIES)
    print(f"{args.checkpoint}: {len(errors)} chunks from {len(episodes[::2])} demos")
    print(f"{'channel':>10}  {'abs error':>10}  {'SD':>8}  {'error / SD':>10}")
    for c, (e, s) in enumerate(zip(err, sd)):
        print(f"{QUANTITIES[c // per] + str(c % per):>10}  {e:>10.4f}  {s:>8.4f}  {e / max(s, 1e-12):>10.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
