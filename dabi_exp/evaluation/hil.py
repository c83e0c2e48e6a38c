"""Hardware-in-the-loop with the sim (``eval.via_server=true``): the policy runs in a server process
(``dabi_exp.serve``), the task's env is the robot behind the client (``dabi_exp.deploy``), and the
two talk over the socket exactly as a real rig would: follower state and camera frames with their
stamps in, one leader command per camera period out, the robot loop's watchdog and limits between.

The evaluation is the in-process one (``evaluate_policy``: the same fixed trials, journal, resume
and results.json); only the trial runner differs. The server turns chunks into commands with the
same ``eval.temporal_ensemble`` / ``eval.ensemble_m`` and torch threads, and the sim applies the
command through ``TrialRun`` (chunk = [command]), so on CPU the trials are bit for bit those of the
in-process evaluation with ``eval.envs=1`` (``tests/test_hil.py`` checks it). The sim runs on its
own clock: it waits for each answer (``eval.hil.answer_timeout_s`` of wall time) instead of
running past it, which is what makes it deterministic on a loaded machine.

A server that stops answering: after ``eval.hil.watchdog_periods`` unanswered periods the robot
holds; after ``eval.hil.abort_periods`` the trial is aborted, recorded as
``trials/aborted_<object>_seed<seed>.json`` (not a finished trial), and the evaluation stops with
:class:`ServerLost`; every finished trial is in the journal, so the same command resumes.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

from dabi_exp.deploy.client import NoAnswer, PolicyClient, ServerError
from dabi_exp.deploy.execution import ExecutionSettings
from dabi_exp.deploy.limits import CommandLimits
from dabi_exp.deploy.robot_loop import LoopSettings, RobotLoop
from dabi_exp.deploy.server_process import ServerProcess
from dabi_exp.evaluation.evaluator import run_evaluation
from dabi_exp.evaluation.rollout import TrialRun
from dabi_exp.formats.results import STAGES, write_results
from dabi_exp.policy.checkpoints import sha256_of, verify_checksum
from dabi_exp.tasks.seam import default_task
from dabi_exp.util.atomic_io import atomic_write_text

log = logging.getLogger(__name__)


class ServerLost(RuntimeError):
    """The policy server stopped answering mid-trial: that trial is aborted, the finished ones are
    journaled, the evaluation stops (rerun the same command to resume)."""


def observation_frames(obs, camera_names) -> dict[str, tuple[float, np.ndarray]]:
    """camera -> (stamp, frame) as a robot sends them: the env's frame stamps where it has them."""
    stamps = getattr(obs, "image_t", None) or {}
    return {c: (float(stamps.get(c, obs.t)), obs.images[c]) for c in camera_names}


class RemotePolicy:
    """The served policy as the evaluator sees one: the checkpoint's description (from ``hello``)
    and, for the preflight, ``policy(images, state) -> chunk`` through a stateless ``predict``."""

    def __init__(self, client: PolicyClient, spec, provenance: dict | None, timeout_s: float) -> None:
        self.client, self.spec, self.provenance, self.timeout_s = client, spec, provenance, timeout_s
        self.camera_names = list(spec.camera_names)
        self.image_shape = tuple(spec.image_shape)
        self.chunk_size, self.state_dim, self.action_dim = spec.chunk_size, spec.state_dim, spec.action_dim
        self.config = None

    def __call__(self, images, state) -> np.ndarray:
        imgs = np.asarray(images).transpose(0, 2, 3, 1)  # [n, 3, H, W] -> per camera [H, W, 3]
        frames = {c: (0.0, imgs[i]) for i, c in enumerate(self.camera_names)}
        return self.client.predict(0.0, state, frames, (self.chunk_size, self.action_dim), timeout_s=self.timeout_s)


def loop_settings(eval_cfg: DictConfig) -> LoopSettings:
    hil = eval_cfg.get("hil") or {}
    abort = hil.get("abort_periods", 4)
    return LoopSettings(answer_timeout_s=float(hil.get("answer_timeout_s", 30.0)),
                        watchdog_periods=int(hil.get("watchdog_periods", 2)),
                        abort_periods=None if abort is None else int(abort))


def server_start_timeout(eval_cfg: DictConfig) -> float:
    """``eval.hil.start_timeout_s``: how long a server started here may take to print ``serving``."""
    value = (eval_cfg.get("hil") or {}).get("start_timeout_s", 300.0)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise ValueError(f"eval.hil.start_timeout_s must be a positive number of seconds, got {value!r}")
    return float(value)


def run_trial_via_server(loop: RobotLoop, env, object_name: str, seed: int, max_steps: int,
                         stall_steps: int | None = None, frame_sink=None, stage_order=STAGES,
                         robot_hz: float | None = None):
    """One trial with ``env`` as the robot behind ``loop``; returns ``(TrialOutcome, aborted)``.
    Bookkeeping (stages, limits, time limit, stall) is ``TrialRun``'s, so a trial ends for the
    reasons an in-process one does."""
    run = TrialRun(env, None, object_name, seed, max_steps, stall_steps, frame_sink, stage_order)
    run.start()
    # the robot declares its own rates: a sim built at other rates than the policy's is refused
    loop.start(robot_hz=robot_hz, camera_hz=float(env.camera_hz))
    cams = loop.spec.camera_names
    while not run.done:
        run.query(cams)  # the frame sink (video) sees what the robot sends
        obs = run.obs
        decision = loop.tick(float(obs.t), obs.state, observation_frames(obs, cams))
        if decision.kind == "abort":
            run._end(f"aborted: {decision.reason}")
            return run.outcome(), True
        if decision.reason and decision.reason.startswith("server refused the observation: policy_output_not_finite"):
            run._end("policy output NaN/inf")  # as in-process: a policy that diverged ends its trial
            break
        run.advance(decision.command[None], decision.call_s)
    outcome = run.outcome()
    # the chunks are ensembled in the server: their disagreement is the session's, asked once per
    # trial; a report, so a server that cannot say it costs the diagnostic, never the trial
    try:
        outcome.chunks = loop.client.stats(timeout_s=max(1.0, loop.settings.answer_timeout_s),
                                           session=loop.session).get("chunks")
    except (NoAnswer, ServerError) as e:
        log.warning("trial %s seed %d: the server did not report its chunk statistics (%s)", object_name, seed, e)
        outcome.chunks = None
    return outcome, False


def evaluate_via_server(checkpoint: str | Path, source_cfg: DictConfig, eval_cfg: DictConfig, out_dir: str | Path,
                        method: str, seed: int, task=None) -> dict:
    """``evaluate_checkpoint`` with the policy in a server: ``eval.server`` (an endpoint such as
    ``tcp://127.0.0.1:5555``, a server already running) or, when null, a ``dabi_exp.serve``
    process started here with this evaluation's settings and stopped at the end. ``eval_cfg`` is
    checked already (``evaluate_checkpoint`` dispatches here after checking it)."""
    import torch

    task = task or default_task()  # eval_cfg is checked against it already (evaluate_checkpoint)
    settings = loop_settings(eval_cfg)
    limits = CommandLimits.from_cfg((eval_cfg.get("hil") or {}).get("limits"), key="eval.hil.limits")
    corrupt = verify_checksum(checkpoint)
    if corrupt:
        raise ValueError(f"{checkpoint}: {corrupt}; not evaluated (retrain, or restore the file)")
    execution = ExecutionSettings.from_eval_cfg(eval_cfg)
    out_dir = Path(out_dir)
    # what the rollouts depend on, for the journal: where the server listens does not; one trial at
    # a time (a served policy answers one robot per call, the in-process eval.envs=1 float path)
    rollout_cfg = OmegaConf.create(OmegaConf.to_container(eval_cfg, resolve=True))
    with open_dict(rollout_cfg):
        endpoint = rollout_cfg.pop("server", None)
        if int(rollout_cfg.get("envs", 1)) != 1:
            log.info("eval.via_server: one trial at a time (eval.envs=%s is for in-process batched calls)",
                     rollout_cfg.envs)
        rollout_cfg.envs = 1
    server = None
    if endpoint is None:
        server = ServerProcess(checkpoint, out_dir / "server.log",
                               [f"threads={torch.get_num_threads()}", f"eval.device={eval_cfg.get('device', 'cpu')}",
                                *execution.overrides()], start_timeout_s=server_start_timeout(eval_cfg))
        endpoint = server.start()
        log.info("eval.via_server: policy server %s (log %s)", endpoint, server.log_path)
    client = PolicyClient(str(endpoint), timeout_s=settings.answer_timeout_s)
    try:
        spec, served = client.hello(timeout_s=max(30.0, settings.answer_timeout_s))
        if served != execution.as_json():
            raise ValueError(f"eval.server={endpoint} turns chunks into commands with {served}, this evaluation "
                             f"with {execution.as_json()} (eval.temporal_ensemble, eval.ensemble_m): start the "
                             "server with the same settings")
        ckpt = torch.load(checkpoint, map_location="cpu", weights_only=True)
        remote = RemotePolicy(client, spec, ckpt.get("provenance"), max(30.0, settings.answer_timeout_s))
        del ckpt
        loop = RobotLoop(client, spec, settings, limits, session=f"hil-{method}-s{seed}")
        robot_hz = source_cfg.get("robot_hz") if hasattr(source_cfg, "get") else None
        robot_hz = None if robot_hz is None else float(robot_hz)
        trials_dir = out_dir / "trials"

        def runner(env, policy, ensembler, object_name, trial_seed, max_steps, stall_steps=None, frame_sink=None,
                   stage_order=STAGES):
            outcome, aborted = run_trial_via_server(loop, env, object_name, trial_seed, max_steps, stall_steps,
                                                    frame_sink, stage_order, robot_hz=robot_hz)
            if aborted:
                marker = trials_dir / f"aborted_{object_name}_seed{trial_seed}.json"
                atomic_write_text(marker, json.dumps({"object": object_name, "seed": int(trial_seed), "aborted": True,
                                                      "outcome": outcome.as_json(), "loop": loop.log.as_json()}) + "\n")
                raise ServerLost(f"the policy server at {endpoint} stopped answering in trial {object_name} seed "
                                 f"{trial_seed} (robot held from period {loop.log.hold_started[:1]}, trial aborted: "
                                 f"{marker}); the finished trials are journaled in {trials_dir}: rerun the same "
                                 "command to resume")
            return outcome

        # trials aborted by a lost server before this run: reported beside the results (each one was
        # rolled out again in full, its aborted outcome never counted)
        aborted_before = []
        for path in sorted(trials_dir.glob("aborted_*.json")):
            try:
                a = json.loads(path.read_text(encoding="utf-8"))
                aborted_before.append({"object": a["object"], "seed": a["seed"], "reason": a["outcome"]["reason"]})
            except (OSError, ValueError, KeyError, TypeError) as e:
                log.warning("%s: unreadable abort record (%s)", path, e)
        results = run_evaluation(remote, source_cfg, rollout_cfg, out_dir, method, seed, checkpoint=str(checkpoint),
                                 task=task, weights_id=sha256_of(checkpoint), trial_runner=runner)
        try:
            stats = {k: v for k, v in client.stats(timeout_s=10.0).items() if k not in ("ok", "type", "id")}
        except Exception as e:  # noqa: BLE001 - the counters are a report, the results are written
            stats = {"error": str(e)}
        results["via_server"] = {"execution": served, "server": stats, "answer_timeout_s": settings.answer_timeout_s,
                                 "aborted_trials": aborted_before}
        write_results(results, out_dir / "results.json")
        return results
    finally:
        client.close()
        if server is not None:
            server.stop()
