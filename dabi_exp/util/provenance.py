"""What produced a number: code version, torch version, thread count, the CPU's SIMD capability
(kept in checkpoints and every results.json).

At a fixed thread count training and rollouts are bit-reproducible; a different torch thread
count splits float reductions differently and trains different weights. ``threads: auto`` gives
cores / parallel jobs, so the same command on another machine is another experiment unless the
thread count is pinned: it is recorded here so a table can say which.
"""

from __future__ import annotations

import functools
import platform
import subprocess
from pathlib import Path

import dabi_exp


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """``git describe --always --dirty`` of the package's checkout, else the package version."""
    root = Path(dabi_exp.__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty", "--tags"],
                             capture_output=True, text=True, timeout=10, check=True)
        described = out.stdout.strip()
        if described:
            return f"{dabi_exp.__version__}+git.{described}"
    except (OSError, subprocess.SubprocessError):
        pass
    return dabi_exp.__version__


def provenance() -> dict:
    import torch

    # cpu_capability: the SIMD kernels torch dispatches to (e.g. AVX2, AVX512). Float sums round
    # differently across them, so numbers are bit-reproducible only at the same capability and
    # thread count; across capabilities they agree in distribution only.
    return {"code_version": code_version(), "torch": str(torch.__version__),  # a TorchVersion would not load with weights_only
            "threads": int(torch.get_num_threads()), "python": platform.python_version(),
            "cpu_capability": str(torch.backends.cpu.get_cpu_capability())}
