"""`python -m dabi_exp.convert input=<kind> input.path=PATH output=<kind> output.root=DIR`.

    python -m dabi_exp.convert input=ros2 input.path=bags/ input.object=foam_ball output.root=rec
    python -m dabi_exp.convert input=dabi input.path=rec output=lerobot output.root=lr export.augment=dabi
    python -m dabi_exp.convert input=lerobot input.path=lr output.root=rec1
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from dabi_exp.formats.convert import ConvertError, convert
from dabi_exp.formats.recording import RecordingError
from dabi_exp.util.config_dir import CONF_DIR


@hydra.main(config_path=str(CONF_DIR), config_name="convert", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        print(convert(cfg))
    except (ConvertError, RecordingError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
