"""`python -m dabi_exp.train [overrides]`: record if needed -> train Bi-ACT -> evaluate -> table.

    python -m dabi_exp.train experiment=table2_smoke
    python -m dabi_exp.train -m experiment=table2_quick augment=downsample,forward,dabi
"""

from __future__ import annotations

import logging
import sys

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from dabi_exp.formats.recording import RecordingError
from dabi_exp.run.job_process import run_job_process
from dabi_exp.run.pipeline import run_pipeline
from dabi_exp.util import preemption
from dabi_exp.util.config_dir import CONF_DIR
from dabi_exp.util.threads import launcher_jobs

log = logging.getLogger(__name__)


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    hc = HydraConfig.get()
    try:
        if hc.mode.name == "MULTIRUN":  # a killed job must fail alone (see dabi_exp.run.job_process)
            run_job_process(cfg, hc.runtime.output_dir, launcher_jobs(),
                            OmegaConf.select(hc, "job_logging.handlers.file.filename"))
        else:
            preemption.install()  # SIGTERM/SIGUSR1/SIGUSR2: checkpoint, then exit for requeue
            run_pipeline(cfg, hc.runtime.output_dir)
    except preemption.Preempted as e:  # state on disk: the same command resumes it
        log.warning("%s", e)
        sys.exit(preemption.REQUEUE_EXIT)
    except (RecordingError, ValueError) as e:
        # a config or data error: say what is wrong, no traceback (in a sweep, Hydra records the
        # failed job and goes on with the others)
        log.error("%s", e)
        if HydraConfig.get().mode.name == "RUN":
            sys.exit(2)
        raise


if __name__ == "__main__":
    main()
