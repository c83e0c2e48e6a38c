"""A generated dataset's manifest: episode count, and size + SHA-256 of every file in it.

The recording cache is shared by every job of every sweep, so it must not be trusted blindly: a
``frames.npy`` overwritten at the same size, a deleted episode or a corrupt PNG would otherwise be
trained on (or fail every later run). The manifest is written when the dataset is generated and
checked on every reuse; :func:`manifest_problem` says what no longer matches.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from dabi_exp.util.atomic_io import atomic_write_text

MANIFEST_NAME = "manifest.json"
VERSION = 1


def _sha256(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def _files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.is_file() and p.name != MANIFEST_NAME
                  and not p.name.endswith(".lock") and not p.name.endswith(".tmp"))


def write_manifest(root: str | Path) -> Path:
    """Describe every file now under ``root`` (frame caches included) in ``root/manifest.json``."""
    from dabi_exp.formats.recording import episode_dirs

    root = Path(root)
    files = {p.relative_to(root).as_posix(): {"size": p.stat().st_size, "sha256": _sha256(p)}
             for p in _files(root)}
    manifest = {"version": VERSION, "episodes": len(episode_dirs(root)), "files": files}
    return atomic_write_text(root / MANIFEST_NAME, json.dumps(manifest, indent=1, sort_keys=True) + "\n")


def manifest_problem(root: str | Path) -> str | None:
    """None when ``root`` still matches its manifest, else the first mismatch found."""
    from dabi_exp.formats.recording import episode_dirs

    root = Path(root)
    path = root / MANIFEST_NAME
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
        files, episodes = manifest["files"], int(manifest["episodes"])
    except FileNotFoundError:
        return f"{path} is missing (recorded by an older version, or interrupted)"
    except (OSError, ValueError, KeyError, TypeError) as e:
        return f"{path} is unreadable ({type(e).__name__}: {e})"
    found = len(episode_dirs(root))
    if found != episodes:
        return f"{root} has {found} episode directories, its manifest lists {episodes}"
    for rel, want in files.items():  # sizes first: cheap, and catches most damage
        p = root / rel
        if not p.is_file():
            return f"{p} is missing"
        if p.stat().st_size != want["size"]:
            return f"{p} has {p.stat().st_size} bytes, the manifest says {want['size']}"
    for rel, want in files.items():
        if _sha256(root / rel) != want["sha256"]:
            return f"{root / rel} changed since it was recorded (SHA-256 differs from the manifest)"
    return None
