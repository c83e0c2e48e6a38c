"""LeRobot v3.0 export (augmented copies become episodes) and import (single rate, ratio 1), read
back with pyarrow and PyAV only: the layout LeRobot documents, row counts, features, frames."""

from __future__ import annotations

import json
from pathlib import Path

import av
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dabi_exp.augment import Dabi, Downsample, Forward
from dabi_exp.augment.index_window import nearest_index
from dabi_exp.formats.convert import ConvertError, convert
from dabi_exp.formats.ros2_writer import write_episode_bag
from dabi_exp.formats.recording import load_dataset, load_dataset_info
from dabi_exp.source.synthetic import synthetic_episode, write_synthetic_dataset
from tests.test_convert_ros2 import convert_cfg

SHAPE = (24, 32)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    return write_synthetic_dataset(tmp_path_factory.mktemp("rec") / "rec", n_episodes=5, duration=0.3,
                                   image_shape=SHAPE)


def export(recording, out, augment="dabi", *more):
    return convert(convert_cfg("input=dabi", f"input.path={recording}", "output=lerobot", f"output.root={out}",
                               f"export.augment={augment}", *more))


def decode(path: Path) -> tuple[np.ndarray, list[float], av.codec.context.CodecContext]:
    with av.open(str(path)) as c:
        s = c.streams.video[0]
        frames = [(f.to_ndarray(format="rgb24"), float(f.time)) for f in c.decode(s)]
        return np.stack([f for f, _ in frames]), [t for _, t in frames], s.codec_context.name


def test_dabi_export_makes_50_episodes_in_the_v3_layout(recording, tmp_path):
    out = tmp_path / "lr"
    summary = export(recording, out, "dabi")
    assert "5 demo(s) x export.augment=dabi -> 50 episode(s)" in summary
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert files == ["data/chunk-000/file-000.parquet", "meta/dabi_exp.json", "meta/episodes/chunk-000/file-000.parquet",
                     "meta/info.json", "meta/stats.json", "meta/tasks.parquet",
                     "videos/observation.images.gripper/chunk-000/file-000.mp4",
                     "videos/observation.images.overhead/chunk-000/file-000.mp4"]
    info = json.loads((out / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 100 and info["total_episodes"] == 50
    assert info["splits"] == {"train": "0:50"} and info["total_tasks"] == 1
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] == "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    feats = info["features"]
    assert feats["observation.images.overhead"]["shape"] == [24, 32, 3]
    assert feats["observation.images.overhead"]["info"]["video.codec"] == "h264"
    assert feats["observation.state"]["shape"] == [15] and feats["action"]["shape"] == [15]
    assert feats["observation.follower_window"]["shape"] == [10, 15]
    assert feats["action.leader_window"]["shape"] == [10, 15]
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert key in feats

    data = pq.read_table(out / "data/chunk-000/file-000.parquet")
    assert data.num_rows == info["total_frames"]
    # 31 frames x 10 copies per demo, less the frames whose DABI offset runs off either end (4 + 5)
    assert info["total_frames"] == 5 * (31 * 10 - 9)
    assert set(data.column_names) == {k for k, f in feats.items() if f["dtype"] != "video"}
    outer = data.schema.field("observation.follower_window").type
    assert (outer.list_size, outer.value_type.list_size, str(outer.value_type.value_type)) == (10, 15, "float")
    assert data.schema.field("observation.state").type.list_size == 15
    eps = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [e["episode_index"] for e in eps] == list(range(50))
    assert sum(e["length"] for e in eps) == data.num_rows
    assert all(e["dataset_to_index"] - e["dataset_from_index"] == e["length"] for e in eps)
    tasks = pq.read_table(out / "meta/tasks.parquet")
    assert tasks.column("task").to_pylist() == ["put the foam ball in the drawer"]
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]
    stats = json.loads((out / "meta/stats.json").read_text())
    assert stats["observation.state"]["count"] == [data.num_rows]
    assert np.array(stats["observation.images.overhead"]["mean"]).shape == (3, 1, 1)

    # the rows of copy c of demo d hold follower/leader at DABI's plan, windows around the frame
    episodes = load_dataset(recording)
    cols = data.to_pydict()
    videos = {n: decode(out / f"videos/observation.images.{n}/chunk-000/file-000.mp4") for n in ("overhead", "gripper")}
    assert videos["overhead"][2] == "h264" and len(videos["overhead"][0]) == 5 * 31
    for e in (eps[0], eps[13], eps[49]):
        ep = episodes[int(e["dabi/demo"].split("_")[1])]
        frame_t = ep.cameras["overhead"].t
        plan = Dabi().plans(ep.robot_t, frame_t)[e["dabi/copy"]]
        valid = np.flatnonzero(plan >= 0)
        rows = slice(e["dataset_from_index"], e["dataset_to_index"])
        np.testing.assert_array_equal(np.array(cols["observation.state"][rows], np.float32), ep.follower[plan[valid]])
        np.testing.assert_array_equal(np.array(cols["action"][rows], np.float32), ep.leader[plan[valid]])
        anchor = nearest_index(ep.robot_t, frame_t[valid])
        win = np.clip(anchor[:, None] + np.arange(-4, 6), 0, len(ep.robot_t) - 1)
        np.testing.assert_array_equal(np.array(cols["observation.follower_window"][rows], np.float32), ep.follower[win])
        np.testing.assert_array_equal(np.array(cols["action.leader_window"][rows], np.float32), ep.leader[win])
        np.testing.assert_allclose(cols["dabi.camera_time.overhead"][rows], frame_t[valid])
        np.testing.assert_allclose(cols["dabi.camera_time.gripper"][rows], ep.cameras["gripper"].t[valid])
        np.testing.assert_allclose(cols["dabi.robot_time"][rows], ep.robot_t[plan[valid]])
        # the frame LeRobot would decode: from_timestamp + timestamp in the camera's video
        frames, times, _ = videos["overhead"]
        ts = np.array(cols["timestamp"][rows], np.float64)
        for j in (0, len(ts) - 1):
            k = int(np.argmin(np.abs(np.array(times) - (e["videos/observation.images.overhead/from_timestamp"] + ts[j]))))
            assert np.abs(frames[k].astype(int) - np.asarray(ep.cameras["overhead"].frames[valid[j]]).astype(int)).mean() < 6


# LeRobot's rules for what it feeds a policy, as its own code (v0.4.4) applies them; the checks
# below restate them, they do not import lerobot (it cannot be installed beside this torch):
# - src/lerobot/datasets/utils.py, dataset_to_policy_features: a feature of dtype image/video is
#   VISUAL (its shape must have 3 dims, names[2] "channels" meaning HWC); any other key starting
#   with "observation" is a STATE input, one starting with "action" an ACTION output; every other
#   key is left out of the policy.
# - src/lerobot/processor/normalize_processor.py, _apply_transform: each STATE/ACTION feature is
#   normalized as (x - mean) / (std + eps) after the stats are cast to the input's dtype, so a bool
#   feature there fails ("Subtraction ... with two bool tensors") and a float64 one flips every
#   statistic's dtype; LeRobot's own recordings write them float32.
# - src/lerobot/configs/policies.py: ACT takes its state from "observation.state" and its action
#   from "action" by name.
POLICY_PREFIXES = ("observation", "action")


def assert_lerobot_feature_conventions(info: dict) -> None:
    feats = info["features"]
    assert isinstance(info["fps"], int)
    assert feats["observation.state"]["dtype"] == "float32" and feats["action"]["dtype"] == "float32"
    for key, ft in feats.items():
        if ft["dtype"] in ("image", "video"):
            assert len(ft["shape"]) == 3 and ft["names"][2] in ("channel", "channels"), key
            assert key.startswith("observation."), key
        elif key.startswith(POLICY_PREFIXES):
            assert ft["dtype"] == "float32", f"{key} is fed to the policy and normalized but is {ft['dtype']}"
        else:  # loaded, never fed: any dtype the data has
            assert ft["dtype"] in ("bool", "int64", "float32", "float64", "string"), key
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert feats[key]["dtype"] == ("float32" if key == "timestamp" else "int64")


def test_export_follows_lerobot_feature_conventions(recording, tmp_path):
    export(recording, tmp_path / "lr", "dabi")
    info = json.loads((tmp_path / "lr/meta/info.json").read_text())
    assert_lerobot_feature_conventions(info)
    feats = info["features"]
    # what LeRobot does not feed the policy: the pad mask and the native stamps
    assert feats["dabi.window_is_pad"] == {"dtype": "bool", "shape": [10], "names": None}
    assert {k for k in feats if k.startswith("dabi.")} == {
        "dabi.window_is_pad", "dabi.robot_time", "dabi.camera_time.overhead", "dabi.camera_time.gripper"}
    pad = np.array(pq.read_table(tmp_path / "lr/data/chunk-000/file-000.parquet").column("dabi.window_is_pad")
                   .to_pylist())
    assert pad.dtype == bool and pad[:, 0].any() and not pad.all()  # the first frame's window runs off the start


def test_downsample_round_trip_through_lerobot_is_ratio_one(recording, tmp_path):
    export(recording, tmp_path / "lr", "downsample")
    summary = convert(convert_cfg("input=lerobot", f"input.path={tmp_path / 'lr'}", f"output.root={tmp_path / 'back'}"))
    assert "only Method 1 (augment=downsample) has anything to pair" in summary
    info = load_dataset_info(tmp_path / "back")
    assert info["robot_hz"] == 100 and info["cameras"] == {"overhead": 100, "gripper": 100}
    assert "ratio 1" in info["note"]
    back = load_dataset(tmp_path / "back")
    src = load_dataset(recording)
    assert len(back) == 5
    for b, s in zip(back, src):
        plan = Downsample().plans(s.robot_t, s.cameras["overhead"].t)[0]
        np.testing.assert_array_equal(b.follower, s.follower[plan])
        np.testing.assert_array_equal(b.leader, s.leader[plan])
        np.testing.assert_allclose(b.robot_t, np.arange(len(plan)) / 100, atol=1e-6)
        assert b.meta["object"] == "foam_ball" and b.meta["trained"] is True
        diff = np.abs(np.asarray(b.cameras["gripper"].frames).astype(int) - np.asarray(s.cameras["gripper"].frames).astype(int))
        assert diff.mean() < 6  # H.264 at crf 18
        assert len(Dabi().plans(b.robot_t, b.cameras["overhead"].t)) == 1  # ratio 1: one copy


def test_round_trip_keeps_the_source_kind_and_the_native_stamps(tmp_path):
    # jittered frames, so that native stamps and frame_index / fps differ; a sim recording
    rec = write_synthetic_dataset(tmp_path / "rec", n_episodes=2, duration=0.3, image_shape=SHAPE, frame_jitter=0.2)
    for meta in rec.glob("episode_*/meta.yaml"):
        meta.write_text(meta.read_text().replace("source: synthetic", "source: sim"))
    export(rec, tmp_path / "lr", "downsample")
    summary = convert(convert_cfg("input=lerobot", f"input.path={tmp_path / 'lr'}", f"output.root={tmp_path / 'back'}"))
    assert "times: the export's native stamps" in summary
    src, back = load_dataset(rec), load_dataset(tmp_path / "back")
    for s, b in zip(src, back):
        plan = Downsample().plans(s.robot_t, s.cameras["overhead"].t)[0]
        valid = plan >= 0  # the last frame's sample may lie past the recording's end
        assert b.meta["source"] == "sim" and b.meta["seed"] == s.meta["seed"] and b.meta["dabi_copy"] == 0
        np.testing.assert_allclose(b.robot_t, s.robot_t[plan[valid]], atol=1e-9)
        for name in ("overhead", "gripper"):
            np.testing.assert_allclose(b.cameras[name].t, s.cameras[name].t[valid], atol=1e-9)
        assert np.abs(b.cameras["overhead"].t - np.arange(valid.sum()) / 100).max() > 1e-4

    # an augmented export: copies pair samples up to half a period from their frames, so by the
    # stamps a frame would pair with another row; the clock stays frame_index / fps, stamps beside it
    export(rec, tmp_path / "lr_dabi", "forward")
    summary = convert(convert_cfg("input=lerobot", f"input.path={tmp_path / 'lr_dabi'}",
                                  f"output.root={tmp_path / 'back_dabi'}"))
    assert "times: frame_index / fps, as LeRobot episode" in summary and "native_t" in summary
    first = load_dataset(tmp_path / "back_dabi")[1]
    np.testing.assert_allclose(first.robot_t, np.arange(len(first.robot_t)) / 100, atol=1e-6)
    native = np.loadtxt(tmp_path / "back_dabi/episode_0001/robot.csv", delimiter=",", skiprows=1)[:, -1]
    plan = Forward().plans(src[0].robot_t, src[0].cameras["overhead"].t)[1]
    assert first.meta["dabi_copy"] == 1 and first.meta["source"] == "sim"
    np.testing.assert_allclose(native, src[0].robot_t[plan[plan >= 0]], atol=1e-9)


def test_export_window_parameters_set_the_copies(recording, tmp_path):
    summary = export(recording, tmp_path / "lr", "dabi", "export.window.copies=5", "export.window.stride=2")
    assert "-> 25 episode(s)" in summary
    prov = json.loads((tmp_path / "lr/meta/dabi_exp.json").read_text())
    assert "copies=5" in prov["augmenter"] and "stride=2" in prov["augmenter"]


def test_ros2_bag_straight_to_lerobot(tmp_path):
    write_episode_bag(synthetic_episode(duration=0.3, image_shape=SHAPE), tmp_path / "bag", image="png")
    out = tmp_path / "lr"
    summary = convert(convert_cfg("input=ros2", f"input.path={tmp_path / 'bag'}", "input.object=glue_jar",
                                  "input.cameras={overhead:/overhead/image_raw/compressed}", "output=lerobot",
                                  f"output.root={out}", "export.augment=forward"))
    assert "-> 10 episode(s)" in summary
    eps = pq.read_table(out / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert {e["dabi/object"] for e in eps} == {"glue_jar"} and {e["dabi/trained"] for e in eps} == {False}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp recording left


def two_rate_episode(duration=0.5, rates=(100.239, 99.831)):
    """Two cameras on their own measured clocks (a "100 Hz" pair), one robot stream at 1 kHz."""
    eps = [synthetic_episode(duration=duration, image_shape=SHAPE, camera_hz=hz, cameras=(name,))
           for name, hz in zip(("overhead", "gripper"), rates)]
    eps[0].cameras.update(eps[1].cameras)
    return eps[0]


def test_two_cameras_at_different_measured_rates_from_bag_to_lerobot(tmp_path):
    ep = two_rate_episode()
    write_episode_bag(ep, tmp_path / "bag", image="png")
    out = tmp_path / "lr"
    summary = convert(convert_cfg("input=ros2", f"input.path={tmp_path / 'bag'}", "input.object=foam_ball",
                                  "output=lerobot", f"output.root={out}", "export.augment=downsample"))
    # the export says what it chose and what it measured
    assert "fps 100, the nominal rate nearest the cameras' (output.fps=null)" in summary
    assert "overhead 100.239 Hz (+0.24 %), gripper 99.831 Hz (-0.17 %)" in summary
    assert "'gripper' gives its frame nearest each row (1 shown twice, 0 left out" in summary
    info = json.loads((out / "meta/info.json").read_text())
    assert_lerobot_feature_conventions(info)
    assert info["fps"] == 100 and info["features"]["observation.images.gripper"]["info"]["video.fps"] == 100
    data = pq.read_table(out / "data/chunk-000/file-000.parquet").to_pydict()
    n = len(ep.cameras["overhead"].t)  # 51 overhead frames; downsample pairs each with its 10th sample
    assert info["total_frames"] == len(data["index"]) == n
    np.testing.assert_allclose(data["timestamp"], np.arange(n) / 100, atol=1e-6)  # LeRobot's nominal clock
    # each frame's native stamp (the bag's, on the robot clock), the gripper's nearest the overhead's
    np.testing.assert_allclose(data["dabi.camera_time.overhead"], ep.cameras["overhead"].t, atol=2e-9)
    g = ep.cameras["gripper"].t
    want = g[nearest_index(g, ep.cameras["overhead"].t)]
    np.testing.assert_allclose(data["dabi.camera_time.gripper"], want, atol=2e-9)
    assert len(set(data["dabi.camera_time.gripper"])) == len(g) == n - 1
    np.testing.assert_allclose(data["dabi.robot_time"], ep.robot_t[np.arange(n) * 10], atol=2e-9)
    frames, _, _ = decode(out / "videos/observation.images.gripper/chunk-000/file-000.mp4")
    assert len(frames) == n  # one video frame per row, at the nominal fps
    prov = json.loads((out / "meta/dabi_exp.json").read_text())
    assert prov["fps"] == 100 and prov["camera_hz"] == {"overhead": 100.239, "gripper": 99.831}
    # and back: each camera's own stamps, the gripper's repeated frame once, the measured rates
    convert(convert_cfg("input=lerobot", f"input.path={out}", f"output.root={tmp_path / 'back'}"))
    (back,) = load_dataset(tmp_path / "back")
    for name, cam in ep.cameras.items():
        np.testing.assert_allclose(back.cameras[name].t, cam.t, atol=2e-9)
    assert load_dataset_info(tmp_path / "back")["cameras"] == {"overhead": 100.239, "gripper": 99.831}
    assert back.meta["source"] == "real" and back.meta["bag"] == "bag"

    # refused only past the stated tolerance, naming the option; a chosen fps must be whole
    bad = ros2_export_cfg(tmp_path, "output.fps_tolerance=0.002")
    with pytest.raises(ConvertError, match=r"camera 'overhead' runs at 100.239 Hz, \+0.24 % from the dataset fps "
                                           r"100 .*output.fps_tolerance=0.002"):
        convert(bad)
    with pytest.raises(ConvertError, match="output.fps must be a positive whole number"):
        convert(ros2_export_cfg(tmp_path, "output.fps=29.97"))
    with pytest.raises(ConvertError, match=r"'overhead' runs at 100.239 Hz, \+234.13 % from the dataset fps 30 "
                                           r"\(output.fps=30"):
        convert(ros2_export_cfg(tmp_path, "output.fps=30"))
    assert not (tmp_path / "lr2").exists()
    summary = convert(ros2_export_cfg(tmp_path, "output.fps=101"))  # -0.75 % and -1.16 %: within 2 %
    assert "fps 101, output.fps=101" in summary


def ros2_export_cfg(tmp_path, *more):
    return convert_cfg("input=ros2", f"input.path={tmp_path / 'bag'}", "input.object=foam_ball", "output=lerobot",
                       f"output.root={tmp_path / 'lr2'}", "export.augment=downsample", "output.fps_tolerance=0.02",
                       *more)


def test_export_errors_leave_nothing(recording, tmp_path):
    out = tmp_path / "lr"
    with pytest.raises(ValueError, match="export.augment=nope"):
        export(recording, out, "nope")
    assert not out.exists()
    rec = write_synthetic_dataset(tmp_path / "mixed", n_episodes=1, duration=0.3, image_shape=SHAPE)
    text = (rec / "dataset.yaml").read_text().replace("gripper: 100.0", "gripper: 50.0")
    (rec / "dataset.yaml").write_text(text)
    with pytest.raises(Exception, match="gripper"):  # 50 Hz declared, 100 Hz measured: the loader names it
        export(rec, out, "downsample")
    assert not out.exists()
    with pytest.raises(ConvertError, match=r"output.fps_tolerance must be a relative rate difference >= 0"):
        export(recording, out, "downsample", "output.fps_tolerance=-1")
    assert not out.exists()


def test_import_refuses_what_is_not_a_15_vector_or_not_v3(recording, tmp_path):
    export(recording, tmp_path / "lr", "downsample")
    info_path = tmp_path / "lr/meta/info.json"
    info = json.loads(info_path.read_text())
    info["features"]["observation.state"]["shape"] = [6]
    info_path.write_text(json.dumps(info))
    out = tmp_path / "back"
    with pytest.raises(ConvertError, match=r"feature 'observation.state' has shape \[6\]"):
        convert(convert_cfg("input=lerobot", f"input.path={tmp_path / 'lr'}", f"output.root={out}"))
    info["features"]["observation.state"]["shape"] = [15]
    info_path.write_text(json.dumps(info))
    episodes = tmp_path / "lr/meta/episodes/chunk-000/file-000.parquet"
    table = pq.read_table(episodes)
    bad = table.set_column(table.column_names.index("dabi/meta"), "dabi/meta",
                           pa.array(["not json"] * table.num_rows))
    pq.write_table(bad, episodes)
    with pytest.raises(ConvertError, match=r"meta/episodes: episode 0: column dabi/meta is not a JSON mapping"):
        convert(convert_cfg("input=lerobot", f"input.path={tmp_path / 'lr'}", f"output.root={out}"))
    info["codebase_version"] = "v2.1"
    info_path.write_text(json.dumps(info))
    with pytest.raises(ConvertError, match="codebase_version is 'v2.1'"):
        convert(convert_cfg("input=lerobot", f"input.path={tmp_path / 'lr'}", f"output.root={out}"))
    assert not out.exists()


def test_app_exports_with_the_augmenter_named_by_export_augment(recording, tmp_path):
    import subprocess
    import sys

    out = tmp_path / "lr"
    proc = subprocess.run([sys.executable, "-m", "dabi_exp.convert", "input=dabi", f"input.path={recording}",
                           "output=lerobot", f"output.root={out}", "export.augment=forward",
                           f"hydra.run.dir={tmp_path / 'hydra'}"], check=False, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "meta/info.json").read_text())["total_episodes"] == 50
    bad = subprocess.run([sys.executable, "-m", "dabi_exp.convert", "input=dabi", f"input.path={recording}",
                          "output=lerobot", f"output.root={tmp_path / 'lr2'}", "export.augment=nope",
                          f"hydra.run.dir={tmp_path / 'hydra2'}"], check=False, capture_output=True, text=True,
                         timeout=300)
    assert bad.returncode == 2 and "export.augment=nope: no such augmenter config" in bad.stderr
    assert not (tmp_path / "lr2").exists()
