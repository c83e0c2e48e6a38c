"""Round trip and every bad input of the recording loader (docs/design.md §3)."""

import shutil

import cv2
import numpy as np
import pytest
import yaml

from dabi_exp.formats.recording import (
    ROBOT_COLUMNS,
    CameraStream,
    Episode,
    RecordingError,
    load_dataset,
    load_episode,
    save_episode,
    write_dataset_info,
)
from dabi_exp.source.synthetic import synthetic_episode


def test_round_trip_is_exact(tmp_path):
    ep = synthetic_episode(duration=1.0, image_shape=(24, 32), seed=3)
    write_dataset_info(tmp_path)
    save_episode(ep, tmp_path / "episode_0000")
    back = load_episode(tmp_path / "episode_0000")
    np.testing.assert_array_equal(back.robot_t, ep.robot_t)
    np.testing.assert_array_equal(back.leader, ep.leader)
    np.testing.assert_array_equal(back.follower, ep.follower)
    assert back.leader.dtype == np.float32 and back.robot_t.dtype == np.float64
    for name, cam in ep.cameras.items():
        np.testing.assert_array_equal(back.cameras[name].t, cam.t)
        np.testing.assert_array_equal(np.asarray(back.cameras[name].frames), cam.frames)
        assert isinstance(back.cameras[name].frames, np.memmap)
    assert back.meta["object"] == "foam_ball"
    with open(tmp_path / "episode_0000" / "robot.csv") as f:
        assert f.readline().strip().split(",") == list(ROBOT_COLUMNS)
    assert len(ROBOT_COLUMNS) == 31


def test_frames_decode_from_png_when_no_cache(synthetic_root):
    ep_dir = synthetic_root / "episode_0000"
    expected = np.asarray(load_episode(ep_dir).cameras["overhead"].frames).copy()
    shutil.rmtree(ep_dir / "cameras" / "overhead" / ".cache")
    np.testing.assert_array_equal(np.asarray(load_episode(ep_dir).cameras["overhead"].frames), expected)
    assert (ep_dir / "cameras" / "overhead" / ".cache" / "frames.npy").is_file()


def test_cache_rebuilt_when_a_frame_changes(synthetic_root):
    cam = synthetic_root / "episode_0000" / "cameras" / "overhead"
    img = np.full((48, 64, 3), 7, np.uint8)
    cv2.imwrite(str(cam / "000003.png"), img)
    frames = load_episode(synthetic_root / "episode_0000").cameras["overhead"].frames
    np.testing.assert_array_equal(frames[3], img)


def test_jpeg_and_video_frames(tmp_path):
    ep = synthetic_episode(duration=0.5, image_shape=(32, 48))
    write_dataset_info(tmp_path)
    save_episode(ep, tmp_path / "episode_0000", image_format="jpg")
    back = load_episode(tmp_path / "episode_0000")
    assert back.cameras["gripper"].frames.shape == (51, 32, 48, 3)
    assert np.abs(back.cameras["gripper"].frames.astype(int) - ep.cameras["gripper"].frames).mean() < 8
    # one video.mp4 instead of files
    cam = tmp_path / "episode_0000" / "cameras" / "overhead"
    for f in cam.glob("*.jpg"):
        f.unlink()
    shutil.rmtree(cam / ".cache")
    writer = cv2.VideoWriter(str(cam / "video.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 100, (48, 32))
    for frame in ep.cameras["overhead"].frames:
        writer.write(cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    writer.release()
    back = load_episode(tmp_path / "episode_0000")
    assert back.cameras["overhead"].frames.shape == (51, 32, 48, 3)


def _edit_csv(path, fn):
    lines = path.read_text().splitlines()
    path.write_text("\n".join(fn(lines)) + "\n")


def _corrupt(root, case):
    ep = root / "episode_0000"
    robot = ep / "robot.csv"
    cam = ep / "cameras" / "overhead"
    ts = cam / "timestamps.csv"
    if case == "missing_robot":
        robot.unlink()
    elif case == "missing_meta":
        (ep / "meta.yaml").unlink()
    elif case == "missing_column":
        _edit_csv(robot, lambda ls: [",".join(l.split(",")[:-1]) for l in ls])
    elif case == "nan":
        _edit_csv(robot, lambda ls: ls[:5] + [ls[5].replace(ls[5].split(",")[3], "nan", 1)] + ls[6:])
    elif case == "inf":
        _edit_csv(robot, lambda ls: ls[:9] + [",".join(ls[9].split(",")[:-1] + ["inf"])] + ls[10:])
    elif case == "robot_not_increasing":
        _edit_csv(robot, lambda ls: ls[:10] + [ls[11], ls[10]] + ls[12:])
    elif case == "camera_not_increasing":
        _edit_csv(ts, lambda ls: ls[:4] + [ls[5], ls[4]] + ls[6:])
    elif case == "robot_rate":
        info = yaml.safe_load((root / "dataset.yaml").read_text())
        info["robot_hz"] = 500
        (root / "dataset.yaml").write_text(yaml.safe_dump(info))
    elif case == "camera_rate":
        info = yaml.safe_load((root / "dataset.yaml").read_text())
        info["cameras"]["overhead"] = 30
        (root / "dataset.yaml").write_text(yaml.safe_dump(info))
    elif case == "frame_count":
        (cam / "000010.png").unlink()
    elif case == "frame_count_rows":
        _edit_csv(ts, lambda ls: ls[:-1])
    elif case == "unreadable_frame":
        shutil.rmtree(cam / ".cache")
        (cam / "000004.png").write_bytes(b"not a png")
    elif case == "frame_size":
        shutil.rmtree(cam / ".cache")
        cv2.imwrite(str(cam / "000004.png"), np.zeros((10, 10, 3), np.uint8))
    elif case == "too_short":
        _edit_csv(robot, lambda ls: ls[:6])
        _edit_csv(ts, lambda ls: ls[:2])
    elif case == "camera_outside_span":
        _edit_csv(ts, lambda ls: ls[:-1] + [f"{len(ls) - 2},9.5"])
    elif case == "missing_camera":
        shutil.rmtree(cam)
    elif case == "bad_format":
        info = yaml.safe_load((root / "dataset.yaml").read_text())
        info["format"] = "something/0"
        (root / "dataset.yaml").write_text(yaml.safe_dump(info))
    elif case == "text_in_numbers":
        _edit_csv(robot, lambda ls: ls[:3] + ["abc" + ls[3][3:]] + ls[4:])
    else:
        raise AssertionError(case)
    return ep


CASES = {
    "missing_robot": "robot.csv: file is missing",
    "missing_meta": "meta.yaml: file is missing",
    "missing_column": "robot.csv: missing column",
    "nan": "robot.csv: non-finite value",
    "inf": "robot.csv: non-finite value",
    "robot_not_increasing": "robot.csv: timestamps are not strictly increasing",
    "camera_not_increasing": "timestamps.csv: timestamps are not strictly increasing",
    "robot_rate": "robot.csv: the robot stream runs at 1e\\+03 Hz, far from the declared 500 Hz",
    "camera_rate": "timestamps.csv: camera 'overhead' runs at 100 Hz, far from the declared 30 Hz",
    "frame_count": "overhead: 200 frame files but timestamps.csv has 201 rows",
    "frame_count_rows": "overhead: 201 frame files but timestamps.csv has 200 rows",
    "unreadable_frame": "000004.png: unreadable image",
    "frame_size": "000004.png: frame is 10x10",
    "too_short": "shorter than one period of camera",
    "camera_outside_span": "fall outside the robot time span",
    "missing_camera": "camera directory is missing",
    "bad_format": "dataset.yaml: field 'format'",
    "text_in_numbers": "robot.csv: unreadable numbers",
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_names_file_and_problem(synthetic_root, case):
    ep = _corrupt(synthetic_root, case)
    with pytest.raises(RecordingError, match=CASES[case]):
        load_episode(ep)
    with pytest.raises(RecordingError):
        load_dataset(synthetic_root)


def test_bad_frame_leaves_no_cache(synthetic_root):
    ep = _corrupt(synthetic_root, "unreadable_frame")
    with pytest.raises(RecordingError):
        load_episode(ep)
    assert not (ep / "cameras" / "overhead" / ".cache" / "frames.npy").exists()


def test_save_is_atomic_on_failure(tmp_path):
    ep = synthetic_episode(duration=0.5, image_shape=(16, 16))
    ep.cameras["overhead"] = CameraStream(ep.cameras["overhead"].t,
                                          ep.cameras["overhead"].frames.astype(np.float32))
    with pytest.raises(RecordingError, match="uint8"):
        save_episode(ep, tmp_path / "episode_0000")
    assert list(tmp_path.iterdir()) == []


def test_empty_or_missing_dataset(tmp_path):
    with pytest.raises(RecordingError, match="dataset directory is missing"):
        load_dataset(tmp_path / "nope")
    write_dataset_info(tmp_path)
    with pytest.raises(RecordingError, match="no episode_"):
        load_dataset(tmp_path)


def test_episode_arrays_must_be_15_dim(tmp_path):
    ep = synthetic_episode(duration=0.5, image_shape=(16, 16))
    bad = Episode(ep.robot_t, ep.leader[:, :14], ep.follower, ep.cameras, ep.meta)
    with pytest.raises(RecordingError, match="leader must have shape"):
        save_episode(bad, tmp_path / "e")


def test_written_files_are_not_private(tmp_path):
    import os
    import stat

    ep = synthetic_episode(duration=0.2, image_shape=(8, 8))
    write_dataset_info(tmp_path)
    save_episode(ep, tmp_path / "episode_0000")
    mask = os.umask(0)
    os.umask(mask)
    for p in [tmp_path / "dataset.yaml", tmp_path / "episode_0000",
              tmp_path / "episode_0000" / "cameras" / "overhead" / ".cache" / "frames.npy"]:
        mode = stat.S_IMODE(p.stat().st_mode)
        expected = (0o777 if p.is_dir() else 0o666) & ~mask
        assert mode == expected, f"{p}: {oct(mode)}"
