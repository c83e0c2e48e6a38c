"""Checkpoints survive kills: atomic saves in the checkpoint dir, verified resume with fallback."""

import logging
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
import torch

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.policy import load_policy, train_policy
from dabi_exp.policy.checkpoints import (
    TMP_PREFIX,
    atomic_torch_save,
    checkpoint_problem,
    clean_leftovers,
    pick_resume_checkpoint,
)
from dabi_exp.policy.synthetic import SyntheticDataModule

from test_policy_training import make_cfg


def test_a_failed_save_keeps_the_old_file_and_leaves_no_temp(tmp_path, monkeypatch):
    path = tmp_path / "last.ckpt"
    atomic_torch_save({"v": torch.ones(3)}, path)

    def torn(obj, f):
        f.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", torn)
    with pytest.raises(OSError, match="disk full"):
        atomic_torch_save({"v": torch.zeros(3)}, path)
    monkeypatch.undo()
    assert torch.equal(torch.load(path, weights_only=True)["v"], torch.ones(3))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["last.ckpt", "last.ckpt.sha256"]
    assert checkpoint_problem(path) is None or "not resumable" in checkpoint_problem(path)  # hash intact


def test_torn_last_ckpt_resumes_from_the_newest_intact_one(tmp_path, caplog):
    run = tmp_path / "run"
    train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=6)), SyntheticDataModule(), run)  # val every 3 -> best-*.ckpt
    ckpts = run / "checkpoints"
    best = sorted(ckpts.glob("best-*.ckpt"))
    assert best and checkpoint_problem(best[0]) is None
    (ckpts / "last.ckpt").write_bytes(b"")  # what a kill during a cross-FS copy leaves
    (ckpts / f"{TMP_PREFIX}last.ckpt.x.tmp").write_bytes(b"half")  # an interrupted save's temp
    with caplog.at_level(logging.WARNING):
        last = train_policy(TrainingPlan.from_cfg(make_cfg(max_steps=9)), SyntheticDataModule(), run, resume=True)
    assert "last.ckpt: empty file (0 bytes)" in caplog.text
    assert f"resuming from the newest intact checkpoint {best[-1]}" in caplog.text
    assert torch.load(last, weights_only=True)["global_step"] == 9
    assert not list(ckpts.glob(f"{TMP_PREFIX}*"))
    prov = load_policy(last).provenance  # what trained it, loadable with weights_only
    assert prov["threads"] == torch.get_num_threads() and prov["torch"] == str(torch.__version__)
    assert prov["code_version"].startswith("0.")


def test_no_intact_checkpoint_starts_over_and_says_so(tmp_path, caplog):
    ckpts = tmp_path / "checkpoints"
    ckpts.mkdir()
    (ckpts / "last.ckpt").write_bytes(b"\x80\x02garbage")
    with caplog.at_level(logging.WARNING):
        assert pick_resume_checkpoint(ckpts) is None
    assert "no intact checkpoint" in caplog.text and "unreadable" in caplog.text


def test_clean_leftovers_only_touches_temp_files(tmp_path):
    (tmp_path / "last.ckpt").write_bytes(b"x")
    (tmp_path / f"{TMP_PREFIX}last.ckpt.abc.tmp").write_bytes(b"y")
    (tmp_path / f"{TMP_PREFIX}last.ckpt.pending.tmp.sha256").write_text("x")
    assert sorted(p.name for p in clean_leftovers(tmp_path)) == [f"{TMP_PREFIX}last.ckpt.abc.tmp",
                                                                 f"{TMP_PREFIX}last.ckpt.pending.tmp.sha256"]
    assert [p.name for p in tmp_path.iterdir()] == ["last.ckpt"]


@pytest.mark.slow
def test_kill_during_save_leaves_an_intact_checkpoint(tmp_path):
    # a writer saving a large checkpoint over and over, SIGKILLed mid-way
    path = tmp_path / "last.ckpt"
    code = textwrap.dedent(f"""
        import torch
        from dabi_exp.policy.checkpoints import atomic_torch_save
        big = torch.randn(40_000_000)
        i = 0
        while True:
            i += 1
            atomic_torch_save({{"global_step": i, "state_dict": {{"w": big}}, "loops": {{}}, "optimizer_states": []}},
                              {str(path)!r})
            print(i, flush=True)
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.stdout.readline().strip() == "1"  # one complete save
    time.sleep(0.3)  # into the next save
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert checkpoint_problem(path) is None  # its SHA-256 sidecar matches whenever the kill came
    clean_leftovers(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["last.ckpt", "last.ckpt.sha256"]


def _fake_ckpt(step):
    return {"global_step": step, "state_dict": {"w": torch.full((64,), float(step))}, "loops": {},
            "optimizer_states": []}


def test_flipped_bytes_are_named_and_resume_falls_back_to_the_newest_intact(tmp_path, caplog):
    from dabi_exp.policy.checkpoints import sidecar

    atomic_torch_save(_fake_ckpt(3), tmp_path / "best-3.ckpt")
    atomic_torch_save(_fake_ckpt(5), tmp_path / "step_5.ckpt")
    atomic_torch_save(_fake_ckpt(8), tmp_path / "last.ckpt")
    assert sidecar(tmp_path / "last.ckpt").read_text().split()[1] == "last.ckpt"  # sha256sum format
    data = bytearray((tmp_path / "last.ckpt").read_bytes())
    data[-200] ^= 0x01  # one bit, same size: torch.load may well still read it
    (tmp_path / "last.ckpt").write_bytes(bytes(data))
    assert "corrupt: SHA-256" in checkpoint_problem(tmp_path / "last.ckpt")
    with caplog.at_level(logging.WARNING):
        assert pick_resume_checkpoint(tmp_path) == tmp_path / "step_5.ckpt"
    assert "last.ckpt: corrupt: SHA-256" in caplog.text and "step_5.ckpt (step 5)" in caplog.text


def test_a_kill_between_sidecar_and_rename_leaves_a_matching_pair(tmp_path, monkeypatch):
    from dabi_exp.policy import checkpoints as ck

    path = tmp_path / "last.ckpt"
    atomic_torch_save(_fake_ckpt(1), path)
    real_replace = os.replace

    def killed(src, dst):
        if str(dst) == str(path):  # the sidecar already lists both hashes; this rename never happens
            raise KeyboardInterrupt
        return real_replace(src, dst)

    monkeypatch.setattr(ck.os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        atomic_torch_save(_fake_ckpt(2), path)
    monkeypatch.setattr(ck.os, "replace", real_replace)
    assert checkpoint_problem(path) is None and len(ck.recorded_hashes(path)) == 2
    assert torch.load(path, weights_only=True)["global_step"] == 1


@pytest.mark.parametrize("where", ["write", "fsync"])
def test_a_full_disk_during_a_checkpoint_keeps_the_previous_one_and_says_so(tmp_path, monkeypatch, where):
    import errno

    from dabi_exp.util.atomic_io import DiskFullError

    path = tmp_path / "last.ckpt"
    atomic_torch_save(_fake_ckpt(1), path)
    before = path.read_bytes()

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    if where == "fsync":
        monkeypatch.setattr(os, "fsync", full)
    else:
        monkeypatch.setattr(torch, "save", lambda obj, f: (f.write(b"x" * 100), full()))
    with pytest.raises(DiskFullError, match=r"no space left on the device while writing .*last\.ckpt.*"
                                            r"the previous file is intact"):
        atomic_torch_save(_fake_ckpt(2), path)
    monkeypatch.undo()
    assert path.read_bytes() == before and checkpoint_problem(path) is None
    clean_leftovers(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["last.ckpt", "last.ckpt.sha256"]


def test_a_full_disk_during_a_results_write_keeps_the_previous_results(tmp_path, monkeypatch):
    import errno
    import json

    from dabi_exp.util.atomic_io import DiskFullError
    from dabi_exp.formats.results import write_results

    path = tmp_path / "eval" / "results.json"
    old = {"method": "dabi", "seed": 0, "objects": []}
    write_results(old, path)

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)  # where a full disk shows up for buffered writes
    with pytest.raises(DiskFullError, match=r"results\.json \(the previous file is intact"):
        write_results({**old, "seed": 1}, path)
    monkeypatch.undo()
    assert json.loads(path.read_text()) == old
    assert [p.name for p in path.parent.iterdir()] == ["results.json"]


def test_provenance_names_the_code_at_the_start_of_training(monkeypatch):
    from dabi_exp.policy.checkpoints import ProvenanceCallback
    from dabi_exp.util import provenance as prov

    head = {"now": "0.1.0+git.aaaaaaa"}  # what git describe would say at each moment
    monkeypatch.setattr(prov, "code_version", prov.functools.lru_cache(maxsize=1)(lambda: head["now"]))
    ProvenanceCallback().on_fit_start(None, None)  # training starts at aaaaaaa
    head["now"] = "0.1.0+git.bbbbbbb"  # a commit while it trains
    saved: dict = {}
    ProvenanceCallback().on_save_checkpoint(None, None, saved)
    assert saved["provenance"]["code_version"] == "0.1.0+git.aaaaaaa"
