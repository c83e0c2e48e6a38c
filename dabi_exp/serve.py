"""`python -m dabi_exp.serve checkpoint=PATH serve.host=HOST serve.port=PORT [overrides]`: serve a
trained policy to a robot (``dabi_exp.deploy``; docs/real_robot.md) until SIGTERM or Ctrl-C.

Prints one line containing ``serving`` (with the endpoint, e.g. ``tcp://127.0.0.1:5555``) once the
socket accepts connections; ``serve.port=0`` takes a free port and that line names it.
"""

from __future__ import annotations

import logging
import signal
import sys

import hydra
from omegaconf import DictConfig

from dabi_exp.util.config_dir import CONF_DIR

log = logging.getLogger(__name__)


def explicit_overrides() -> set[str]:
    """The keys this command line sets (``eval.ensemble_m=...`` -> ``eval.ensemble_m``)."""
    from hydra.core.hydra_config import HydraConfig

    try:
        task = HydraConfig.get().overrides.task
    except ValueError:  # outside a Hydra app
        return set()
    return {str(o).split("=", 1)[0].lstrip("+~") for o in task}


def serve(cfg: DictConfig) -> None:
    from dabi_exp.deploy.serving import server_from_cfg

    server = server_from_cfg(cfg, explicit_overrides())
    stop: list[int] = []
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda signum, frame: stop.append(signum))
    server.bind()
    spec = server.spec
    print(f"serving {server.endpoint} (cameras {','.join(spec.camera_names)} at {spec.image_shape[0]}x"
          f"{spec.image_shape[1]}, {spec.camera_hz:g} Hz)", flush=True)
    server.serve(lambda: bool(stop))
    log.info("stopped (%s); %s", signal.Signals(stop[0]).name if stop else "?", server.latency.as_json())


@hydra.main(config_path=str(CONF_DIR), config_name="serve", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        serve(cfg)
    except ValueError as e:
        log.error("%s", e)
        sys.exit(2)


if __name__ == "__main__":
    main()
