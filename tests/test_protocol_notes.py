"""A table of best-val runs says what the selection saw (caption note from results.json)."""

import json

from dabi_exp.evaluation.checkpoints import SELECTION_NOTES, protocol_fields, selection_note
from dabi_exp.policy.checkpoint_rule import Selected
from dabi_exp.report import collect
from dabi_exp.report.render import format_latex, format_markdown

STAGES = {"open": True, "pick": False, "move": False, "place": False, "close": False}


def write_run(root, method, seed, extra):
    results = {"method": method, "seed": seed,
               "objects": [{"object": "foam_ball", "trained": True, "trials": [{"seed": 1, "stages": STAGES}]}],
               **extra}
    path = root / f"{method}_s{seed}" / "eval" / "results.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(results))
    (root / f"{method}_s{seed}" / "config_resolved.yaml").write_text("seed: 0\n")


def test_best_val_on_copies_is_named_in_the_table_caption(tmp_path):
    record = {"optimizer_steps": 40, "checkpoint_rule": "best_val", "budget": {}, "epochs_run": 8}
    best = protocol_fields(record, Selected("best_val", tmp_path / "best-20.ckpt", 20, 0.5), False, "copies")
    assert best["checkpoint_step"] == 20 and best["steps"] == 20 and best["checkpoint_val_loss"] == 0.5
    assert "near-copies of the training data" in best["checkpoint_selection_note"]
    last = protocol_fields(record, Selected("last", tmp_path / "last.ckpt", 40), False, "copies")
    assert "checkpoint_selection_note" not in last
    write_run(tmp_path, "dabi", 0, best)
    write_run(tmp_path, "downsample", 0, best)
    md = format_markdown(collect([tmp_path]))
    assert f"Checkpoint selection (dabi, downsample): {SELECTION_NOTES['copies']}." in md or \
        f"Checkpoint selection (downsample, dabi): {SELECTION_NOTES['copies']}." in md
    assert "near-copies of the training data" in format_latex(collect([tmp_path]))
    clean = tmp_path / "clean"
    clean.mkdir()
    write_run(clean, "dabi", 0, last)
    assert "Checkpoint selection" not in format_markdown(collect([clean]))


def test_a_copy_split_that_held_out_whole_demos_says_the_run_differs_in_data(tmp_path):
    # downsample under table2_act: one copy per demo, so the 80/20 split over copies holds out 8 of 40 demos
    record = {"optimizer_steps": 40, "checkpoint_rule": "best_val", "budget": {}, "epochs_run": 8,
              "demo_coverage": {"demos": 40, "demos_trained": 32, "demos_held_out": 8}}
    fields = protocol_fields(record, Selected("best_val", tmp_path / "b.ckpt", 20, 0.5), False, "copies")
    note = fields["checkpoint_selection_note"]
    assert note.startswith(SELECTION_NOTES["copies"]) and "trained on 32 of them" in note
    assert "8 of its 40 demonstrations" in note and fields["training"]["demo_coverage"]["demos_trained"] == 32
    # a many-copy method that kept every demo in training gets the plain note
    kept_all = {"demos": 40, "demos_trained": 40, "demos_held_out": 0}
    assert selection_note("copies", kept_all) == SELECTION_NOTES["copies"]
    assert selection_note("episodes", {"demos": 40, "demos_trained": 32, "demos_held_out": 8}) == \
        SELECTION_NOTES["episodes"]
