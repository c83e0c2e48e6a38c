"""Checkpoints that survive a kill: atomic saves, SHA-256 sidecars, verified resume, leftovers cleaned.

Lightning's own save writes through an fsspec transaction whose temp file lives in ``$TMPDIR``;
when that is another file system (as on clusters) the final step is a copy, and a kill during it
leaves a 0-byte ``last.ckpt`` that every later ``resume`` dies on. Here the temp file is in the
checkpoint's own directory, fsynced, then renamed over the old file (atomic on POSIX), so a
reader sees the old checkpoint or the new one, never a torn one.

Every checkpoint ``x.ckpt`` has a sidecar ``x.ckpt.sha256`` (``sha256sum`` format, so
``sha256sum -c x.ckpt.sha256`` checks it by hand). A save writes the sidecar with the new hash
*and* the one it replaces before the rename, and the new hash alone after it, so a kill at any
point leaves a file that matches its sidecar; bytes flipped later (a bad disk, a bad copy) match
neither and are named as corrupt. A checkpoint without a sidecar (written before sidecars
existed) is accepted unverified, with a warning.
"""

from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import torch
from lightning.fabric.plugins.io.torch_io import TorchCheckpointIO

from dabi_exp.util.atomic_io import DiskFullError, _fsync_dir, atomic_file, atomic_write_text, disk_full_error

log = logging.getLogger(__name__)

TMP_PREFIX, TMP_SUFFIX = ".ckpt-", ".tmp"
SHA_SUFFIX = ".sha256"
# keys a resumable Lightning checkpoint written by train_policy holds
RESUME_KEYS = ("state_dict", "global_step", "loops", "optimizer_states")


def sidecar(path: str | Path) -> Path:
    path = Path(path)
    return path.with_name(path.name + SHA_SUFFIX)


def sha256_of(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def recorded_hashes(path: str | Path) -> list[str] | None:
    """The hashes ``path``'s sidecar accepts (None: no sidecar). Raises ValueError naming the
    sidecar when it is not in ``sha256sum`` format."""
    side = sidecar(path)
    try:
        text = side.read_text(encoding="ascii")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{side}: unreadable checksum sidecar ({e})") from None
    out = []
    for n, line in enumerate(text.splitlines(), 1):
        digest = line.split(" ", 1)[0].strip().lower()
        if len(digest) != 64 or any(c not in "0123456789abcdef" for c in digest):
            raise ValueError(f"{side}: line {n} is not '<sha256>  <name>': {line[:80]!r}")
        out.append(digest)
    return out


def verify_checksum(path: str | Path) -> str | None:
    """None if ``path`` matches its sidecar (or has none), else what is wrong, naming both files."""
    path = Path(path)
    try:
        accepted = recorded_hashes(path)
    except ValueError as e:
        return str(e)
    if accepted is None:
        return None
    actual = sha256_of(path)
    if actual not in accepted:
        return (f"corrupt: SHA-256 {actual[:12]}... does not match its sidecar {sidecar(path).name} "
                f"({accepted[0][:12]}...); same size or not, its bytes changed after it was written")
    return None


def _write_sidecar(path: Path, hashes: list[str]) -> None:
    atomic_write_text(sidecar(path), "".join(f"{h}  {path.name}\n" for h in hashes))


def publish(tmp: str | Path, path: str | Path) -> Path:
    """Rename the complete, fsynced ``tmp`` over ``path`` with its sidecar kept consistent at every
    instant (see the module docstring)."""
    tmp, path = Path(tmp), Path(path)
    new = sha256_of(tmp)
    old = recorded_hashes(path) if path.is_file() else None
    _write_sidecar(path, [new, *(old or [])[:1]])  # both: a kill before the rename keeps the old valid
    os.replace(tmp, path)
    _fsync_dir(path.parent)
    sidecar(tmp).unlink(missing_ok=True)
    _write_sidecar(path, [new])
    return path


def atomic_torch_save(obj: Any, path: str | Path) -> Path:
    """``torch.save`` to ``path`` atomically, with its SHA-256 sidecar; a full disk raises
    :class:`dabi_exp.util.atomic_io.DiskFullError` and leaves the previous checkpoint intact."""
    path = Path(path)
    # the temp file is written, fsynced and renamed onto a second temp name; publish() then puts
    # it in place with the sidecar (atomic_file alone would rename it straight onto `path`)
    staged = path.with_name(f"{TMP_PREFIX}{path.name}.staged{TMP_SUFFIX}")
    try:
        with atomic_file(staged, prefix=TMP_PREFIX + path.name + ".", suffix=TMP_SUFFIX) as f:
            torch.save(obj, f)
        return publish(staged, path)
    except DiskFullError as e:  # name the checkpoint, not its temp file or sidecar
        staged.unlink(missing_ok=True)
        raise disk_full_error(e.errno, path) from e


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning checkpoint IO whose saves are atomic in the checkpoint's own directory."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path, storage_options: Any | None = None) -> None:
        if storage_options is not None:
            raise TypeError("AtomicCheckpointIO does not take storage_options")
        atomic_torch_save(checkpoint, path)

    def remove_checkpoint(self, path) -> None:  # ModelCheckpoint dropping an older best-*.ckpt
        super().remove_checkpoint(path)
        sidecar(path).unlink(missing_ok=True)


class ProvenanceCallback(pl.Callback):
    """Store what trained the weights (code/torch version, thread count) in every checkpoint."""

    def on_fit_start(self, trainer, pl_module) -> None:
        from dabi_exp.util.provenance import code_version

        # the code that trains is the code at the start: the version is cached from here, so a
        # commit made while a long run trains does not relabel its checkpoints
        code_version()

    def on_save_checkpoint(self, trainer, pl_module, checkpoint: dict[str, Any]) -> None:
        from dabi_exp.util.provenance import provenance

        checkpoint["provenance"] = provenance()


def clean_leftovers(ckpt_dir: str | Path) -> list[Path]:
    """Remove temp files an interrupted save left in ``ckpt_dir``; returns what was removed."""
    ckpt_dir = Path(ckpt_dir)
    removed = []
    if ckpt_dir.is_dir():
        for pattern in (f"{TMP_PREFIX}*{TMP_SUFFIX}", f"{TMP_PREFIX}*{TMP_SUFFIX}{SHA_SUFFIX}"):
            for p in ckpt_dir.glob(pattern):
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
        corrupt = verify_checksum(path)
        if corrupt:
            return corrupt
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
            if not sidecar(first).is_file():
                log.warning("Resume: %s has no SHA-256 sidecar (written before checksums existed): "
                            "resuming from it unverified", first)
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
