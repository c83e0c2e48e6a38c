"""Per-trial records of an evaluation in progress, so a killed evaluation reruns only what it lacks.

``<out_dir>/trials/`` holds ``journal.json`` (a fingerprint of what the rollouts depend on: what the
actions come from (the checkpoint's SHA-256, or the replayed demos' digest for the blind replay),
method, seed, task, the env's source config and the ``eval`` config) and one
file per finished trial, each written atomically the moment the trial ends. A rerun with the same
fingerprint loads those trials and rolls out only the others; trials are independent (each one's
world is rebuilt from its seed), so the final ``results.json`` equals an uninterrupted one,
wall-clock fields aside. A different fingerprint (another checkpoint, other eval settings) discards
the directory, saying so. When ``results.json`` is written the directory is removed.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
from pathlib import Path
from typing import Any

from dabi_exp.util.atomic_io import atomic_write_text

log = logging.getLogger(__name__)
JOURNAL_DIR, JOURNAL_FILE, FORMAT = "trials", "journal.json", "dabi-trials/1"


def fingerprint(parts: dict[str, Any]) -> str:
    text = json.dumps(parts, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def open_journal(out_dir: str | Path, actions_from: dict[str, Any], source_cfg, eval_cfg,
                 n_trials: int) -> tuple["TrialJournal", dict[int, dict]]:
    """The journal of the evaluation that writes ``out_dir/results.json``, started, and the trials
    it already holds (by index in the evaluation set). ``actions_from`` names what the actions come
    from and the method, seed and task; the source and eval configs complete the fingerprint."""
    from omegaconf import OmegaConf

    def plain(c):
        return OmegaConf.to_container(c, resolve=True) if OmegaConf.is_config(c) else c

    # what the rollouts depend on; video_trials only adds files, device/envs change rounding
    ev = {k: v for k, v in plain(eval_cfg).items() if k != "video_trials"}
    journal = TrialJournal(out_dir, fingerprint({**actions_from, "source": plain(source_cfg), "eval": ev}))
    finished = journal.load()
    if finished:
        log.info("Evaluation: %d of %d trials already finished in %s; rolling out the other %d",
                 len(finished), n_trials, journal.dir, n_trials - len(finished))
    journal.start()
    return journal, finished


def _name(index: int, obj: str, trial: int) -> str:
    return f"{index:05d}_{obj}_t{trial}.json"


class TrialJournal:
    def __init__(self, out_dir: str | Path, key: str):
        self.dir = Path(out_dir) / JOURNAL_DIR
        self.key = key

    def load(self) -> dict[int, dict]:
        """Finished trials of this same evaluation, by their index in the evaluation set."""
        head = self.dir / JOURNAL_FILE
        if not head.is_file():
            return {}
        try:
            meta = json.loads(head.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as e:
            log.warning("%s: unreadable (%s); its trials are discarded and rolled out again", head, e)
            self.clear()
            return {}
        if meta.get("format") != FORMAT or meta.get("key") != self.key:
            n = len(list(self.dir.glob("0*.json")))
            log.warning("%s: %d finished trial(s) of another evaluation (other checkpoint or settings) "
                        "discarded", self.dir, n)
            self.clear()
            return {}
        done = {}
        for path in sorted(self.dir.glob("0*.json")):
            try:
                entry = json.loads(path.read_text(encoding="utf-8"))
                done[int(entry["index"])] = entry
            except (OSError, ValueError, KeyError, TypeError) as e:  # written atomically: only a foreign file
                log.warning("%s: unreadable trial record (%s); rolled out again", path, e)
        return done

    def start(self) -> None:
        atomic_write_text(self.dir / JOURNAL_FILE, json.dumps({"format": FORMAT, "key": self.key}) + "\n")

    def write(self, index: int, obj: str, trial: int, record: dict, inference_ms: list[float]) -> None:
        entry = {"index": index, "object": obj, "trial": trial, "record": record,
                 "inference_ms": [round(float(v), 4) for v in inference_ms]}
        atomic_write_text(self.dir / _name(index, obj, trial), json.dumps(entry) + "\n")

    def clear(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)
