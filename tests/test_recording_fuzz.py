"""Loader fuzz: random mutations of a valid recording either load or raise RecordingError naming
the file at fault -- never UnicodeDecodeError, TypeError, KeyError, ... (seeded, so a failure
reproduces with the printed seed)."""

import random
import shutil

import numpy as np
import pytest
import yaml

from dabi_exp.formats.recording import RecordingError, load_dataset, load_episode
from dabi_exp.source.synthetic import write_synthetic_dataset

N_MUTATIONS = 120
TOKENS = ["1e39", "-1e39", "3.5e38", "nan", "inf", "-inf", "", "abc", "1,2", "0x10", "1e-400", "--1",
          "\u00e9", " ", "1e308", "7"]
BAD_BYTES = [b"\xff", b"\xfe\xff", b"\xc3\x28", b"\x80abc", b"\xed\xa0\x80", b"\x00"]
YAML_VALUES = [None, 5, -1, 0, 1e39, "x", "", [], {}, True, [1, 2], {"a": 1}, "\u00e9", ["j"] * 5, list(range(5))]


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuzz") / "rec"
    write_synthetic_dataset(root, n_episodes=1, duration=0.3, image_shape=(8, 12))
    load_dataset(root)  # valid as written
    return root


def _text_files(root):
    return sorted(p for p in root.rglob("*") if p.suffix in (".yaml", ".csv") and ".cache" not in p.parts)


def _mutate_csv(path, rng):
    lines = path.read_bytes().split(b"\n")
    kind = rng.choice(["token", "token", "bytes", "drop_line", "dup_line", "swap_lines", "truncate",
                       "header_bytes", "frame_column"])
    if kind in ("token", "frame_column"):
        row = rng.randrange(1, max(2, len(lines) - 1))
        fields = lines[row].split(b",")
        col = 0 if kind == "frame_column" else rng.randrange(len(fields))
        fields[col] = rng.choice(TOKENS + ["3", "-1", "0.5", "100"]).encode()
        lines[row] = b",".join(fields)
    elif kind == "bytes":
        row = rng.randrange(len(lines))
        pos = rng.randrange(len(lines[row]) + 1)
        lines[row] = lines[row][:pos] + rng.choice(BAD_BYTES) + lines[row][pos:]
    elif kind == "header_bytes":
        lines[0] = lines[0][:3] + rng.choice(BAD_BYTES) + lines[0][3:]
    elif kind == "drop_line":
        del lines[rng.randrange(len(lines))]
    elif kind == "dup_line":
        i = rng.randrange(len(lines))
        lines.insert(i, lines[i])
    elif kind == "swap_lines" and len(lines) > 3:
        i = rng.randrange(1, len(lines) - 2)
        lines[i], lines[i + 1] = lines[i + 1], lines[i]
    elif kind == "truncate":
        data = b"\n".join(lines)
        path.write_bytes(data[: rng.randrange(len(data))])
        return kind
    path.write_bytes(b"\n".join(lines))
    return kind


def _mutate_yaml(path, rng):
    kind = rng.choice(["value", "value", "value", "bytes", "garbage", "drop_key"])
    if kind == "bytes":
        data = path.read_bytes()
        pos = rng.randrange(len(data) + 1)
        path.write_bytes(data[:pos] + rng.choice(BAD_BYTES) + data[pos:])
        return kind
    if kind == "garbage":
        path.write_text(rng.choice(["[1, 2", "- a\n- b\n", "42", ": :", "a: [", "!!python/object:os.system {}"]))
        return kind
    data = yaml.safe_load(path.read_text())
    key = rng.choice(sorted(data))
    if kind == "drop_key":
        del data[key]
    elif isinstance(data[key], dict) and data[key] and rng.random() < 0.5:
        sub = rng.choice(sorted(data[key]))
        data[key][sub] = rng.choice(YAML_VALUES)
    else:
        data[key] = rng.choice(YAML_VALUES)
    path.write_text(yaml.safe_dump(data))
    return kind


def test_mutated_recordings_load_or_raise_recording_error(pristine, tmp_path):
    rng = random.Random(20261214)
    escaped = []
    for i in range(N_MUTATIONS):
        root = tmp_path / f"m{i}"
        shutil.copytree(pristine, root)
        target = rng.choice(_text_files(root))
        kind = (_mutate_yaml if target.suffix == ".yaml" else _mutate_csv)(target, rng)
        what = f"mutation {i} ({kind} in {target.relative_to(root)})"
        try:
            episodes = load_dataset(root)
        except RecordingError as e:
            if str(root) not in str(e):
                escaped.append(f"{what}: message names no file under the dataset: {e}")
        except Exception as e:  # noqa: BLE001 - the point of the test
            escaped.append(f"{what}: {type(e).__name__}: {e}")
        else:  # whatever loads must be what the contract promises
            for ep in episodes:
                if not (np.isfinite(ep.leader).all() and np.isfinite(ep.follower).all()
                        and np.all(np.diff(ep.robot_t) > 0)):
                    escaped.append(f"{what}: loaded with non-finite or non-increasing values")
        shutil.rmtree(root)
    assert not escaped, "\n".join(escaped)


@pytest.mark.parametrize("case,match", [
    ("meta_utf8", r"meta.yaml: not UTF-8"),
    ("dataset_utf8", r"dataset.yaml: not UTF-8"),
    ("header_utf8", r"timestamps.csv: header is not UTF-8"),
    ("joints_null", r"dataset.yaml: field 'joints' must list 5 joint names, got None"),
    ("joints_int", r"dataset.yaml: field 'joints' must list 5 joint names, got 3"),
    ("float32_overflow", r"robot.csv: value 1e\+39 in column 'leader_angle_0', data row 2, overflows float32"),
    ("frame_column", r"timestamps.csv: column 'frame' must number the frames 0, 1, 2, \.\.\. in order; "
                     r"data row 3 has 7, expected 2"),
])
def test_probe_cases_name_the_file(pristine, tmp_path, case, match):
    root = tmp_path / "rec"
    shutil.copytree(pristine, root)
    ep = root / "episode_0000"
    ts = ep / "cameras" / "gripper" / "timestamps.csv"
    if case == "meta_utf8":
        (ep / "meta.yaml").write_bytes(b"object: foam\xff_ball\n")
    elif case == "dataset_utf8":
        (root / "dataset.yaml").write_bytes((root / "dataset.yaml").read_bytes() + b"# \xc3\x28\n")
    elif case == "header_utf8":
        ts.write_bytes(b"fr\xffame,t\n" + ts.read_bytes().split(b"\n", 1)[1])
    elif case in ("joints_null", "joints_int"):
        info = yaml.safe_load((root / "dataset.yaml").read_text())
        info["joints"] = None if case == "joints_null" else 3
        (root / "dataset.yaml").write_text(yaml.safe_dump(info))
    elif case == "float32_overflow":
        lines = (ep / "robot.csv").read_text().splitlines()
        f = lines[2].split(",")
        f[1] = "1e39"
        lines[2] = ",".join(f)
        (ep / "robot.csv").write_text("\n".join(lines) + "\n")
    elif case == "frame_column":
        lines = ts.read_text().splitlines()
        lines[3] = "7," + lines[3].split(",")[1]
        ts.write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordingError, match=match):
        load_episode(ep)
