"""Same command, seed and thread count -> the same results.json (wall-clock fields aside).

Two real smoke runs (record once, train, roll out) in separate run dirs; slow.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from dabi_exp.formats.results import without_wall_clock

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_a_smoke_run_twice_gives_identical_results(tmp_path):
    env = {**os.environ, "DABI_CACHE": str(tmp_path / "cache"), "OMP_NUM_THREADS": "1"}
    results = []
    for name in ("a", "b"):
        run = tmp_path / name
        cmd = [sys.executable, "-m", "dabi_exp.train", "experiment=table2_smoke", "augment=dabi", "threads=1",
               "eval.objects=[foam_ball,bottle_cap]", "eval.max_seconds=2", f"hydra.run.dir={run}"]
        proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
        results.append(json.loads((run / "eval" / "results.json").read_text()))
    a, b = results
    assert a["provenance"]["threads"] == 1 and a["provenance"]["training"]["threads"] == 1
    assert a["provenance"]["torch"] and a["provenance"]["code_version"]
    assert without_wall_clock(a) == without_wall_clock(b)
