"""Check that a checkpoint fits the env before the first rollout.

A policy trained on 48x64 frames rolled out in an env rendering 96x128 raises on every step; if
that were a trial outcome, the run would report 0 % success and exit 0. Instead everything that
can be compared up front -- camera names, image size, state and action dimensions, the shape of
one prediction -- is compared here, and a mismatch fails the job with a message naming both
sides and the config key that sets them.
"""

from __future__ import annotations

import numpy as np

from dabi_exp.evaluation.rollout import call_policy, observation_images, oracle_values


class EvaluationSetupError(ValueError):
    """The checkpoint and the evaluation env (or config) do not fit together."""


def preflight(env, policy, object_name: str, seed: int, checkpoint: str = "the checkpoint",
              oracle_inputs=()) -> None:
    """Reset ``env`` once and check ``policy`` against what it observes (with the trial's true
    ``oracle_inputs`` values where it takes them); raises :class:`EvaluationSetupError`. Leaves
    the env reset (the first trial resets it again)."""
    env_cams = list(getattr(env, "camera_names", []) or [])
    missing = [c for c in policy.camera_names if env_cams and c not in env_cams]
    if missing:
        raise EvaluationSetupError(
            f"{checkpoint} was trained on camera(s) {list(policy.camera_names)} but the env has "
            f"{env_cams}: camera(s) {missing} missing")
    dims = 3 * len(np.asarray(env.joint_limits[0]))  # [angle, velocity, torque] x joints
    def dim(what: str) -> int:  # an InferencePolicy says it; other policy objects through .config
        return getattr(policy, what) if hasattr(policy, what) else getattr(policy.config, what)

    for what, value in (("state_dim", dim("state_dim")), ("action_dim", dim("action_dim"))):
        if int(value) != dims:
            raise EvaluationSetupError(
                f"{checkpoint} has model.{what}={value} but the env's robot has "
                f"{dims // 3} joints ({dims}-dim [angle, velocity, torque] vectors)")
    obs = env.reset(object_name, seed)
    want = tuple(int(s) for s in policy.image_shape)
    for cam in policy.camera_names:
        if cam not in obs.images:
            raise EvaluationSetupError(f"the env's observation has no image of camera {cam!r} "
                                       f"that {checkpoint} was trained on (it has {sorted(obs.images)})")
        img = np.asarray(obs.images[cam])
        if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
            raise EvaluationSetupError(f"the env renders camera {cam!r} as {img.dtype} {list(img.shape)}, "
                                       "not uint8 [H, W, 3]")
        if tuple(img.shape[:2]) != want:
            raise EvaluationSetupError(
                f"{checkpoint} was trained on {want[0]}x{want[1]} (HxW) frames but the env renders "
                f"camera {cam!r} at {img.shape[0]}x{img.shape[1]}: set source.image.height="
                f"{want[0]} source.image.width={want[1]} (or evaluate with the run's source)")
    state = np.asarray(obs.state)
    if state.shape != (int(dim("state_dim")),):
        raise EvaluationSetupError(f"the env's state has shape {list(state.shape)}, {checkpoint} "
                                   f"expects [{dim('state_dim')}]")
    try:
        oracle = oracle_values(env, oracle_inputs)
    except ValueError as e:
        raise EvaluationSetupError(f"{checkpoint}: {e}") from None
    chunk = np.asarray(call_policy(policy, observation_images(obs, policy.camera_names), obs.state, oracle))
    if chunk.shape != (int(policy.chunk_size), int(dim("action_dim"))):
        raise EvaluationSetupError(f"{checkpoint} predicts chunks of shape {list(chunk.shape)}, "
                                   f"expected [{policy.chunk_size}, {dim('action_dim')}]")
