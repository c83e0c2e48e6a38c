"""Sources of demonstrations: real recordings on disk, or the PyBullet Put-in-Drawer sim."""

from dabi_exp.source.prepare import prepare_recordings, source_hash, source_kind

__all__ = ["prepare_recordings", "source_hash", "source_kind"]
