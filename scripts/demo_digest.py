"""Record a few demos of a sim task with the installed code and print the SHA-256 of every file
they wrote: run it before and after a change to the sim (same arguments) and compare the lines.

    python scripts/demo_digest.py                      # Put-in-Drawer, source=sim_seeing
    python scripts/demo_digest.py task=wipe source=sim_wipe
    python scripts/demo_digest.py source.demos_per_object=2 source.objects=[foam_ball]

Any config override is accepted; by default one demo each of three objects (two trained, one
untrained), recorded on one process. The last line is the digest of all the files together
(decoded-frame caches left out: their keys hold file times).
"""

from __future__ import annotations

import hashlib
import sys
import tempfile
from pathlib import Path

from hydra import compose, initialize_config_dir


def main(overrides: list[str]) -> str:
    from dabi_exp.tasks.seam import Task
    from dabi_exp.util.config_dir import CONF_DIR

    defaults = {"task": "put_in_drawer", "source": "sim_seeing", "source.demos_per_object": "1"}
    given = {o.split("=", 1)[0].lstrip("+") for o in overrides}
    chosen = [f"{k}={v}" for k, v in defaults.items() if k not in given] + list(overrides)
    with initialize_config_dir(str(CONF_DIR), version_base=None):
        cfg = compose("config", overrides=chosen)
    task = Task.from_cfg(cfg.task)
    if "source.objects" not in given:
        names = task.object_names
        trained = [n for n in names if task.objects[n].trained][:2]
        untrained = [n for n in names if not task.objects[n].trained][:1]
        cfg.source.objects = trained + untrained
    print(f"# task={task.name} {' '.join(chosen)} objects={list(cfg.source.objects)}")
    total = hashlib.sha256()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "demos"
        task.record_demos(cfg.source, out, progress=False)
        # .cache/ holds decoded frames keyed by the files' mtimes (formats/frame_cache.py): a cache
        # of the demo, not the demo
        for path in sorted(p for p in out.rglob("*") if p.is_file() and ".cache" not in p.parts):
            digest = hashlib.sha256(path.read_bytes()).hexdigest()
            total.update(f"{path.relative_to(out)} {digest}\n".encode())
            print(f"{digest}  {path.relative_to(out)}")
    print(f"{total.hexdigest()}  ALL")
    return total.hexdigest()


if __name__ == "__main__":
    main(sys.argv[1:])
