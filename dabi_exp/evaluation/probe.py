"""Does a trained policy see? Two measurements on its own training recordings (no rollouts):

- **linear probe**: how well the object's placement (``meta.yaml`` ``object_xy``) is predicted
  linearly from the policy's frozen visual features, leaving one demo out (R², pooled over x and
  y). Features of frames early in each demo (before the object is touched), so the answer is in the
  images, not in the arm's pose;
- **image-swap sensitivity**: for two demos of the same object at different placements, how far
  the predicted arm angles move when the policy is given the other demo's images with its own state,
  divided by how far the two demos' real leader streams differ over the predicted chunk. A policy
  that servos to what it sees scores near 1; one that steers by its own state near 0;
- **grasp fit**: how far (cm, in the table plane) the tool point of the policy's predicted leader
  pose at the grasp lies from the demo's own, for chunks issued 0.1-0.5 s before it, on the demos
  it trained on. A grasp tolerates about a centimetre, so a policy that cannot reproduce its own
  demos closer than that misses in closed loop whatever it sees.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import torch

# Early frames: the first 20 % of a Put-in-Drawer demo is the drawer opening, the object untouched.
PROBE_SPAN = (0.0, 0.2)
PROBE_FRAMES = 8  # per demo, evenly spaced in PROBE_SPAN
SWAP_AT = (0.1, 0.2, 0.3, 0.4)  # fractions of a demo where the swap is measured (approach and pick)
ALPHAS = tuple(10.0 ** np.arange(-3, 5))  # ridge strengths, chosen per fold (generalised CV)
ARM = slice(0, 4)  # the 4 arm joints' angles of an action
GRIPPER = 4  # the gripper channel (mean finger travel) of a leader sample
GRASP_SPAN = (0.2, 0.7)  # where in a Put-in-Drawer demo the grasp is looked for (after the drawer)
GRASP_LEADS_S = (0.1, 0.3, 0.5)  # how long before the grasp the chunk predicting it is issued


def _ridge_dual(k_train: np.ndarray, y_train: np.ndarray) -> np.ndarray:
    """Dual ridge weights for the alpha of least generalised-CV error on the training fold."""
    evals, evecs = np.linalg.eigh(k_train)
    evals = np.clip(evals, 0.0, None)
    uty = evecs.T @ y_train
    best, best_err = None, np.inf
    n = len(y_train)
    for alpha in ALPHAS:
        shrink = evals / (evals + alpha)
        fitted = evecs @ (shrink[:, None] * uty)
        dof = shrink.sum()
        err = np.sum((y_train - fitted) ** 2) / max(n - dof, 1e-9) ** 2
        if err < best_err:
            best, best_err = alpha, err
    return evecs @ (uty / (evals + best)[:, None])


def linear_probe_r2(features: np.ndarray, targets: np.ndarray, groups: np.ndarray) -> float:
    """R² of ``targets`` [N, m] predicted by ridge regression on ``features`` [N, F], each group
    (demo) predicted by a model fitted on the others; features standardised on the training fold."""
    features = np.asarray(features, dtype=np.float64)
    targets = np.asarray(targets, dtype=np.float64)
    groups = np.asarray(groups)
    if len(np.unique(groups)) < 3:
        raise ValueError(f"linear probe: need at least 3 demos to leave one out, got {len(np.unique(groups))}")
    pred = np.empty_like(targets)
    for g in np.unique(groups):
        test, train = groups == g, groups != g
        mu, sd = features[train].mean(0), features[train].std(0) + 1e-8
        xtr, xte = (features[train] - mu) / sd, (features[test] - mu) / sd
        ymu = targets[train].mean(0)
        coef = _ridge_dual(xtr @ xtr.T, targets[train] - ymu)
        pred[test] = (xte @ xtr.T) @ coef + ymu
    sst = np.sum((targets - targets.mean(0)) ** 2)
    return float(1.0 - np.sum((targets - pred) ** 2) / max(sst, 1e-12))


def _frame_obs(episode, cams: Sequence[str], k: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Images uint8 [n, 3, H, W] of reference-camera frame ``k`` (others: nearest in time), the
    follower state at that frame's robot sample, and that sample's index."""
    ref_t = episode.cameras[cams[0]].t
    images = []
    for c in cams:
        t = episode.cameras[c].t
        j = k if c == cams[0] else int(np.clip(np.searchsorted(t, ref_t[k]), 0, len(t) - 1))
        images.append(np.asarray(episode.cameras[c].frames[j]).transpose(2, 0, 1))
    i = int(np.clip(np.searchsorted(episode.robot_t, ref_t[k]), 0, len(episode.robot_t) - 1))
    return np.stack(images), episode.follower[i].astype(np.float32), i


def frame_stride(episode, cams: Sequence[str]) -> int:
    """Robot samples per frame of the reference camera (the chunk's time step in samples)."""
    return max(1, round(len(episode.robot_t) / max(len(episode.cameras[cams[0]].t), 1)))


def leader_chunk(episode, i: int, stride: int, n: int) -> np.ndarray:
    """The demo's leader samples that a chunk of ``n`` actions predicted at robot sample ``i``
    stands for (one per camera step after it; fewer at the demo's end)."""
    return episode.leader[i + stride: i + stride * (n + 1): stride]


def visual_features(policy, episodes, span=PROBE_SPAN, per_demo: int = PROBE_FRAMES):
    """(features [N, F], object xy [N, 2], demo index [N]) over ``per_demo`` early frames per demo."""
    model = getattr(policy.module, "model", None)
    if not hasattr(model, "visual_features"):
        raise ValueError(f"probe: policy {type(policy.module).__name__} exposes no model.visual_features(images)")
    cams = policy.camera_names
    feats, xy, groups = [], [], []
    for d, ep in enumerate(episodes):
        if "object_xy" not in ep.meta:
            where = ep.path / "meta.yaml" if ep.path is not None else ep.name
            raise ValueError(f"probe: {where} has no object_xy (the linear probe needs placements)")
        n = len(ep.cameras[cams[0]].t)
        frames = np.unique(np.linspace(span[0] * (n - 1), span[1] * (n - 1), per_demo).astype(int))
        images = np.stack([_frame_obs(ep, cams, int(k))[0] for k in frames])
        with torch.inference_mode():
            f = model.visual_features(torch.from_numpy(images).to(policy.device)).float().cpu().numpy()
        feats.append(f)
        xy.append(np.tile(np.asarray(ep.meta["object_xy"], dtype=np.float64)[:2], (len(frames), 1)))
        groups.append(np.full(len(frames), d))
    return np.concatenate(feats), np.concatenate(xy), np.concatenate(groups)


def swap_sensitivity(policy, episodes, at: Sequence[float] = SWAP_AT) -> dict:
    """Image-swap ratio over consecutive pairs of demos of the same object (see the module doc)."""
    cams = policy.camera_names
    by_object: dict[str, list] = {}
    for ep in episodes:
        by_object.setdefault(str(ep.meta.get("object")), []).append(ep)
    moved, gaps, per_at = [], [], {float(f): [[], []] for f in at}
    pairs = 0
    for demos in by_object.values():
        for a, b in itertools.pairwise(demos):
            pairs += 1
            ka, kb = len(a.cameras[cams[0]].t), len(b.cameras[cams[0]].t)
            stride = frame_stride(a, cams)
            for f in at:
                img_a, state_a, ia = _frame_obs(a, cams, int(f * (ka - 1)))
                img_b, _, ib = _frame_obs(b, cams, int(f * (kb - 1)))
                own, swapped = policy(img_a, state_a)[:, ARM], policy(img_b, state_a)[:, ARM]
                truth_a = leader_chunk(a, ia, stride, len(own))[:, ARM]
                truth_b = leader_chunk(b, ib, stride, len(own))[:, ARM]
                m = min(len(truth_a), len(truth_b))
                if m == 0:
                    continue
                d_pred = float(np.abs(swapped[:m] - own[:m]).mean())
                d_true = float(np.abs(truth_a[:m] - truth_b[:m]).mean())
                moved.append(d_pred)
                gaps.append(d_true)
                per_at[float(f)][0].append(d_pred)
                per_at[float(f)][1].append(d_true)
    if not moved:
        raise ValueError("probe: image swap needs at least two demos of one object")
    return {
        "ratio": float(np.mean(moved) / max(np.mean(gaps), 1e-12)),
        "prediction_moved_rad": float(np.mean(moved)),
        "demos_differ_rad": float(np.mean(gaps)),
        "pairs": pairs,
        "by_fraction": {f"{f:g}": {"ratio": float(np.mean(v[0]) / max(np.mean(v[1]), 1e-12)),
                                  "prediction_moved_rad": float(np.mean(v[0])),
                                  "demos_differ_rad": float(np.mean(v[1]))}
                        for f, v in per_at.items() if v[0]},
    }


def grasp_sample(leader: np.ndarray, span=GRASP_SPAN) -> int | None:
    """The robot sample where the leader's gripper closes fastest inside ``span`` of the demo
    (the grasp), or None when it does not close there (a task without a grasp)."""
    n = len(leader)
    lo, hi = int(span[0] * n), int(span[1] * n)
    if hi - lo < 3:
        return None
    closing = np.gradient(leader[lo:hi, GRIPPER].astype(np.float64))
    k = int(np.argmin(closing))
    return lo + k if closing[k] < 0 else None


def grasp_fit(policy, episodes, leads_s: Sequence[float] = GRASP_LEADS_S) -> dict | None:
    """Tool-point error (cm, xy) of the predicted leader pose at each demo's grasp (see the module
    doc), or None when no demo has a grasp."""
    from dabi_exp.source.sim.kinematics import forward_kinematics

    cams = policy.camera_names
    errors: dict[float, list[float]] = {float(s): [] for s in leads_s}
    grasp_xy = []
    for ep in episodes:
        ig = grasp_sample(ep.leader)
        if ig is None:
            continue
        cam_t = ep.cameras[cams[0]].t
        stride = frame_stride(ep, cams)
        truth = forward_kinematics(ep.leader[ig, ARM])[:2]
        grasp_xy.append(truth)
        period = float(np.median(np.diff(cam_t))) if len(cam_t) > 1 else 0.01
        for lead in errors:
            k = int(np.searchsorted(cam_t, ep.robot_t[ig])) - round(lead / period)
            if k < 0:
                continue
            images, state, i = _frame_obs(ep, cams, k)
            chunk = policy(images, state)
            j = (ig - i) // stride - 1  # the chunk's action for the grasp's camera step
            if 0 <= j < len(chunk):
                errors[lead].append(100.0 * float(np.linalg.norm(forward_kinematics(chunk[j, ARM])[:2] - truth)))
    if not grasp_xy:
        return None
    spread = np.asarray(grasp_xy).std(0) * 100.0
    return {"demos": len(grasp_xy), "grasp_spread_cm": [float(v) for v in spread],
            "by_lead_s": {f"{s:g}": {"median_cm": float(np.median(v)), "mean_cm": float(np.mean(v)),
                                     "max_cm": float(np.max(v)), "n": len(v)}
                          for s, v in errors.items() if v}}


def probe_policy(policy, episodes) -> dict:
    """Both measurements for ``policy`` (an InferencePolicy) on ``episodes`` (its training demos)."""
    feats, xy, groups = visual_features(policy, episodes)
    return {
        "linear_probe": {"target": "object_xy", "r2": linear_probe_r2(feats, xy, groups),
                         "demos": len(np.unique(groups)), "frames": len(groups),
                         "features": int(feats.shape[1]), "span": list(PROBE_SPAN)},
        "image_swap": swap_sensitivity(policy, episodes),
        "grasp_fit": grasp_fit(policy, episodes),
    }
