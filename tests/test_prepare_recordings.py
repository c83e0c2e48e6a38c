"""Recordings are generated once per source config and shared by concurrent jobs."""

import subprocess
import sys
import textwrap

import pytest
from omegaconf import OmegaConf

from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.formats.recording import RecordingError, load_dataset
from dabi_exp.source import prepare_recordings, source_hash
from dabi_exp.source.synthetic import write_synthetic_dataset

REPO_CONF = str(CONF_DIR / "source" / "sim.yaml")


def tiny_sim_cfg():
    cfg = OmegaConf.load(REPO_CONF)
    cfg.objects = ["foam_ball"]
    cfg.image = {"height": 24, "width": 32}
    return cfg


def test_hash_ignores_root_but_not_content():
    a = tiny_sim_cfg()
    b = tiny_sim_cfg()
    b.root = "/somewhere/else"
    assert source_hash(a) == source_hash(b)
    b.seed = 1
    assert source_hash(a) != source_hash(b)


def test_real_source_is_validated_in_place(synthetic_root):
    cfg = OmegaConf.create({"kind": "real", "root": str(synthetic_root)})
    assert prepare_recordings(cfg, "/nonexistent-cache") == synthetic_root
    with pytest.raises(RecordingError, match="source.root does not exist"):
        prepare_recordings(OmegaConf.create({"kind": "real", "root": "/no/such/dir"}), "/tmp")
    with pytest.raises(ValueError, match="source.kind"):
        prepare_recordings(OmegaConf.create({"kind": "camera"}), "/tmp")


def test_explicit_root_holding_other_data_is_refused(tmp_path):
    root = write_synthetic_dataset(tmp_path / "other", n_episodes=1, duration=0.5, image_shape=(8, 8))
    cfg = tiny_sim_cfg()
    cfg.root = str(root)
    with pytest.raises(RecordingError, match="already holds other data"):
        prepare_recordings(cfg, tmp_path / "cache")


def test_concurrent_jobs_generate_once_and_share(tmp_path):
    script = textwrap.dedent(f"""
        import logging, sys
        logging.basicConfig(level=logging.INFO, stream=sys.stdout)
        from omegaconf import OmegaConf
        from dabi_exp.source import prepare_recordings
        cfg = OmegaConf.load({REPO_CONF!r})
        cfg.objects = ["foam_ball"]
        cfg.image = {{"height": 24, "width": 32}}
        print("ROOT", prepare_recordings(cfg, {str(tmp_path / 'cache')!r}, progress=False))
    """)
    procs = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    roots = {line.split(" ", 1)[1] for out in outs for line in out.splitlines() if line.startswith("ROOT ")}
    assert len(roots) == 1
    recorded = [out for out in outs if "Recorded " in out]
    reused = [out for out in outs if "Reusing recordings" in out]
    assert len(recorded) == 1 and len(reused) == 1, outs
    dirs = [p for p in (tmp_path / "cache" / "recordings").iterdir() if not p.name.endswith(".lock")]
    assert len(dirs) == 1  # no temp dir left behind
    episodes = load_dataset(roots.pop())
    assert len(episodes) == 1 and episodes[0].meta["stages"]["close"] is True
