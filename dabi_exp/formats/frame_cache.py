"""Decoded camera frames cached as a uint8 ``.npy`` memmap beside the frame files.

The recording format (:mod:`dabi_exp.formats.recording`) decides which files hold a camera's frames and
how to decode them; this module only keeps the decoded array next to them, keyed by the files'
names, sizes and modification times, so a changed recording is decoded again and an unchanged one
is read by index at memory speed. Read-only recordings get their cache under ``$DABI_CACHE``.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from dabi_exp.util.atomic_io import atomic_file, atomic_write_text

CACHE_DIRNAME = ".cache"


def _fingerprint(files: list[Path]) -> str:
    """Key of the source files: names, sizes and modification times (cheap, no reading)."""
    h = hashlib.sha256()
    for f in files:
        st = f.stat()
        h.update(f"{f.name}:{st.st_size}:{st.st_mtime_ns};".encode())
    return h.hexdigest()


def cache_paths(cam_dir: Path) -> tuple[Path, Path]:
    """The cached array and its key file (fingerprint, shape) of the camera directory ``cam_dir``."""
    cache = cam_dir / CACHE_DIRNAME
    if not os.access(cam_dir, os.W_OK):  # read-only recordings: cache in the user's cache dir
        key = hashlib.sha256(str(cam_dir.resolve()).encode()).hexdigest()[:16]
        base = Path(os.environ.get("DABI_CACHE", Path.home() / ".cache" / "dabi_exp"))
        cache = base / "frames" / key
    return cache / "frames.npy", cache / "frames.json"


def write_frame_cache(cam_dir: Path, files: list[Path], frames: np.ndarray) -> None:
    """Cache ``frames`` (uint8[F, H, W, 3]) decoded from ``files``, atomically (temp file, fsync,
    rename), so concurrent readers see the old cache or the new one, never half of one."""
    npy, key_file = cache_paths(cam_dir)
    npy.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(npy, prefix=".frames.", suffix=".npy") as f:
        np.save(f, np.ascontiguousarray(frames, dtype=np.uint8))
    atomic_write_text(key_file, json.dumps({"fingerprint": _fingerprint(files),
                                             "shape": list(frames.shape)}))


def cached_frames(cam_dir: Path, files: list[Path], n: int, decode: Callable[[], np.ndarray]) -> np.memmap:
    """The frames of ``files`` (``n`` of them) as a read-only memmap: from the cache when it is
    fresh, else ``decode()`` them and cache the result first."""
    npy, key_file = cache_paths(cam_dir)
    key = _fingerprint(files)
    if npy.is_file() and key_file.is_file():
        try:
            cached = json.loads(key_file.read_text())
            if cached.get("fingerprint") == key:
                frames = np.load(npy, mmap_mode="r")
                if list(frames.shape) == cached.get("shape") and frames.shape[0] == n:
                    return frames
        except (ValueError, OSError):
            pass  # a corrupt cache is rebuilt below
    write_frame_cache(cam_dir, files, decode())
    return np.load(npy, mmap_mode="r")
