import csv
import math

from test_report_helpers import make_sweep

from dabi_exp.report.aggregate import build_collection, collect
from dabi_exp.report.render import CSV_COLUMNS, format_markdown, resolution_note, write_tables
from dabi_exp.report.seeds import Comparison

CONTRACT_COLUMNS = ["method", "object", "trained", "open", "pick", "move", "place", "close",
                    "total", "trials"]


def test_write_tables_writes_the_table_statistics_and_plot_files(tmp_path):
    col = collect([make_sweep(tmp_path)])
    out = tmp_path / "out"
    paths = write_tables(col, out)
    names = {"md": "table2.md", "csv": "table2.csv", "tex": "table2.tex", "png": "table2.png",
             "summary": "summary.csv", "comparisons": "comparisons.csv", "seeds_png": "seeds.png"}
    assert set(paths) == set(names)  # one checkpoint per run: no budget curve
    for key, name in names.items():
        assert paths[key] == out / name and paths[key].stat().st_size > 0
    for key in ("png", "seeds_png"):
        assert paths[key].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.iterdir()) == sorted(names.values())  # no tmp files left


def test_csv_contract(tmp_path):
    paths = write_tables(collect([make_sweep(tmp_path)]), tmp_path / "out")
    with open(paths["csv"], newline="") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == CONTRACT_COLUMNS == list(CSV_COLUMNS)
        rows = list(reader)
    assert [(r["method"], r["object"]) for r in rows] == [
        ("dabi", "foam_ball"), ("dabi", "bottle_cap"), ("my_aug", "red_bouncy")]
    foam = rows[0]
    assert foam["trained"] == "true" and rows[1]["trained"] == "false"
    assert [float(foam[k]) for k in ("open", "pick", "move", "place", "close", "total")] == [
        100, 100, 70, 60, 60, 60]  # pooled over both seeds
    assert foam["trials"] == "10"
    assert rows[2]["method"] == "my_aug" and float(rows[2]["total"]) == 20


def test_markdown_has_paper_numbers_ci_and_problems(tmp_path):
    col = collect([make_sweep(tmp_path)])
    md = format_markdown(col)
    foam_line = next(line for line in md.splitlines() if "Foam ball" in line)
    assert "dabi (Method 3)" in foam_line
    assert "60 ± 28.3 (100)" in foam_line  # close: ours mean ± std (paper)
    assert "| 10 |" in foam_line
    red_line = next(line for line in md.splitlines() if "Red bouncy" in line)
    assert "**my_aug**" in red_line and "20 (—)" in red_line
    assert "*Untrained*" in md and "*All*" in md
    assert "48.1–85.5" in md  # Wilson CI of dabi's 14/20
    assert "### Failed or missing jobs" in md
    assert md.index("my_aug_s1_3") > md.index("### Failed or missing jobs")
    assert "downsample_s0_4" in md


def test_latex_escapes_and_looks_compilable(tmp_path):
    paths = write_tables(collect([make_sweep(tmp_path)]), tmp_path / "out")
    tex = paths["tex"].read_text()
    assert r"my\_aug" in tex and "my_aug" not in tex.replace(r"my\_aug", "")
    # stage table, seed summary, comparisons
    assert tex.count(r"\begin{tabular}") == tex.count(r"\end{tabular}") == 3
    assert r"$60 \pm 28.3$ (100)" in tex
    assert "±" not in tex and "—" not in tex and tex.isascii()
    for line in tex.splitlines():
        if "&" in line and line.rstrip().endswith("\\\\") and "multicolumn" not in line:
            # 10-col table, 9-col seed summary, 8-col comparisons
            assert line.count("&") - line.count(r"\&") in (9, 8, 7)


def test_empty_collection_still_renders(tmp_path):
    col = build_collection([], ["x: no eval/results.json"])
    paths = write_tables(col, tmp_path)
    assert "No results to table." in paths["md"].read_text()
    assert paths["csv"].read_text().strip() == ",".join(CONTRACT_COLUMNS)
    assert paths["png"].stat().st_size > 0


def test_run_table_for_the_train_app(tmp_path):
    from test_report_helpers import make_job, results

    from dabi_exp.report import run_table

    job = make_job(tmp_path, "dabi_s0_0", ["augment=dabi"], results("dabi", 0, {"eye_cream": [5, 4]}))
    text = run_table(job)
    assert "Eye cream" in text and "50 (100)" in text
    assert (job / "table2.csv").is_file()
    assert "nothing_here: does not exist" in run_table(tmp_path / "nothing_here", write_files=False)


def test_resolution_note_says_when_the_design_cannot_resolve_a_pair():
    def family(n_seeds, n_pairs):
        return [Comparison(f"a{i}", f"b{i}", list(range(n_seeds)), 1.0, 0.0, 2.0, 0.5, True)
                for i in range(n_pairs)]

    six = resolution_note(family(6, 15))
    assert "15 pairs over at most 6 seeds" in six and "no Holm-adjusted p below 0.469" in six
    assert "no pair can be called resolved" in six and "at least 10 seeds" in six
    ten = resolution_note(family(10, 15))
    assert "below 0.0293; a pair is called resolved at p (Holm) < 0.05." in ten
    assert "cannot" not in ten and "no pair" not in ten
    untested = family(0, 3)
    for c in untested:
        c.p_value = math.nan
    assert resolution_note(untested) == "" and resolution_note([]) == ""
    one = resolution_note(family(1, 1))
    assert "1 pair over at most 1 seed, so no p can be below 1" in one and "at least 6 seeds" in one
