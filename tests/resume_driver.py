"""A small training job for the kill tests (tests/test_exact_resume.py): the same command every
time; each run resumes what the last one left (``resume=True``). Prints ``step N`` as it logs, so
a test can kill it at a chosen point.

    python tests/resume_driver.py RUN_DIR MAX_STEPS EVERY N_VAL
"""

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))


def job_cfg(max_steps: int, every: int, val_every: int = 6):
    from test_policy_training import make_cfg

    return make_cfg(max_steps=max_steps, checkpoint_every_n_steps=every, deterministic=False,
                    val_check_interval=val_every)


def job_data(n_val: int):
    from dabi_exp.policy.synthetic import SyntheticDataModule

    return SyntheticDataModule(n_train=20, n_val=n_val, batch_size=4)


def main(run_dir: str, max_steps: str, every: str, n_val: str) -> None:
    torch.set_num_threads(1)  # the thread count is part of "the same command"
    from dabi_exp.util import preemption
    from dabi_exp.policy import train_policy
    from dabi_exp.policy.training import TrainingPlan
    from dabi_exp.policy.metrics_logger import MetricsCSVLogger

    log_metrics = MetricsCSVLogger.log_metrics

    def tell(self, metrics, step=None):  # the test's clock: one line per logged row
        log_metrics(self, metrics, step)
        print(f"step {step}", flush=True)

    MetricsCSVLogger.log_metrics = tell
    preemption.install()  # as the apps do (train.py, job_process.py)
    try:
        train_policy(TrainingPlan.from_cfg(job_cfg(int(max_steps), int(every))), job_data(int(n_val)), Path(run_dir), resume=True)
    except preemption.Preempted as e:
        print(e, flush=True)
        sys.exit(preemption.REQUEUE_EXIT)
    print("done", flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:5])
