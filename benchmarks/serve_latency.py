"""Latency of one served policy call, as a robot sees it: the round trip of a ``step`` request
(the follower's state and every camera frame in, one leader command out) over the ZeroMQ socket to
a ``dabi_exp.deploy`` policy server in its own process. Prints p50 and p99 of the round trip and of
the server's own time (receipt to reply), and the share of calls that missed the camera period.

    python benchmarks/serve_latency.py                                   # table2_paper sizes, CPU, 10,000 calls
    python benchmarks/serve_latency.py --experiment table2_quick
    python benchmarks/serve_latency.py --checkpoint RUN/checkpoints/last.ckpt
    python benchmarks/serve_latency.py --device cuda                      # on a GPU
    python benchmarks/serve_latency.py --calls 50 --smoke                 # checks the script runs (no numbers)

The policy is the checkpoint's, or an untrained model at the experiment's sizes (``model``,
``source.image``, the cameras and rates): the cost of a call does not depend on the weights. The
server process is pinned to ``--server-cpu`` with ``--threads`` torch threads (default: one core,
one thread, the issue's budget), the client to ``--client-cpu``; both are printed. Observations are
random frames at the policy's image size, stamped one camera period apart on the robot clock, sent
back to back after ``--warmup`` calls that are not counted. A measurement needs at least 10,000
calls and a machine with nothing else running: timings beside other jobs are wrong.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import time

import numpy as np

MIN_CALLS = 10_000


def _pin(cpu: int | None) -> str:
    if cpu is None or not hasattr(os, "sched_setaffinity"):
        return "unpinned"
    os.sched_setaffinity(0, {cpu})
    return f"cpu {cpu}"


def build_policy(args):
    """(policy, robot_hz, camera_hz, eval settings) for the checkpoint or the experiment's sizes."""
    import torch
    from hydra import compose, initialize_config_dir

    from dabi_exp.policy.inference import InferencePolicy, load_policy
    from dabi_exp.policy.plugin import ModelSpec
    from dabi_exp.util.config_dir import CONF_DIR

    with initialize_config_dir(str(CONF_DIR), version_base=None):
        cfg = compose("config", overrides=[f"experiment={args.experiment}", *args.overrides])
    if args.checkpoint:
        policy = load_policy(args.checkpoint, device=args.device)
    else:
        torch.manual_seed(0)
        cameras = list(args.cameras)
        shape = (int(cfg.source.image.height), int(cfg.source.image.width))
        stats = {"state_mean": np.zeros(15, np.float32), "state_std": np.ones(15, np.float32),
                 "action_mean": np.zeros(15, np.float32), "action_std": np.ones(15, np.float32)}
        aux = list(cfg.model.get("aux_targets") or []) if float(cfg.model.get("aux_weight", 0)) > 0 else []
        if aux:  # a training-only head (the placement labels are xy pairs); a served call never runs it
            stats["label_mean"], stats["label_std"] = np.zeros(2 * len(aux), np.float32), np.ones(2 * len(aux), np.float32)
        module = ModelSpec.from_cfg(cfg.model, check_files=False).build(cameras, shape, stats)
        policy = InferencePolicy(module, device=args.device)
    return policy, float(cfg.source.robot_hz), float(cfg.source.camera_hz), cfg.eval


def serve(args, ready) -> None:
    """The server process: pinned, its policy built, serving until the parent ends it."""
    import torch

    where = _pin(args.server_cpu)
    torch.set_num_threads(args.threads)
    from dabi_exp.deploy.execution import ExecutionSettings
    from dabi_exp.deploy.server import PolicyServer, ServeSettings, policy_spec

    policy, robot_hz, camera_hz, eval_cfg = build_policy(args)
    server = PolicyServer(policy, policy_spec(policy, robot_hz, camera_hz), ExecutionSettings.from_eval_cfg(eval_cfg),
                          ServeSettings(port=0, warn_every_s=3600.0))
    server.bind()
    ready.put({"endpoint": server.endpoint, "where": where, "threads": torch.get_num_threads(),
               "device": str(policy.device)})
    server.serve(lambda: False)


def percentiles(ms: np.ndarray) -> str:
    return f"p50 {np.percentile(ms, 50):8.3f} ms   p99 {np.percentile(ms, 99):8.3f} ms   max {ms.max():8.3f} ms"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--experiment", default="table2_paper", help="whose sizes (model, image, rates) to serve")
    p.add_argument("--checkpoint", default=None, help="serve this checkpoint instead of an untrained model")
    p.add_argument("--cameras", nargs="+", default=["overhead", "gripper"], help="camera names (untrained model)")
    p.add_argument("--device", default="cpu", help="cpu or cuda")
    p.add_argument("--calls", type=int, default=MIN_CALLS)
    p.add_argument("--warmup", type=int, default=50)
    p.add_argument("--threads", type=int, default=1, help="the server's torch threads")
    p.add_argument("--server-cpu", type=int, default=0, help="core the server is pinned to (-1: unpinned)")
    p.add_argument("--client-cpu", type=int, default=None,
                   help="core the client is pinned to (default: another core than the server's when there is one; "
                        "-1: unpinned)")
    p.add_argument("--smoke", action="store_true", help="allow fewer calls, to check the script (no measurement)")
    p.add_argument("overrides", nargs="*", help="more config overrides (e.g. model.chunk_size=50)")
    args = p.parse_args(argv)
    if args.calls < MIN_CALLS and not args.smoke:
        p.error(f"--calls must be >= {MIN_CALLS} for a measurement (or pass --smoke to check the script)")
    if args.calls < 1 or args.warmup < 0 or args.threads < 1:
        p.error("--calls >= 1, --warmup >= 0 and --threads >= 1")
    args.server_cpu = None if args.server_cpu == -1 else args.server_cpu
    n_cpu = os.cpu_count() or 1
    if args.client_cpu is None:
        args.client_cpu = next((c for c in range(n_cpu) if c != args.server_cpu), None) if n_cpu > 1 else None
    elif args.client_cpu == -1:
        args.client_cpu = None

    ctx = mp.get_context("spawn")
    ready = ctx.Queue()
    proc = ctx.Process(target=serve, args=(args, ready), daemon=True)
    proc.start()
    try:
        info = ready.get(timeout=600)
        client_where = _pin(args.client_cpu)
        from dabi_exp.deploy.client import PolicyClient

        with PolicyClient(info["endpoint"], timeout_s=60.0) as client:
            spec, execution = client.hello()
            client.reset("bench", spec.robot_hz, spec.camera_hz)
            rng = np.random.default_rng(0)
            h, w = spec.image_shape
            images = {c: rng.integers(0, 256, (h, w, 3), dtype=np.uint8) for c in spec.camera_names}
            state = rng.standard_normal(spec.state_dim).astype(np.float32) * 0.01
            period = spec.period_s
            rtt, server_ms = [], []
            for k in range(args.warmup + args.calls):
                t = k * period  # the robot clock: one camera period per call
                frames = {c: (t, img) for c, img in images.items()}
                t0 = time.perf_counter()
                _, reply = client.step("bench", k, t, state, frames)
                dt = 1e3 * (time.perf_counter() - t0)
                if k >= args.warmup:
                    rtt.append(dt)
                    server_ms.append(float(reply["server_ms"]))
        rtt_a, srv_a = np.asarray(rtt), np.asarray(server_ms)
        period_ms = 1e3 * period
        print(f"policy: {args.checkpoint or f'untrained, experiment={args.experiment}'}; cameras "
              f"{list(spec.camera_names)} at {h}x{w}, chunk {spec.chunk_size}, execution {execution}")
        print(f"server: {info['device']}, {info['threads']} torch thread(s), {info['where']}; client: {client_where}; "
              f"{args.calls} calls after {args.warmup} warm-up, camera period {period_ms:.2f} ms")
        if args.smoke:
            print("SMOKE RUN: too few calls for a measurement; the numbers below only show the script works")
        print(f"round trip (robot's view): {percentiles(rtt_a)}")
        print(f"server time (in the server): {percentiles(srv_a)}")
        print(f"missed periods: {100.0 * float(np.mean(rtt_a > period_ms)):.3f} % of calls "
              f"(round trip > {period_ms:.2f} ms); server time alone: {100.0 * float(np.mean(srv_a > period_ms)):.3f} %")
    finally:
        proc.terminate()
        proc.join(timeout=10)
    return 0


if __name__ == "__main__":
    sys.exit(main())
