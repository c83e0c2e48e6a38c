"""Caption notes the protocol asks every table to carry (from the runs' results.json).

A run whose checkpoint was chosen on validation loss records what that validation set was
(``checkpoint_selection_note``, written by ``dabi_exp.evaluation.checkpoints``); a table of such
runs must say so, e.g. that ``experiment=table2_act`` selects on near-copies of its training data.
"""

from __future__ import annotations

NOTE_FIELD = "checkpoint_selection_note"


def selection_notes(runs) -> list[str]:
    """Distinct selection notes of the tabled runs, each with the methods it applies to."""
    methods: dict[str, list[str]] = {}
    for run in runs:
        note = run.data.get(NOTE_FIELD)
        if isinstance(note, str) and note:
            names = methods.setdefault(note, [])
            if run.method not in names:
                names.append(run.method)
    return [f"Checkpoint selection ({', '.join(names)}): {note}." for note, names in methods.items()]
