"""Generated recordings carry a manifest that every reuse verifies; damage is re-recorded."""

import logging
import shutil

import numpy as np
import pytest

from dabi_exp.data.datamodule import split_episodes
from dabi_exp.source import prepare_recordings
from dabi_exp.source.manifest import manifest_problem
from dabi_exp.source.synthetic import write_synthetic_dataset

from test_prepare_recordings import tiny_sim_cfg


@pytest.fixture
def recorder(monkeypatch):
    """The sim recorder replaced by a fast synthetic one that counts its calls."""
    import dabi_exp.tasks.put_in_drawer.recorder as rec

    calls = []

    def fake(source_cfg, root, progress=True):
        calls.append(root)
        write_synthetic_dataset(root, n_episodes=2, duration=0.3, image_shape=(8, 12))

    monkeypatch.setattr(rec, "record_sim_dataset", fake)
    return calls


def _damage(root, how):
    cam = root / "episode_0000" / "cameras" / "overhead"
    if how == "frames_npy_same_size":
        npy = cam / ".cache" / "frames.npy"
        data = bytearray(npy.read_bytes())
        data[-100:] = bytes(100)  # same size, other pixels
        npy.write_bytes(bytes(data))
    elif how == "episode_deleted":
        shutil.rmtree(root / "episode_0001")
    elif how == "corrupt_png":
        (cam / "000003.png").write_bytes(b"\x89PNG garbage")
    elif how == "manifest_deleted":
        (root / "manifest.json").unlink()


def test_reuse_verifies_the_manifest(tmp_path, recorder):
    root = prepare_recordings(tiny_sim_cfg(), tmp_path, progress=False)
    assert (root / "manifest.json").is_file() and manifest_problem(root) is None
    assert prepare_recordings(tiny_sim_cfg(), tmp_path, progress=False) == root
    assert len(recorder) == 1


@pytest.mark.parametrize("how,problem", [
    ("frames_npy_same_size", "frames.npy changed since it was recorded"),
    ("episode_deleted", "has 1 episode directories, its manifest lists 2"),
    ("corrupt_png", "000003.png has 12 bytes"),
    ("manifest_deleted", "manifest.json is missing"),
])
def test_damaged_recordings_are_recorded_again(tmp_path, recorder, caplog, how, problem):
    root = prepare_recordings(tiny_sim_cfg(), tmp_path, progress=False)
    clean = np.array(np.load(root / "episode_0000/cameras/overhead/.cache/frames.npy"))
    _damage(root, how)
    assert problem in manifest_problem(root)
    with caplog.at_level(logging.WARNING):
        assert prepare_recordings(tiny_sim_cfg(), tmp_path, progress=False) == root
    assert "do not match their manifest" in caplog.text and problem in caplog.text
    assert len(recorder) == 2 and manifest_problem(root) is None
    np.testing.assert_array_equal(np.load(root / "episode_0000/cameras/overhead/.cache/frames.npy"), clean)
    assert not [p for p in root.parent.iterdir() if "damaged" in p.name]


def test_too_few_episodes_for_validation_is_said(caplog):
    with caplog.at_level(logging.WARNING):
        assert split_episodes(1, 0.5, 0) == ([0], [])
    assert "data.val_fraction=0.5 but there are 1 episode(s)" in caplog.text
