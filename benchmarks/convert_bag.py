"""A rosbag2 through `dabi_exp.convert` and out to LeRobot v3.0, with the figures printed.

    OMP_NUM_THREADS=1 python benchmarks/convert_bag.py [--seconds 10] [--storage mcap] [--image jpeg]

1. writes a bag like a bilateral rig's (2 JointState topics at 1 kHz, 2 cameras at 100 Hz) with
   rosbags' Writer from a synthetic episode;
2. converts it (input=ros2 -> dabi recording): samples, measured rates, frames, time taken;
3. exports the recording with export.augment=dabi (output=lerobot) and opens the result with
   pyarrow and PyAV only: row counts, features, video codec and frame counts.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import av
import numpy as np
import pyarrow.parquet as pq
from hydra import compose, initialize_config_dir

from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.formats.convert import convert
from dabi_exp.formats.ros2_writer import write_episode_bag
from dabi_exp.formats.recording import load_dataset
from dabi_exp.source.synthetic import synthetic_episode

CONF = str(CONF_DIR)


def cfg(*overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose("convert", overrides=list(overrides))


def size_mb(path: Path) -> float:
    files = [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()]
    return sum(p.stat().st_size for p in files) / 2**20


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--storage", default="mcap", choices=["mcap", "sqlite3"])
    p.add_argument("--image", default="jpeg", choices=["jpeg", "png", "rgb8", "bgr8", "mono8"])
    p.add_argument("--height", type=int, default=96)
    p.add_argument("--width", type=int, default=128)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ep = synthetic_episode(duration=args.seconds, image_shape=(args.height, args.width))
        t = time.perf_counter()
        bag = write_episode_bag(ep, tmp / "demo_bag", storage=args.storage, image=args.image)
        print(f"bag: {args.storage}, {args.image} frames, {size_mb(bag):.1f} MB, "
              f"{2 * len(ep.robot_t)} JointState + {sum(len(c.t) for c in ep.cameras.values())} image messages, "
              f"written in {time.perf_counter() - t:.2f} s")

        t = time.perf_counter()
        topic = "/{}/image_raw" + ("/compressed" if args.image in ("jpeg", "png") else "")
        summary = convert(cfg("input=ros2", f"input.path={bag}", "input.object=foam_ball",
                              f"input.cameras={{overhead:{topic.format('overhead')},gripper:{topic.format('gripper')}}}",
                              f"output.root={tmp / 'rec'}"))
        wall = time.perf_counter() - t
        print(summary)
        (rec,) = load_dataset(tmp / "rec")
        msgs = 2 * len(rec.robot_t) + sum(len(c.t) for c in rec.cameras.values())
        print(f"converted: {len(rec.robot_t)} robot samples at {1 / np.median(np.diff(rec.robot_t)):.1f} Hz, "
              + ", ".join(f"{n} {len(c.t)} frames at {1 / np.median(np.diff(c.t)):.1f} Hz" for n, c in rec.cameras.items())
              + f"; {wall:.2f} s wall = {msgs / wall:.0f} messages/s; recording {size_mb(tmp / 'rec'):.1f} MB")
        print(f"robot.csv vs the source: max |leader diff| {np.abs(rec.leader - ep.leader).max():.3g}, "
              f"max |t diff| {np.abs(rec.robot_t - ep.robot_t).max():.3g} s")

        t = time.perf_counter()
        print(convert(cfg("input=dabi", f"input.path={tmp / 'rec'}", "output=lerobot",
                          f"output.root={tmp / 'lr'}", "export.augment=dabi")))
        print(f"export wall {time.perf_counter() - t:.2f} s, dataset {size_mb(tmp / 'lr'):.1f} MB")
        lr = tmp / "lr"
        info = json.loads((lr / "meta/info.json").read_text())
        data = pq.read_table(lr / "data/chunk-000/file-000.parquet")
        eps = pq.read_table(lr / "meta/episodes/chunk-000/file-000.parquet")
        print(f"pyarrow: data {data.num_rows} rows x {data.num_columns} columns "
              f"(info.json total_frames {info['total_frames']}); meta/episodes {eps.num_rows} rows "
              f"(total_episodes {info['total_episodes']}), lengths sum {sum(eps.column('length').to_pylist())}")
        for field in data.schema:
            print(f"  {field.name}: {field.type}")
        for key in [k for k, f in info["features"].items() if f["dtype"] == "video"]:
            path = lr / info["video_path"].format(video_key=key, chunk_index=0, file_index=0)
            with av.open(str(path)) as c:
                s = c.streams.video[0]
                n = sum(1 for _ in c.decode(s))
                print(f"PyAV: {key}: {s.codec_context.name} {s.codec_context.pix_fmt} "
                      f"{s.codec_context.width}x{s.codec_context.height} at {float(s.average_rate):g} fps, "
                      f"{n} frames decoded, {size_mb(path):.2f} MB")


if __name__ == "__main__":
    main()
