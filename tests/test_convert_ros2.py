"""ROS 2 bags -> dabi recordings: round trips through bags written by rosbags' own Writer, and the
errors a bad bag gets (naming the topic), with nothing left in output.root."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_dir

from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.formats.convert import ConvertError, convert
from dabi_exp.formats.ros2_writer import write_episode_bag
from dabi_exp.formats.recording import CameraStream, Episode, load_dataset, load_dataset_info
from dabi_exp.source.synthetic import synthetic_episode

CONF = str(CONF_DIR)
SHAPE = (24, 32)


def convert_cfg(*overrides: str):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose("convert", overrides=list(overrides))


def ros2_cfg(bags: Path, out: Path, *more: str):
    return convert_cfg("input=ros2", f"input.path={bags}", f"output.root={out}", "input.object=foam_ball",
                       "input.cameras={overhead:/overhead/image_raw/compressed,"
                       "gripper:/gripper/image_raw/compressed}", *more)


def episode(seed=0, duration=0.5, **kw):
    return synthetic_episode(duration=duration, image_shape=SHAPE, seed=seed, **kw)


@pytest.mark.parametrize("storage,image", [("mcap", "png"), ("sqlite3", "jpeg")])
def test_round_trip_keeps_samples_stamps_and_frames(tmp_path, storage, image):
    ep = episode()
    write_episode_bag(ep, tmp_path / "bag", storage=storage, image=image, epoch_s=1.7e9 + 0.123)
    out = tmp_path / "rec"
    convert(ros2_cfg(tmp_path / "bag", out))
    info = load_dataset_info(out)
    assert info["robot_hz"] == 1000 and info["cameras"] == {"overhead": 100, "gripper": 100}
    (got,) = load_dataset(out)
    # header stamps on the robot clock from the first sample: the same times, to the nanosecond
    np.testing.assert_allclose(got.robot_t, ep.robot_t, atol=2e-9)
    np.testing.assert_array_equal(got.leader, ep.leader)
    np.testing.assert_array_equal(got.follower, ep.follower)
    for name, cam in ep.cameras.items():
        np.testing.assert_allclose(got.cameras[name].t, cam.t, atol=2e-9)
        frames = np.asarray(got.cameras[name].frames)
        assert frames.shape == np.asarray(cam.frames).shape
        diff = np.abs(frames.astype(int) - np.asarray(cam.frames).astype(int))
        assert diff.max() == 0 if image == "png" else diff.mean() < 4  # JPEG bytes are kept as sent
    assert got.meta["object"] == "foam_ball" and got.meta["trained"] is True and got.meta["source"] == "real"
    if image == "jpeg":  # compressed frames are copied, not re-encoded
        assert sorted(p.suffix for p in (out / "episode_0000/cameras/overhead").glob("0*"))[0] == ".jpg"


def test_cameras_as_h264_video(tmp_path):
    from dabi_exp.formats.h264 import read_video

    ep = episode(duration=0.3)
    write_episode_bag(ep, tmp_path / "bag", image="png")
    convert(ros2_cfg(tmp_path / "bag", tmp_path / "rec", "output.video=true"))
    video = tmp_path / "rec/episode_0000/cameras/gripper/video.mp4"
    assert read_video(video)[2]["codec"] == "h264"
    (got,) = load_dataset(tmp_path / "rec")
    diff = np.abs(np.asarray(got.cameras["gripper"].frames).astype(int) - np.asarray(ep.cameras["gripper"].frames).astype(int))
    assert diff.mean() < 4


@pytest.mark.parametrize("encoding", ["rgb8", "bgr8", "mono8"])
def test_raw_images_keep_their_pixels(tmp_path, encoding):
    ep = episode(duration=0.2)
    topics = {n: f"/{n}/raw" for n in ep.cameras}
    write_episode_bag(ep, tmp_path / "bag", image=encoding, camera_topics=topics)
    convert(ros2_cfg(tmp_path / "bag", tmp_path / "rec", "input.cameras={overhead:/overhead/raw,gripper:/gripper/raw}"))
    (got,) = load_dataset(tmp_path / "rec")
    want = np.asarray(ep.cameras["overhead"].frames)
    frames = np.asarray(got.cameras["overhead"].frames)
    if encoding == "mono8":
        gray = (0.299 * want[..., 0] + 0.587 * want[..., 1] + 0.114 * want[..., 2])
        assert np.abs(frames[..., 0].astype(float) - gray).max() <= 1
        assert (frames[..., 0] == frames[..., 2]).all()
    else:
        np.testing.assert_array_equal(frames, want)


def test_directory_of_bags_with_sidecars_and_log_stamps(tmp_path):
    bags = tmp_path / "bags"
    bags.mkdir()
    write_episode_bag(episode(0), bags / "a_demo", storage="mcap")
    write_episode_bag(episode(1), bags / "b_demo", storage="sqlite3")
    (bags / "b_demo.yaml").write_text("object: glue_jar\noperator: alice\n")
    out = tmp_path / "rec"
    convert(ros2_cfg(bags, out, "input.stamp=log"))
    eps = load_dataset(out)
    assert [e.meta["bag"] for e in eps] == ["a_demo", "b_demo"]
    assert [e.meta["object"] for e in eps] == ["foam_ball", "glue_jar"]
    assert eps[1].meta["trained"] is False and eps[1].meta["operator"] == "alice"
    # log stamps are header + a constant delay here: the same relative times
    np.testing.assert_allclose(eps[0].robot_t, episode(0).robot_t, atol=2e-9)


def test_streams_that_start_apart_are_trimmed_not_resampled(tmp_path):
    ep = episode(duration=0.6)
    # the robot streams start 25 ms after the cameras: frames before the first robot sample go
    late = ep.robot_t >= 0.025
    shifted = Episode(robot_t=ep.robot_t[late], leader=ep.leader[late], follower=ep.follower[late],
                      cameras=ep.cameras, meta=ep.meta)
    write_episode_bag(shifted, tmp_path / "bag")
    summary = convert(ros2_cfg(tmp_path / "bag", tmp_path / "rec"))
    (got,) = load_dataset(tmp_path / "rec")
    assert got.robot_t[0] == 0 and len(got.robot_t) == late.sum()
    np.testing.assert_allclose(got.cameras["overhead"].t, ep.cameras["overhead"].t[3:] - 0.025, atol=2e-9)
    assert "3 outside the robot span cut" in summary


def _assert_fails(cfg, out: Path, *needles: str):
    with pytest.raises(ConvertError) as err:
        convert(cfg)
    for needle in needles:
        assert needle in str(err.value), str(err.value)
    assert not out.exists() or not any(out.iterdir())
    assert not [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]  # no temp left


def test_missing_topic_is_named(tmp_path):
    write_episode_bag(episode(), tmp_path / "bag")
    out = tmp_path / "rec"
    _assert_fails(ros2_cfg(tmp_path / "bag", out, "+input.cameras.wrist=/wrist/compressed"), out,
                  "topic /wrist/compressed is missing")


def test_joint_names_must_match(tmp_path):
    write_episode_bag(episode(), tmp_path / "bag", joints=("a", "b", "c", "d", "e"))
    out = tmp_path / "rec"
    _assert_fails(ros2_cfg(tmp_path / "bag", out), out, "/leader/joint_states", "do not match input.joints",
                  "'joint1'")


def test_stamps_going_backwards_are_refused(tmp_path):
    write_episode_bag(episode(), tmp_path / "bag", shift_stamp=("/follower/joint_states", 100, -0.05))
    out = tmp_path / "rec"
    _assert_fails(ros2_cfg(tmp_path / "bag", out), out, "/follower/joint_states", "go backwards",
                  "message 100")


def test_camera_without_frames_is_named(tmp_path):
    ep = episode()
    ep.cameras["gripper"] = CameraStream(t=np.zeros(0), frames=np.zeros((0, *SHAPE, 3), np.uint8))
    write_episode_bag(ep, tmp_path / "bag")
    out = tmp_path / "rec"
    out.mkdir()  # an empty output.root is allowed and stays empty on failure
    _assert_fails(ros2_cfg(tmp_path / "bag", out), out, "camera 'gripper'", "has no frames")


def test_second_bag_failing_leaves_nothing(tmp_path):
    bags = tmp_path / "bags"
    bags.mkdir()
    write_episode_bag(episode(0), bags / "a")
    write_episode_bag(episode(1), bags / "b", joints=("x", "y", "z", "w", "g"))
    out = tmp_path / "rec"
    _assert_fails(ros2_cfg(bags, out), out, f"bag {bags / 'b'}")


def test_object_is_required_and_output_must_be_new(tmp_path):
    write_episode_bag(episode(), tmp_path / "bag")
    out = tmp_path / "rec"
    _assert_fails(ros2_cfg(tmp_path / "bag", out, "input.object=null"), out, "input.object=NAME")
    out.mkdir()
    (out / "keep.txt").write_text("x")
    with pytest.raises(ConvertError, match="exists and is not empty"):
        convert(ros2_cfg(tmp_path / "bag", out))
    assert (out / "keep.txt").read_text() == "x"


def test_app_exits_2_naming_the_topic(tmp_path):
    write_episode_bag(episode(duration=0.2), tmp_path / "bag")
    out = tmp_path / "rec"
    proc = subprocess.run(
        [sys.executable, "-m", "dabi_exp.convert", "input=ros2", f"input.path={tmp_path / 'bag'}",
         f"output.root={out}", "input.object=foam_ball", "input.follower_topic=/nope",
         f"hydra.run.dir={tmp_path / 'hydra'}"], check=False, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "topic /nope is missing" in proc.stderr
    assert not out.exists()
    assert yaml.safe_load((tmp_path / "hydra/.hydra/overrides.yaml").read_text())
