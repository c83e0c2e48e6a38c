import os
import subprocess
import sys
import textwrap
from pathlib import Path

from omegaconf import OmegaConf
from test_report_helpers import make_sweep

from dabi_exp.report.callback import Table2Callback

REPO = Path(__file__).resolve().parents[1]
FILES = ("table2.md", "table2.csv", "table2.tex", "table2.png")


def test_on_multirun_end_writes_tables_into_sweep_dir(tmp_path):
    sweep = make_sweep(tmp_path)
    cfg = OmegaConf.create({"hydra": {"sweep": {"dir": str(sweep), "subdir": "x"}}})
    Table2Callback().on_multirun_end(config=cfg, config_name="config")
    for name in FILES:
        assert (sweep / name).is_file()
    assert "my_aug_s1_3" in (sweep / "table2.md").read_text()


def test_callback_never_raises(tmp_path):
    cb = Table2Callback()
    cb.on_multirun_end(OmegaConf.create({}))
    cb.on_multirun_end(OmegaConf.create({"hydra": {"sweep": {"dir": str(tmp_path / "gone")}}}))
    cb.on_multirun_end(OmegaConf.create({"hydra": {"sweep": {"dir": "${oc.env:NO_SUCH_VAR_X}"}}}))
    cb.on_job_end(OmegaConf.create({"hydra": {"mode": "MULTIRUN", "sweep": {"dir": 3}}}), None)
    assert not (tmp_path / "gone").exists()


def test_on_job_end_only_in_multirun(tmp_path):
    sweep = make_sweep(tmp_path)
    cb = Table2Callback()
    cb.on_job_end(OmegaConf.create({"hydra": {"mode": "RUN", "sweep": {"dir": str(sweep)}}}), None)
    assert not (sweep / "table2.md").exists()
    Table2Callback(after_each_job=False).on_job_end(
        OmegaConf.create({"hydra": {"mode": "MULTIRUN", "sweep": {"dir": str(sweep)}}}), None)
    assert not (sweep / "table2.md").exists()
    cb.on_job_end(OmegaConf.create({"hydra": {"mode": "MULTIRUN", "sweep": {"dir": str(sweep)}}}), None)
    assert all((sweep / name).is_file() for name in FILES)


APP = """
import hydra
from hydra.core.hydra_config import HydraConfig
from pathlib import Path
from dabi_exp.formats.results import write_results

@hydra.main(version_base="1.3", config_path="conf", config_name="config")
def main(cfg):
    if cfg.fail:
        raise RuntimeError("job failed on purpose")
    stages = {"open": True, "pick": True, "move": True, "place": False, "close": False}
    write_results({"method": cfg.method, "seed": cfg.seed, "objects": [
        {"object": "foam_ball", "trained": True, "trials": [{"seed": 1, "stages": stages}]}]},
        Path(HydraConfig.get().runtime.output_dir) / "eval" / "results.json")

main()
"""

CONFIG = """
method: dabi
seed: 0
fail: false
hydra:
  sweep:
    dir: ${oc.env:SWEEP_ROOT}/multirun/${now:%H-%M-%S-%f}
    subdir: ${method}_s${seed}_${hydra.job.num}
  callbacks:
    table2:
      _target_: dabi_exp.report.callback.Table2Callback
"""


def test_real_hydra_multirun_with_a_failing_job(tmp_path):
    """Hydra's BasicSweeper raises on a failed job *before* on_multirun_end, so the tables must
    come from on_job_end; `now` in the sweep dir must resolve to the sweep's own dir."""
    (tmp_path / "conf").mkdir()
    (tmp_path / "conf" / "config.yaml").write_text(textwrap.dedent(CONFIG))
    (tmp_path / "app.py").write_text(APP)
    env = {**os.environ, "SWEEP_ROOT": str(tmp_path / "out"),
           "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.run(
        [sys.executable, "app.py", "-m", "method=dabi,my_aug", "fail=false,true"],
        cwd=tmp_path, env=env, check=False, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "job failed on purpose" in proc.stderr
    (sweep,) = (tmp_path / "out" / "multirun").iterdir()
    assert all((sweep / name).is_file() for name in FILES)
    csv_text = (sweep / "table2.csv").read_text()
    assert "dabi,foam_ball,true,100,100,100,0,0,0,1" in csv_text
    assert "my_aug,foam_ball,true" in csv_text
    md = (sweep / "table2.md").read_text()
    assert "dabi_s0_1 (method=dabi fail=true)" in md.lower() and "my_aug_s0_3" in md
    assert "listed in multirun.yaml" not in md  # every job has its dir
