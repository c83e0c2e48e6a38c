"""A table of best-val runs says what the selection saw (caption note from results.json)."""

import json

from dabi_exp.evaluation.checkpoints import SELECTION_NOTES, protocol_fields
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
