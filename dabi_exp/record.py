"""`python -m dabi_exp.record [overrides]`: write sim demos, or validate real recordings.

    python -m dabi_exp.record source=sim source.root=DIR source.objects=[foam_ball,glue_jar]
    python -m dabi_exp.record source=real source.root=DIR
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from dabi_exp.formats.recording import RecordingError, load_dataset, load_dataset_info
from dabi_exp.source import prepare_recordings
from dabi_exp.source.prepare import source_kind
from dabi_exp.source.summary import summarize
from dabi_exp.util.config_dir import CONF_DIR


def record(cfg: DictConfig) -> str:
    from dabi_exp.tasks import Task

    task = Task.from_cfg(cfg.task)
    root = prepare_recordings(cfg.source, cfg.cache_dir, task=task,
                              workers=cfg.get("record_workers", "auto"))
    episodes = load_dataset(root, progress=True)
    summary = summarize(root, episodes, load_dataset_info(root))
    if source_kind(cfg.source) == "sim":  # can the cameras show the object? (a policy must see it)
        footprint = task.footprint(cfg.source, str(episodes[0].meta.get("object")))
        if footprint is not None:
            from dabi_exp.tasks.seam import describe_footprint

            summary += "\n" + describe_footprint(footprint)
    return summary


@hydra.main(config_path=str(CONF_DIR), config_name="record", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        print(record(cfg))
    except (RecordingError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
