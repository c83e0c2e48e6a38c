"""Evaluate a trained run by its checkpoint rule, plus the budget curve's checkpoints.

- ``<run>/eval/results.json``: the primary checkpoint (``eval.checkpoint``: last | best_val | N).
- ``<run>/eval/step_<N>/results.json``: one per ``eval.curve_steps`` entry the run reached.

Every results.json gets the protocol fields (added to the schema, nothing removed):
``checkpoint_rule`` (the configured rule), ``checkpoint_selected_by`` (last | best_val | step),
``checkpoint_selection_note`` (best_val: what the selection saw, for table captions),
``checkpoint_step`` and ``steps`` (both the optimizer steps behind the evaluated weights; the
run's total is ``training.optimizer_steps``), ``curve``
(true for budget-curve points), and ``training`` (budget, planned and actual optimizer steps,
epochs run, schedule; see ``dabi_exp.policy.protocol``). A curve point at the last step reuses the
primary's rollouts when the primary is that same checkpoint.
"""

from __future__ import annotations

import copy
import logging
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig

from dabi_exp.evaluation.evaluator import check_eval_cfg, evaluate_checked_checkpoint
from dabi_exp.formats.results import write_results
from dabi_exp.policy.checkpoint_rule import Selected
from dabi_exp.policy.protocol import TrainingProtocol, read_training_record
from dabi_exp.tasks.seam import Task, env_source_cfg

log = logging.getLogger(__name__)


def curve_dir(eval_dir: Path, step: int) -> Path:
    return Path(eval_dir) / f"step_{int(step)}"


SELECTION_NOTES = {
    "copies": "best_val checkpoint: selected on the validation loss of held-out augmented copies "
              "(data.split=copies), which are time-shifted near-copies of the training data, "
              "not held-out demonstrations",
    "episodes": "best_val checkpoint: selected on the validation loss of held-out demonstrations "
                "(data.split=episodes)",
}


def protocol_fields(record: dict, selected: Selected, curve: bool, split: str = "episodes") -> dict:
    training = {k: record[k] for k in ("budget", "optimizer_steps", "epochs_run", "epochs_equivalent", "schedule") if k in record}
    fields = {"checkpoint_rule": record.get("checkpoint_rule", "last"), "checkpoint_selected_by": selected.rule,
              "checkpoint_step": selected.step, "steps": selected.step, "curve": curve, "training": training}
    if selected.val_loss is not None:
        fields["checkpoint_val_loss"] = selected.val_loss
    if selected.rule == "best_val":  # tables must say what the selection saw (report caption)
        fields["checkpoint_selection_note"] = selection_note(split, record.get("demo_coverage"))
    if record.get("demo_coverage"):
        fields["training"]["demo_coverage"] = record["demo_coverage"]
    return fields


def selection_note(split: str, coverage: dict | None) -> str:
    """What a best-val selection saw. With ``copies`` it is near-copies of the training data, except
    where the split held out whole demos (one copy each, as downsample): then it saw held-out demos,
    and the policy trained on fewer demos than a many-copy method did; the note says both."""
    note = SELECTION_NOTES[split]
    if split == "copies" and coverage and coverage.get("demos_held_out"):
        note = (f"{note}; for this run {coverage['demos_held_out']} of its {coverage['demos']} demonstrations "
                f"had every copy held out, so it trained on {coverage['demos_trained']} of them (whole "
                f"demonstrations held out, unlike a many-copy method): it differs in data, not only in selection")
    return note


@dataclass(frozen=True)
class EvaluationPlan:
    """What evaluating a job takes of its config, parsed once (the pipeline builds it at start):
    the task, the env's source config, the ``eval`` settings, the method and seed the results
    are filed under, the validation unit (for table captions) and the training protocol (which
    checkpoints to roll out)."""

    task: Task
    env_source: DictConfig
    eval: DictConfig
    method: str | None  # None: `method` (the augment choice) unresolved, outside a Hydra app
    seed: int
    split: str
    protocol: TrainingProtocol

    @classmethod
    def from_cfg(cls, cfg: DictConfig, task: Task | None = None,
                 protocol: TrainingProtocol | None = None, split: str | None = None) -> EvaluationPlan:
        """``task``, ``protocol`` and ``split`` (``data.split``): as the pipeline parsed them already;
        None parses them from ``cfg``."""
        # eval.env_source is read only when the job evaluates (eval.enabled=false ignores it)
        evaluates = bool(cfg.eval.get("enabled", True))
        env_source = env_source_cfg(cfg.source, cfg.eval) if evaluates else cfg.source
        task = task or Task.from_cfg(cfg.task)
        if evaluates and task.env is not None:  # checked here, once: evaluate_run trusts the plan
            check_eval_cfg(cfg.eval, task)
        return cls(task=task, env_source=env_source,
                   eval=cfg.eval, method=_method_of(cfg), seed=int(cfg.get("seed", 0)),
                   split=split if split is not None else str(cfg.data.get("split", "episodes")),
                   protocol=protocol or TrainingProtocol.from_cfg(cfg))


def _method_of(cfg: DictConfig) -> str | None:
    from omegaconf import OmegaConf

    method = OmegaConf.select(cfg, "method", throw_on_resolution_failure=False)
    return None if method is None else str(method)


def evaluate_run(plan: EvaluationPlan, run_dir: str | Path) -> dict:
    """Roll out the primary and the curve checkpoints of ``run_dir``; returns the primary results.
    ``plan``: an :class:`EvaluationPlan`, the job's config parsed once (``EvaluationPlan.from_cfg``)."""
    if not isinstance(plan, EvaluationPlan):
        raise TypeError(f"evaluate_run takes an EvaluationPlan (EvaluationPlan.from_cfg(cfg)), got {type(plan).__name__}")
    if plan.method is None:
        raise ValueError("method: unresolved (it is the augment choice, ${hydra:runtime.choices.augment}, "
                         "known only inside a Hydra app); set method=NAME")
    run_dir = Path(run_dir)
    eval_dir = run_dir / "eval"
    record = read_training_record(run_dir)
    primary, curve = plan.protocol.select(record)
    split = plan.split

    def run(selected: Selected, out_dir: Path, is_curve: bool) -> dict:
        log.info("Evaluating %s checkpoint at step %d: %s", selected.rule, selected.step, selected.path)
        results = evaluate_checked_checkpoint(selected.path, plan.env_source, plan.eval, out_dir,
                                              method=plan.method, seed=plan.seed, task=plan.task)
        results.update(protocol_fields(record, selected, is_curve, split))
        write_results(results, out_dir / "results.json")
        return results

    results = run(primary, eval_dir, False)
    for point in curve:
        if point.step == primary.step:  # the same optimizer step: the same weights, same rollouts
            same = copy.deepcopy(results)
            same.update(protocol_fields(record, point, True, split))
            write_results(same, curve_dir(eval_dir, point.step) / "results.json")
        else:
            run(point, curve_dir(eval_dir, point.step), True)
    return results
