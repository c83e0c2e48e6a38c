"""The fixed evaluation set: which seed (hence which placement and camera timing) each trial gets.

With ``eval.placement_seed`` set (the default), trial ``t`` of object ``o`` (its index in Table I's
order) gets seed ``eval.base_seed + 1_000_000 * placement_seed + 1000 * o + t``: the same set for
every method and every training seed, so methods and seeds are compared on identical placements,
and a different placement for every trial of every object (one lucky placement cannot lift a
blind method on all objects at once). With ``placement_seed: null`` the seed is
``base_seed + 1000 * seed + t`` for every object (the scheme of the tables recorded before the
fixed set).
Either way the seeds are >= ``base_seed`` = 2^31, above every demo seed (31-bit), so no trial
repeats a demo's placement. ``eval.placement_range`` (> 1) widens the placement ranges so that
some trials lie outside the range the demos were drawn from; each trial records its placement.
"""

from __future__ import annotations

from dataclasses import dataclass

from omegaconf import DictConfig


def check_placement_cfg(eval_cfg: DictConfig) -> None:
    ps = eval_cfg.get("placement_seed")
    if ps is not None and (isinstance(ps, bool) or int(ps) != ps or int(ps) < 0):
        raise ValueError(f"eval.placement_seed must be a non-negative integer or null, got {ps!r}")
    if not float(eval_cfg.get("placement_range", 1.0)) > 0:
        raise ValueError(f"eval.placement_range must be positive, got {eval_cfg.get('placement_range')}")
    if int(eval_cfg.trials) > 1000:
        raise ValueError(f"eval.trials must be <= 1000 (trial seeds step by 1000), got {eval_cfg.trials}")


def trial_seed(eval_cfg: DictConfig, seed: int, trial: int, object_name: str | None = None) -> int:
    """Seed of evaluation trial ``trial`` of ``object_name`` for a run with training seed ``seed``."""
    from dabi_exp.objects import ALL_OBJECTS

    ps = eval_cfg.get("placement_seed")
    if ps is None:
        return int(eval_cfg.base_seed) + 1000 * int(seed) + int(trial)
    o = 0 if object_name is None else list(ALL_OBJECTS).index(object_name)
    return int(eval_cfg.base_seed) + 1_000_000 * int(ps) + 1000 * o + int(trial)


@dataclass(frozen=True)
class EvalTrial:
    object_name: str
    trial: int
    seed: int
    placement: dict  # object_xy, object_yaw, cabinet_xy (world m, rad), in_demo_range


def evaluation_set(source_cfg: DictConfig, eval_cfg: DictConfig, seed: int) -> list[EvalTrial]:
    """Every (object, trial) of a run in order, with its seed and placement (computed without a
    simulator, so batched evaluators and tests see the same set as the env)."""
    from dabi_exp.source.sim.placement import draw_placement, in_demo_range

    scale = float(eval_cfg.get("placement_range", 1.0))
    out = []
    for name in eval_cfg.objects:
        for trial in range(int(eval_cfg.trials)):
            s = trial_seed(eval_cfg, seed, trial, str(name))
            pl = draw_placement(source_cfg.scene, s, scale)
            out.append(EvalTrial(str(name), trial, s,
                                 {**pl.as_meta(), "in_demo_range": in_demo_range(source_cfg.scene, pl)}))
    return out
