import os
import subprocess
import sys
from pathlib import Path

from test_report_helpers import make_job, make_sweep, results

from dabi_exp.table import main

REPO = Path(__file__).resolve().parents[1]


def test_table_app_on_a_sweep(tmp_path, capsys):
    sweep = make_sweep(tmp_path)
    assert main([str(sweep)]) == 0
    out, err = capsys.readouterr()
    assert "| **dabi (Method 3)** |" in out and "my_aug_s1_3" in out
    assert "problem(s)" in err
    for name in ("table2.md", "table2.csv", "table2.tex", "table2.png"):
        assert (sweep / name).is_file()


def test_table_app_out_and_default_cwd(tmp_path, monkeypatch, capsys):
    a = make_job(tmp_path, "a", [], results("dabi", 0, {"foam_ball": [5]}))
    b = make_job(tmp_path, "b", [], results("forward", 0, {"foam_ball": [2]}))
    assert main([str(a), str(b), "--out", str(tmp_path / "o")]) == 0
    assert (tmp_path / "o" / "table2.csv").is_file()
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main([str(a), str(b)]) == 0
    assert (work / "table2.md").is_file()


def test_table_app_exit_2_when_nothing_to_table(tmp_path, capsys):
    assert main([str(tmp_path / "missing")]) == 2
    assert "no such file or directory" in capsys.readouterr().err
    failed = make_job(tmp_path, "failed", ["augment=dabi"])
    assert main([str(failed)]) == 2
    err = capsys.readouterr().err
    assert "no job could be tabled" in err and "failed" in err
    assert not (failed / "table2.md").exists()


def test_python_dash_m_exit_codes(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    sweep = make_sweep(tmp_path)
    ok = subprocess.run([sys.executable, "-m", "dabi_exp.table", str(sweep)], env=env,
                        check=False, capture_output=True, text=True, timeout=60)
    assert ok.returncode == 0, ok.stderr
    assert "Table II" in ok.stdout
    bad = subprocess.run([sys.executable, "-m", "dabi_exp.table", str(tmp_path / "nope")], env=env,
                         check=False, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "nope" in bad.stderr


def test_failed_job_lines_do_not_depend_on_how_the_dirs_were_spelled(tmp_path, monkeypatch, capsys):
    # a study archive: <study>/runs/<sweep>, tabled into <study>; once by the runner with absolute
    # paths, once re-made by hand with relative ones from the repository root
    study = tmp_path / "repo" / "docs" / "study"
    make_sweep(study / "runs")
    assert main([str((study / "runs").resolve()), "--out", str(study.resolve())]) == 0
    by_runner = {n: (study / n).read_text() for n in ("table2.md", "table2.tex")}
    monkeypatch.chdir(tmp_path / "repo")
    assert main(["docs/study/runs", "--out", "docs/study"]) == 0
    capsys.readouterr()
    for name, text in by_runner.items():
        assert (study / name).read_text() == text, name
    md = by_runner["table2.md"]
    assert "- runs/sweep/my_aug_s1_3 (augment=my_aug seed=1): no eval/results.json" in md
    assert str(tmp_path) not in md and "docs/study" not in md


def test_shown_path_is_relative_to_the_table_folder_when_given(tmp_path):
    from dabi_exp.report.discovery import shown_path

    job = tmp_path / "runs" / "seed4" / "dabi_s4_0"
    assert shown_path(job) == str(job)
    assert shown_path(job, tmp_path) == os.path.join("runs", "seed4", "dabi_s4_0")
    assert shown_path(tmp_path / "elsewhere", tmp_path / "out") == os.path.join("..", "elsewhere")
    assert shown_path(tmp_path, tmp_path) == str(tmp_path)  # never a bare "."
