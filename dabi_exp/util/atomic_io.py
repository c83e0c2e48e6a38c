"""Atomic writes: a temp file (or directory) in the same directory, fsync, then a rename, so a
reader never sees (and a crashed writer never leaves) a half-written file or directory; with
concurrent file writers the last one wins."""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def publish_mode(path, directory: bool = False) -> None:
    """mkstemp/mkdtemp create private (0600/0700) entries; give the final file the mode a plain
    open() would (0666/0777 minus the umask), so tables and recordings are readable by others."""
    os.chmod(path, (0o777 if directory else 0o666) & ~_umask())


class DiskFullError(OSError):
    """The disk filled (ENOSPC/EDQUOT) while a file was written atomically: the previous file is
    intact, the temp file is removed, and the message names both."""


def _disk_full(e: BaseException, path: Path) -> DiskFullError | None:
    # a writer in C (torch.save's zip writer) may wrap the OSError of its file's write()
    seen = 0
    while e is not None and seen < 8 and not (isinstance(e, OSError) and e.errno in (errno.ENOSPC, errno.EDQUOT)):
        e, seen = e.__cause__ or e.__context__, seen + 1
    if e is None or isinstance(e, DiskFullError) or seen >= 8:
        return None
    return disk_full_error(e.errno, path)


def disk_full_error(code: int, path: Path) -> DiskFullError:
    before = "the previous file is intact" if Path(path).exists() else "no earlier version existed"
    return DiskFullError(code, f"no space left on the device while writing {path} ({before}, the partial "
                               f"temp file was removed): free space, then rerun the same command")


@contextmanager
def atomic_file(path, prefix: str | None = None, suffix: str = ".tmp"):
    """Yield a binary file object whose contents replace ``path`` when the block succeeds: a temp
    file in the same directory (``prefix`` defaults to ``.<name>.``), fsync, rename, then an fsync
    of the directory so the rename itself survives a crash. On any error the temp file is removed
    and ``path`` is left as it was; a full disk raises :class:`DiskFullError` naming ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}." if prefix is None else prefix, suffix=suffix,
                                   dir=path.parent)
    except OSError as e:
        raise (_disk_full(e, path) or e) from e
    try:
        publish_mode(tmp)
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as e:
        Path(tmp).unlink(missing_ok=True)
        full = _disk_full(e, path)
        if full is not None:
            raise full from e
        raise
    _fsync_dir(path.parent)


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_file`); with concurrent writers the
    last one wins."""
    with atomic_file(path) as f:
        f.write(data)
    return Path(path)


def atomic_write_text(path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def _fsync_tree(root: Path) -> None:
    """Flush every file and directory below ``root`` before a rename publishes ``root``, so it
    never exposes entries whose data is still only in the page cache. One sync(2) flushes the
    whole tree at once (an fsync per file took 100 s for the 20k frames of a 50-episode dataset
    here); where there is no sync(2), each file and directory is fsynced."""
    if hasattr(os, "sync"):
        os.sync()
        return
    for dirpath, _dirnames, filenames in os.walk(root, topdown=False):
        for name in filenames:
            fd = os.open(os.path.join(dirpath, name), os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        _fsync_dir(dirpath)


def _fsync_dir(path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # a platform without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def atomic_directory(path, replace: bool = False):
    """Build a directory in a sibling temp dir (yielded as a Path) and publish it at ``path`` by a
    rename when the block succeeds; on any error the temp dir is removed and ``path`` is left as
    it was. An existing ``path`` must be empty, unless ``replace=True`` (then it is removed just
    before the rename; a directory can't be renamed over a non-empty one)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    try:
        publish_mode(tmp, directory=True)
        yield tmp
        _fsync_tree(tmp)
        if path.exists():
            if replace:
                shutil.rmtree(path)
            else:
                path.rmdir()  # OSError when not empty: never silently drop someone's data
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
