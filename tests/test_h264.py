"""Videos that play in a browser: H.264 yuv420p mp4 with the index first, written through PyAV."""

import numpy as np
import pytest

from dabi_exp.evaluation.video import RolloutVideo
from dabi_exp.formats.h264 import H264Writer, read_video, write_video


def frames(n=12, h=30, w=41):
    # smooth content (chroma is subsampled 2x2 in yuv420p: per-pixel colour noise does not survive)
    yy, xx = np.mgrid[0:h, 0:w]
    out = []
    for i in range(n):
        img = np.stack([4 * xx + 3 * i, 5 * yy, 128 + 0 * xx], axis=-1) % 256
        img[((xx - 10 - i) ** 2 + (yy - 15) ** 2) < 36] = (250, 30, 30)
        out.append(img.astype(np.uint8))
    return np.stack(out)


def test_h264_round_trip_odd_size_fps_and_faststart(tmp_path):
    f = frames()
    path = write_video(tmp_path / "v.mp4", f, fps=100, crf=10)
    got, times, info = read_video(path)
    assert info["codec"] == "h264" and info["pix_fmt"] == "yuv420p" and info["fps"] == 100
    assert (info["width"], info["height"]) == (42, 30)  # padded to even for yuv420p
    assert got.shape == (12, 30, 42, 3)
    assert np.abs(got[:, :, :41].astype(int) - f.astype(int)).mean() < 8
    r, g, b = got[0, 15, 10].astype(int)
    assert r > 200 and g < 80 and b < 80  # the red blob stays red: RGB order kept
    np.testing.assert_allclose(times, np.arange(12) / 100, atol=1e-6)
    data = path.read_bytes()
    assert data.index(b"moov") < data.index(b"mdat")  # browsers start playing before the end
    assert not list(tmp_path.glob(".*"))  # temp file renamed away


def test_writer_refuses_a_frame_of_another_size_and_leaves_no_file(tmp_path):
    w = H264Writer(tmp_path / "v.mp4", fps=30)
    w.write(frames(1)[0])
    with pytest.raises(ValueError, match="frame 1 is 40x30, the first was 41x30"):
        w.write(np.zeros((30, 40, 3), np.uint8))
    w.abort()
    assert not list(tmp_path.iterdir())


def test_rollout_video_is_h264(tmp_path):
    class Obs:
        def __init__(self, i):
            self.images = {"a": frames(1, 16, 20)[0], "b": np.full((16, 20, 3), i, np.uint8)}

    video = RolloutVideo(tmp_path / "videos" / "x.mp4", ["a", "b"], fps=10)
    for i in range(5):
        video(Obs(i))
    path = video.close()
    got, _, info = read_video(path)
    assert info["codec"] == "h264" and got.shape == (5, 16, 40, 3)


def test_recording_cameras_as_h264_video(tmp_path):
    from dabi_exp.formats.recording import load_episode, save_episode, write_dataset_info
    from dabi_exp.source.synthetic import synthetic_episode

    ep = synthetic_episode(duration=0.3, image_shape=(24, 32))
    write_dataset_info(tmp_path)
    save_episode(ep, tmp_path / "episode_0000", image_format="mp4")
    cam = tmp_path / "episode_0000/cameras/overhead"
    assert sorted(p.name for p in cam.iterdir() if not p.name.startswith(".")) == ["timestamps.csv", "video.mp4"]
    _, _, info = read_video(cam / "video.mp4")
    assert info["codec"] == "h264" and info["pix_fmt"] == "yuv420p"
    got = load_episode(tmp_path / "episode_0000")
    np.testing.assert_array_equal(got.cameras["overhead"].t, ep.cameras["overhead"].t)
    diff = np.abs(np.asarray(got.cameras["overhead"].frames).astype(int) - ep.cameras["overhead"].frames.astype(int))
    assert diff.mean() < 4
    odd = synthetic_episode(duration=0.1, image_shape=(23, 32))
    with pytest.raises(ValueError, match="needs even frame sizes"):
        save_episode(odd, tmp_path / "episode_0001", image_format="mp4")
    assert not (tmp_path / "episode_0001").exists()
