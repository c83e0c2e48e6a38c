"""Recording sim demos on several processes gives the same dataset as one process."""

import filecmp
from pathlib import Path

import pytest
from omegaconf import OmegaConf
from test_prepare_recordings import tiny_sim_cfg

from dabi_exp.source.parallel_record import _merge, record_parallel, resolve_workers
from dabi_exp.tasks.put_in_drawer.recorder import record_sim_dataset


def _same_tree(a: Path, b: Path) -> list[str]:
    """Relative paths whose presence or bytes differ between two directory trees (the frame
    caches' key files hold source mtimes, which differ between any two recordings)."""
    files = lambda root: {p.relative_to(root) for p in root.rglob("*")
                          if p.is_file() and p.name != "frames.json"}
    fa, fb = files(a), files(b)
    diff = [str(p) for p in sorted(fa ^ fb)]
    diff += [str(p) for p in sorted(fa & fb) if not filecmp.cmp(a / p, b / p, shallow=False)]
    return diff


def test_two_processes_record_the_same_bytes_as_one(tmp_path):
    cfg = tiny_sim_cfg()
    cfg.objects = ["red_bouncy", "foam_ball"]  # not in catalogue order: seeds follow the catalogue
    one, two = tmp_path / "one", tmp_path / "two"
    record_sim_dataset(OmegaConf.create(OmegaConf.to_container(cfg)), one, progress=False)
    two.mkdir()
    record_parallel("dabi_exp.tasks.put_in_drawer.recorder.record_sim_dataset", cfg, two, 2, progress=False)
    assert sorted(p.name for p in two.iterdir()) == ["dataset.yaml", "episode_0000", "episode_0001"]
    assert _same_tree(one, two) == []


def test_workers_are_resolved_and_checked():
    assert resolve_workers("auto", 8, cores=2) == 2
    assert resolve_workers("auto", 1, cores=16) == 1  # never more workers than objects
    assert resolve_workers(3, 8) == 3
    for bad in (0, -1, 1.5, "two", True):
        with pytest.raises(ValueError, match="record_workers"):
            resolve_workers(bad, 8)


def _part(root: Path, objects: list[str], extra: str | None = None) -> Path:
    root.mkdir(parents=True)
    (root / "dataset.yaml").write_text("x: 1\n")
    for i, name in enumerate(objects):
        (root / f"episode_{i:04d}").mkdir()
        (root / f"episode_{i:04d}" / "meta.yaml").write_text(f"object: {name}\n")
    if extra:
        (root / extra).write_text("")
    return root


def test_merge_puts_each_share_back_in_catalogue_order(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    parts = [_part(out / ".part0", ["a", "a", "c", "c"]), _part(out / ".part1", ["b", "b"])]
    _merge(parts, [["a", "c"], ["b"]], ["a", "b", "c"], 2, out)
    got = {p.name: (p / "meta.yaml").read_text().split()[1] for p in out.glob("episode_*")}
    assert got == {"episode_0000": "a", "episode_0001": "a", "episode_0002": "b", "episode_0003": "b",
                   "episode_0004": "c", "episode_0005": "c"}
    assert not (out / ".part0").exists() and (out / "dataset.yaml").is_file()


@pytest.mark.parametrize("objects, extra, match", [
    (["a"], None, "1 episodes for 1 objects x 2 demos"),          # a recorder that skips a demo
    (["a", "b"], None, "names object 'b', expected 'a'"),          # out of order
    (["a", "a"], "notes.txt", "notes.txt"),                        # a file the merge would lose
])
def test_merge_refuses_a_recorder_that_does_not_follow_the_loop(tmp_path, objects, extra, match):
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(RuntimeError, match=match):
        _merge([_part(out / ".part0", objects, extra)], [["a"]], ["a"], 2, out)


def test_prepare_recordings_hands_a_multi_object_source_to_the_workers(tmp_path, monkeypatch):
    import dabi_exp.source.parallel_record as pr
    from dabi_exp.source import prepare_recordings
    from dabi_exp.source.synthetic import write_synthetic_dataset

    calls = []

    def fake(recorder, source_cfg, out, workers, progress=True):
        calls.append((recorder, workers))
        write_synthetic_dataset(out, n_episodes=2, duration=0.3, image_shape=(8, 12))

    monkeypatch.setattr(pr, "record_parallel", fake)
    cfg = tiny_sim_cfg()
    cfg.objects = ["red_bouncy", "foam_ball", "table_tennis"]
    prepare_recordings(cfg, tmp_path / "a", progress=False, workers=2)
    assert calls == [("dabi_exp.tasks.put_in_drawer.recorder.record_sim_dataset", 2)]
    cfg.objects = ["foam_ball"]  # one object: one process, no pool

    def one_process(c, root, progress=True):
        write_synthetic_dataset(root, n_episodes=1, duration=0.3, image_shape=(8, 12))

    one_process.parallel_by_object = True  # eligible, so only the object count keeps it in-process
    monkeypatch.setattr("dabi_exp.tasks.put_in_drawer.recorder.record_sim_dataset", one_process)
    prepare_recordings(cfg, tmp_path / "b", progress=False, workers=2)
    assert len(calls) == 1


def test_only_a_recorder_built_on_the_shared_loop_runs_in_parallel():
    from dabi_exp.source.parallel_record import parallel_by_object
    from dabi_exp.tasks.wipe.recorder import record_wipe_dataset

    cfg = OmegaConf.create({"objects": ["a", "b"], "demos_per_object": 2})
    assert parallel_by_object(record_sim_dataset, cfg) and parallel_by_object(record_wipe_dataset, cfg)
    assert not parallel_by_object(lambda source_cfg, root, progress=True: None, cfg)  # a user's own
    assert not parallel_by_object(record_sim_dataset, OmegaConf.create({"objects": ["a", "b"]}))
