"""Checkpoints that survive a kill: atomic saves, verified resume, leftovers cleaned.

Lightning's own save writes through an fsspec transaction whose temp file lives in ``$TMPDIR``;
when that is another file system (as on clusters) the final step is a copy, and a kill during it
leaves a 0-byte ``last.ckpt`` that every later ``resume`` dies on. Here the temp file is in the
checkpoint's own directory, fsynced, then renamed over the old file (atomic on POSIX), so a
reader sees the old checkpoint or the new one, never a torn one.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import torch
from lightning.fabric.plugins.io.torch_io import TorchCheckpointIO

from dabi_exp.atomic_io import atomic_file

log = logging.getLogger(__name__)

TMP_PREFIX, TMP_SUFFIX = ".ckpt-", ".tmp"
# keys a resumable Lightning checkpoint written by train_policy holds
RESUME_KEYS = ("state_dict", "global_step", "loops", "optimizer_states")


def atomic_torch_save(obj: Any, path: str | Path) -> Path:
    path = Path(path)
    with atomic_file(path, prefix=TMP_PREFIX + path.name + ".", suffix=TMP_SUFFIX) as f:
        torch.save(obj, f)
    return path


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning checkpoint IO whose saves are atomic in the checkpoint's own directory."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path, storage_options: Any | None = None) -> None:
        if storage_options is not None:
            raise TypeError("AtomicCheckpointIO does not take storage_options")
        atomic_torch_save(checkpoint, path)


class ProvenanceCallback(pl.Callback):
    """Store what trained the weights (code/torch version, thread count) in every checkpoint."""

    def on_save_checkpoint(self, trainer, pl_module, checkpoint: dict[str, Any]) -> None:
        from dabi_exp.provenance import provenance

        checkpoint["provenance"] = provenance()


def clean_leftovers(ckpt_dir: str | Path) -> list[Path]:
    """Remove temp files an interrupted save left in ``ckpt_dir``; returns what was removed."""
    ckpt_dir = Path(ckpt_dir)
    removed = []
    if ckpt_dir.is_dir():
        for p in ckpt_dir.glob(f"{TMP_PREFIX}*{TMP_SUFFIX}"):
            p.unlink(missing_ok=True)
            removed.append(p)
    if removed:
        log.warning("Removed %d temp file(s) of an interrupted checkpoint save in %s", len(removed), ckpt_dir)
    return removed


def checkpoint_problem(path: Path) -> str | None:
    """None if ``path`` is a complete, resumable checkpoint, else what is wrong with it."""
    try:
        if path.stat().st_size == 0:
            return "empty file (0 bytes)"
        ckpt = torch.load(path, map_location="cpu", weights_only=True, mmap=True)
    except Exception as e:  # noqa: BLE001 - any unreadable file is just "not intact"
        return f"unreadable ({type(e).__name__}: {e})"
    if not isinstance(ckpt, dict):
        return f"not a checkpoint (a {type(ckpt).__name__})"
    missing = [k for k in RESUME_KEYS if k not in ckpt]
    if missing:
        return f"not resumable (no {', '.join(missing)})"
    return None


def _step(path: Path) -> int:
    try:
        return int(torch.load(path, map_location="cpu", weights_only=True, mmap=True)["global_step"])
    except Exception:  # noqa: BLE001
        return -1


def pick_resume_checkpoint(ckpt_dir: str | Path, preferred: str = "last.ckpt") -> Path | None:
    """The checkpoint to resume from: ``preferred`` when intact, else the intact checkpoint with
    the most steps (saying so); None when there is none. Never raises for a bad file."""
    ckpt_dir = Path(ckpt_dir)
    if not ckpt_dir.is_dir():
        return None
    first = ckpt_dir / preferred
    candidates = [first] if first.is_file() else []
    others = [p for p in ckpt_dir.glob("*.ckpt") if p != first and not p.name.startswith(".")]
    bad: list[str] = []
    if candidates:
        problem = checkpoint_problem(first)
        if problem is None:
            return first
        bad.append(f"{first.name}: {problem}")
    intact = []
    for p in others:
        problem = checkpoint_problem(p)
        if problem is None:
            intact.append((_step(p), p.stat().st_mtime, p))
        else:
            bad.append(f"{p.name}: {problem}")
    if intact:
        step, _, best = max(intact)
        log.warning("Resume: %s; resuming from the newest intact checkpoint %s (step %d) instead",
                    "; ".join(bad) if bad else f"no {preferred}", best, step)
        return best
    if bad:
        log.warning("Resume: no intact checkpoint in %s (%s); training starts from step 0",
                    ckpt_dir, "; ".join(bad))
    return None
