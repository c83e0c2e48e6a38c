"""A ``dabi_exp.serve`` process started and stopped from Python (hardware-in-the-loop evaluation,
the real-trial app, tests and the latency benchmark): it waits for the ``serving`` line and
always ends the process (SIGTERM, then SIGKILL)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

SERVING = re.compile(r"serving (tcp://\S+)")


class ServerProcess:
    def __init__(self, checkpoint: str | Path, log_path: str | Path, overrides: list[str] = (),
                 start_timeout_s: float = 300.0) -> None:
        self.checkpoint, self.log_path = Path(checkpoint), Path(log_path)
        self.overrides, self.start_timeout_s = list(overrides), float(start_timeout_s)
        self.proc: subprocess.Popen | None = None
        self.endpoint: str | None = None

    def start(self) -> str:
        """Start the server on a free port of 127.0.0.1 and return its endpoint."""
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        run_dir = self.log_path.parent / f".{self.log_path.stem}_hydra"
        cmd = [sys.executable, "-m", "dabi_exp.serve", f"checkpoint={self.checkpoint}", "serve.host=127.0.0.1",
               "serve.port=0", f"hydra.run.dir={run_dir}", "hydra.output_subdir=null", *self.overrides]
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        root = str(Path(__file__).resolve().parents[2])  # this checkout's dabi_exp, not another install's
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        with open(self.log_path, "wb") as log:
            self.proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
        deadline = time.monotonic() + self.start_timeout_s
        while time.monotonic() < deadline:
            text = self.log_path.read_text(errors="replace")
            found = SERVING.search(text)
            if found:
                self.endpoint = found.group(1)
                return self.endpoint
            if self.proc.poll() is not None:
                raise RuntimeError(f"the policy server exited with status {self.proc.returncode} before serving; "
                                   f"its log ({self.log_path}) ends:\n{text[-2000:]}")
            time.sleep(0.05)
        self.stop()
        raise RuntimeError(f"the policy server did not print 'serving' within {self.start_timeout_s:g} s "
                           f"(log: {self.log_path})")

    def kill(self) -> None:
        """SIGKILL, as a crash would end it (fault tests)."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=30)

    def stop(self, timeout_s: float = 15.0) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=30)

    def __enter__(self) -> ServerProcess:  # noqa: PYI034
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
