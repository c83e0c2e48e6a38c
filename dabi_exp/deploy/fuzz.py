"""Fuzz a policy server: ``n`` messages that are each not a valid request (random bytes, truncated
or non-map msgpack, and valid step requests with one invalidating mutation: a missing field, a
value of the wrong kind, a wrong dtype or shape, NaN, a stale or future stamp, an unknown camera,
an unknown session or type), each sent and its reply awaited. Every one must get an error reply
and the server must still serve a valid step afterwards.

``python -m dabi_exp.deploy.fuzz ENDPOINT [-n 10000] [--seed 0]`` against a running server
(``dabi-serve``), or ``--checkpoint PATH`` to start one on a free port for the run.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time

import numpy as np

from .protocol import PolicySpec, encode_array, observation_message, pack, unpack

SESSION = "fuzz"


def _valid_step(spec: PolicySpec, t: float) -> dict:
    frames = {c: (t, np.full((*spec.image_shape, 3), 128, np.uint8)) for c in spec.camera_names}
    return {"type": "step", "session": SESSION, "seq": 0,
            **observation_message(t, np.zeros(spec.state_dim, np.float32), frames)}


def _junk(rng) -> object:
    """A value of a random kind (never a valid array map, never a finite float)."""
    kinds = [lambda: "x" * int(rng.integers(0, 40)), lambda: None, lambda: [1, 2, 3], lambda: b"\x00\x01",
             lambda: True, lambda: {"a": 1}, lambda: float("nan"), lambda: -float("inf")]
    return kinds[int(rng.integers(len(kinds)))]()


def _mutations(spec: PolicySpec):
    cams = list(spec.camera_names)

    def at(msg, path):
        node = msg
        for key in path[:-1]:
            node = node[key]
        return node, path[-1]

    arrays = [("state", "data")] + [("cameras", c, "data") for c in cams]
    stamps = [("state", "t")] + [("cameras", c, "t") for c in cams]
    required = [("type",), ("session",), ("state",), ("cameras",), ("state", "t"), ("state", "data")] + \
        [("cameras", c) for c in cams] + [p for a in arrays for p in [(*a, "dtype"), (*a, "shape"), (*a, "data")]]

    def drop(msg, rng):
        node, key = at(msg, required[int(rng.integers(len(required)))])
        del node[key]

    def junk_value(msg, rng):
        path = (stamps + arrays + [("state",), ("cameras",), ("session",)])[int(rng.integers(len(stamps) + len(arrays)
                                                                                            + 3))]
        node, key = at(msg, path)
        value = _junk(rng)
        if path == ("session",) and isinstance(value, str) and value:
            value = ""  # any other non-empty name is a session that was never reset: also refused
        node[key] = value

    def wrong_dtype(msg, rng):
        node, key = at(msg, arrays[int(rng.integers(len(arrays)))])
        node[key]["dtype"] = ["float64", "int32", "uint16", "f2", "object", "float32x"][int(rng.integers(6))]

    def wrong_shape(msg, rng):
        node, key = at(msg, arrays[int(rng.integers(len(arrays)))])
        shape = list(node[key]["shape"])
        i = int(rng.integers(len(shape)))
        shape[i] += int(rng.choice([-1, 1, 7]))
        node[key]["shape"] = shape

    def wrong_bytes(msg, rng):
        node, key = at(msg, arrays[int(rng.integers(len(arrays)))])
        data = node[key]["data"]
        node[key]["data"] = data[: int(rng.integers(len(data)))] if rng.random() < 0.5 else data + b"\x00"

    def nan_state(msg, rng):
        vec = np.zeros(spec.state_dim, np.float32)
        vec[int(rng.integers(spec.state_dim))] = [np.nan, np.inf, -np.inf][int(rng.integers(3))]
        msg["state"]["data"] = encode_array(vec)

    def bad_stamp(msg, rng):
        cam = cams[int(rng.integers(len(cams)))] if cams else None
        choice = int(rng.integers(3 if cam else 1))
        if choice == 0:
            msg["state"]["t"] = [float("nan"), float("inf")][int(rng.integers(2))]
        elif choice == 1:
            msg["cameras"][cam]["t"] = msg["state"]["t"] - 1.0 - float(rng.random())  # stale
        else:
            msg["cameras"][cam]["t"] = msg["state"]["t"] + 1.0 + float(rng.random())  # from the future

    def unknown_camera(msg, rng):
        msg["cameras"][f"cam{int(rng.integers(1000))}"] = {"t": msg["state"]["t"], "data": encode_array(
            np.zeros((*spec.image_shape, 3), np.uint8))}

    def unknown_session(msg, rng):
        msg["session"] = f"never-reset-{int(rng.integers(1 << 30))}"

    def unknown_type(msg, rng):
        msg["type"] = ["", "Step", "steps", "reset ", "shutdown", 42, None][int(rng.integers(7))]

    return [drop, junk_value, wrong_dtype, wrong_shape, wrong_bytes, nan_state, bad_stamp, unknown_camera,
            unknown_session, unknown_type]


def fuzzed_payloads(spec: PolicySpec, n: int, seed: int = 0, t: float = 1.0):
    """``n`` byte strings, none of them a valid request, for a server whose session ``fuzz`` last
    stepped before ``t`` (the base step's stamp)."""
    rng = np.random.default_rng(seed)
    base = _valid_step(spec, t)
    packed = pack(base)
    mutations = _mutations(spec)
    for _ in range(n):
        r = rng.random()
        if r < 0.15:  # random bytes (not one valid request among them: no msgpack map names a request type)
            yield bytes(rng.integers(0, 256, int(rng.integers(0, 200)), dtype=np.uint8))
        elif r < 0.25:  # a valid request cut short
            yield packed[: int(rng.integers(0, len(packed)))]
        elif r < 0.32:  # msgpack, but no map
            yield pack(_junk(rng)) if rng.random() < 0.5 else pack([1, {"type": "step"}])
        else:
            msg = copy.deepcopy(base)
            for _ in range(1 + int(rng.integers(2))):  # one or two invalidating mutations
                try:
                    mutations[int(rng.integers(len(mutations)))](msg, rng)
                except (KeyError, TypeError, IndexError, AttributeError, ValueError):
                    pass  # the first one already broke what the second would change: invalid either way
            msg["id"] = int(rng.integers(1 << 31))
            yield pack(msg)


def fuzz_server(endpoint: str, n: int = 10_000, seed: int = 0, timeout_s: float = 5.0) -> dict:
    """Send ``n`` fuzzed messages to ``endpoint``, one at a time; count the error replies (every
    message must get one) and check that a valid step is still served at the end."""
    import zmq

    from .client import PolicyClient

    with PolicyClient(endpoint, timeout_s=timeout_s) as client:
        spec, _ = client.hello()
        client.reset(SESSION, spec.robot_hz, spec.camera_hz)
        client.step(SESSION, 0, 0.5, np.zeros(spec.state_dim, np.float32),
                    {c: (0.5, np.full((*spec.image_shape, 3), 128, np.uint8)) for c in spec.camera_names})
        ctx = zmq.Context()
        sock = ctx.socket(zmq.DEALER)
        sock.setsockopt(zmq.LINGER, 0)
        sock.connect(endpoint)
        counts = {"sent": 0, "error_replies": 0, "ok_replies": 0, "no_reply": 0, "codes": {}}
        t0 = time.perf_counter()
        try:
            for payload in fuzzed_payloads(spec, n, seed, t=1.0):
                sock.send(payload)
                counts["sent"] += 1
                if not sock.poll(int(1e3 * timeout_s)):
                    counts["no_reply"] += 1
                    break  # the server is gone or stuck: the report says so
                reply = unpack(sock.recv_multipart()[-1])
                if reply.get("ok"):
                    counts["ok_replies"] += 1
                else:
                    counts["error_replies"] += 1
                    code = str(reply.get("error"))
                    counts["codes"][code] = counts["codes"].get(code, 0) + 1
        finally:
            sock.close(0)
            ctx.term()
        counts["seconds"] = round(time.perf_counter() - t0, 2)
        try:  # the session is as the fuzz left it: one period after the base step's stamp
            client.step(SESSION, 1, 1.0, np.zeros(spec.state_dim, np.float32),
                        {c: (1.0, np.full((*spec.image_shape, 3), 128, np.uint8)) for c in spec.camera_names})
            counts["server_alive"] = True
        except Exception as e:  # noqa: BLE001 - reported, not raised
            counts["server_alive"] = False
            counts["after"] = f"{type(e).__name__}: {e}"
    return counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("endpoint", nargs="?", help="tcp://HOST:PORT of a running server")
    ap.add_argument("--checkpoint", help="start a server for this checkpoint instead")
    ap.add_argument("-n", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if bool(args.endpoint) == bool(args.checkpoint):
        ap.error("give an ENDPOINT or --checkpoint")
    server = None
    if args.checkpoint:
        import tempfile
        from pathlib import Path

        from .server_process import ServerProcess

        server = ServerProcess(args.checkpoint, Path(tempfile.mkdtemp(prefix="fuzz_")) / "server.log",
                               ["threads=1"])
        args.endpoint = server.start()
    try:
        report = fuzz_server(args.endpoint, args.n, args.seed)
        if server is not None:
            report["server_process_alive"] = server.proc.poll() is None
    finally:
        if server is not None:
            server.stop()
    print(json.dumps(report, indent=1))
    good = report["error_replies"] == args.n and report["server_alive"]
    return 0 if good else 1


if __name__ == "__main__":
    sys.exit(main())
