"""Bit-exact resume: a job killed anywhere and rerun ends with the numbers of one never interrupted.

What a checkpoint must hold beyond Lightning's own (weights, optimizer, LR scheduler, EMA
callback, loop counters), and where it is put back:

- **The data order.** The training loader is a :class:`ResumableLoader`: its order in epoch ``e``
  is a pure function of ``(seed, e)`` (a permutation from its own generator, or the episodic
  sampler's own ``(seed, epoch)`` draw), never of the global RNG, and it is *stateful* in
  Lightning's sense (``state_dict``/``load_state_dict``): the fit loop stores its state in every
  checkpoint and hands it back before the resumed epoch's first batch, so the loader skips the
  batches the killed run had already trained on. The position saved is the loop's count of
  batches trained in the epoch (not the loader's own, which runs ahead by Lightning's prefetch and
  by the workers' prefetch).
- **The data-loader workers' seeds.** The loader's generator is reseeded from ``(seed, epoch)``
  each epoch, so the base seed every worker derives its torch/NumPy/Python seeds from (with
  Lightning's ``pl_worker_init_function``) is the same in a resumed job. Items are pure functions
  of their index here (augment plans and state noise are seeded by index), so the workers' RNG
  positions inside an epoch do not matter.
- **The Python, NumPy and torch RNG states** (:class:`RngState`): saved with every checkpoint,
  put back just before the first resumed step (``on_train_start``, after everything that builds
  the model or the loaders has run), so dropout and the CVAE's latent draws continue the same
  stream.
- **Cadence** (:class:`CadenceCheckpoint`): ``last.ckpt`` is written every
  ``trainer.checkpoint_every_n_steps`` optimizer steps, at the end of a training batch -- except
  where a validation follows that batch: there Lightning's ``ModelCheckpoint`` writes it at the
  validation's end, after it updated its best, which is the state a resumed run must continue
  from (else the resumed job would not know that validation's best, nor skip it).

Gradient clipping (``trainer.gradient_clip_val``, norm clipping) has no state; the schedule is
Lightning's LR scheduler state and the EMA is Lightning's ``EMAWeightAveraging`` state, both in
every checkpoint already.
"""

from __future__ import annotations

import logging
import random
from collections.abc import Iterator
from pathlib import Path

import lightning.pytorch as pl
import numpy as np
import torch
from torch.utils.data import DataLoader, RandomSampler, Sampler, SequentialSampler

from dabi_exp.data.sampling import EpisodicSampler
from dabi_exp.policy import checkpoints
from dabi_exp.policy.checkpoints import TMP_PREFIX, TMP_SUFFIX
from dabi_exp.util import preemption

log = logging.getLogger(__name__)

STATE_VERSION = 1
_MASK63 = (1 << 63) - 1


def derived_seed(seed: int, *keys: int) -> int:
    """A 63-bit seed that is a pure function of ``(seed, *keys)`` (NumPy's SeedSequence mixing)."""
    return int(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, *[int(k) for k in keys]])
               .generate_state(2, np.uint64)[0]) & _MASK63


class EpochSampler(Sampler[int]):
    """Indices of one epoch as a pure function of ``(seed, epoch)``, that can start part-way.

    ``order``: ``"shuffle"`` (a permutation of ``range(n)``), ``"sequential"``, or a sampler that
    is itself a pure function of its epoch (``set_epoch`` + iteration, e.g.
    :class:`dabi_exp.data.sampling.EpisodicSampler`)."""

    def __init__(self, n: int, seed: int, order: str | Sampler = "shuffle"):
        self.n, self.seed, self.order = int(n), int(seed), order
        self.epoch = 0
        self._skip = 0  # items to leave out at the start of the next iteration only

    def set_epoch(self, epoch: int) -> None:
        if int(epoch) != self.epoch:
            self.epoch, self._skip = int(epoch), 0

    def start_at(self, epoch: int, items: int) -> None:
        self.epoch, self._skip = int(epoch), int(items)

    def __len__(self) -> int:
        return len(self.order) if isinstance(self.order, Sampler) else self.n

    def epoch_indices(self) -> list[int]:
        if isinstance(self.order, Sampler):
            self.order.set_epoch(self.epoch)
            return [int(i) for i in self.order]
        if self.order == "sequential":
            return list(range(self.n))
        g = torch.Generator().manual_seed(derived_seed(self.seed, self.epoch, 0))
        return torch.randperm(self.n, generator=g).tolist()

    def __iter__(self) -> Iterator[int]:
        skip, self._skip = self._skip, 0
        return iter(self.epoch_indices()[skip:])


class ResumableLoader(DataLoader):
    """A DataLoader over an :class:`EpochSampler` whose state Lightning saves and restores.

    ``position``: set by :class:`RngState` to a function returning ``(epoch, batches trained in
    it)`` from the fit loop; the state is that position, so it never counts prefetched batches."""

    def __init__(self, *args, epoch_sampler: EpochSampler, seed: int, **kwargs):
        super().__init__(*args, sampler=epoch_sampler, generator=torch.Generator(), **kwargs)
        self.epoch_sampler = epoch_sampler
        self.seed = int(seed)
        self.position = None

    @classmethod
    def from_loader(cls, loader: DataLoader, seed: int) -> ResumableLoader | None:
        """The same batches as ``loader`` in an order that is a function of ``(seed, epoch)``; None
        when its sampling can't be made so (a custom batch sampler, an iterable dataset)."""
        sampler = loader.sampler
        if loader.batch_size is None or type(loader.batch_sampler).__name__ != "BatchSampler":
            return None
        if isinstance(sampler, RandomSampler):
            if sampler.replacement or sampler._num_samples is not None:
                return None
            order: str | Sampler = "shuffle"
        elif isinstance(sampler, SequentialSampler):
            order = "sequential"
        elif isinstance(sampler, EpisodicSampler):  # its draw is a function of (seed, epoch) already
            order = sampler
        else:
            return None
        kwargs = dict(batch_size=loader.batch_size, num_workers=loader.num_workers,
                      collate_fn=loader.collate_fn, pin_memory=loader.pin_memory, drop_last=loader.drop_last,
                      timeout=loader.timeout, worker_init_fn=loader.worker_init_fn,
                      persistent_workers=loader.persistent_workers)
        if loader.num_workers > 0:
            kwargs.update(multiprocessing_context=loader.multiprocessing_context,
                          prefetch_factor=loader.prefetch_factor)
        return cls(loader.dataset, epoch_sampler=EpochSampler(len(loader.dataset), seed, order), seed=seed,
                   **kwargs)

    def __iter__(self):
        # the workers' base seed is drawn from this generator when the iterator is made
        self.generator.manual_seed(derived_seed(self.seed, self.epoch_sampler.epoch, 1))
        return super().__iter__()

    # -- Lightning's stateful-loader interface (fit_loop saves it in checkpoint["loops"]) --------
    def state_dict(self) -> dict:
        if self.position is None:
            raise RuntimeError("ResumableLoader.state_dict before training started (no position source)")
        epoch, batches = self.position()
        if batches >= len(self):  # the epoch is complete: the next one starts from its first batch
            epoch, batches = epoch + 1, 0
        return {"version": STATE_VERSION, "seed": self.seed, "epoch": int(epoch), "batches": int(batches),
                "batch_size": int(self.batch_size), "items": int(len(self.epoch_sampler))}

    def load_state_dict(self, state: dict) -> None:
        mismatch = [f"{k} {state.get(k)!r} (now {now!r})" for k, now in
                    (("seed", self.seed), ("batch_size", self.batch_size), ("items", len(self.epoch_sampler)))
                    if state.get(k) != now]
        if state.get("version") != STATE_VERSION or mismatch:
            raise ValueError("checkpoint's data-loader state does not fit this run's data: "
                             + ("; ".join(mismatch) or f"version {state.get('version')!r}")
                             + " (the data or data.batch_size changed since it was saved)")
        self.epoch_sampler.start_at(state["epoch"], state["batches"] * self.batch_size)
        log.info("Resume: epoch %d continues at batch %d of %d (the interrupted job's data order)",
                 state["epoch"], state["batches"], len(self))


def _rng_state() -> dict:
    version, internal, gauss = random.getstate()
    np_state = np.random.get_state(legacy=False)
    if np_state["bit_generator"] != "MT19937":
        raise RuntimeError(f"unexpected NumPy global bit generator {np_state['bit_generator']}")
    return {
        "python": [version, torch.tensor(internal, dtype=torch.int64), gauss],
        "numpy": {"key": torch.from_numpy(np_state["state"]["key"].astype(np.int64)),
                  "pos": int(np_state["state"]["pos"]), "has_gauss": int(np_state["has_gauss"]),
                  "gauss": float(np_state["gauss"])},
        "torch": torch.get_rng_state(),
    }


def _set_rng_state(state: dict) -> None:
    version, internal, gauss = state["python"]
    random.setstate((version, tuple(int(v) for v in internal.tolist()), gauss))
    n = state["numpy"]
    np.random.set_state({"bit_generator": "MT19937",
                         "state": {"key": n["key"].numpy().astype(np.uint32), "pos": n["pos"]},
                         "has_gauss": n["has_gauss"], "gauss": n["gauss"]})
    torch.set_rng_state(state["torch"])


class RngState(pl.Callback):
    """Saves the global RNG states in every checkpoint (callback state, loadable with
    ``weights_only``) and puts them back at the start of a resumed fit; gives the training loader
    its position source."""

    def __init__(self, loader: ResumableLoader | None = None):
        self.loader = loader
        self._to_restore: dict | None = None

    def setup(self, trainer, pl_module, stage: str) -> None:
        if self.loader is not None:
            loop = trainer.fit_loop
            # batches whose training step ran in the current epoch (processed counts the batch whose
            # on_train_batch_end is saving; completed does not yet)
            self.loader.position = lambda: (loop.epoch_progress.current.processed,
                                            loop.epoch_loop.batch_progress.current.processed)

    def state_dict(self) -> dict:
        return {"version": STATE_VERSION, "rng": _rng_state()}

    def load_state_dict(self, state_dict: dict) -> None:
        self._to_restore = state_dict.get("rng") if state_dict else None

    def on_train_start(self, trainer, pl_module) -> None:
        # last moment before the first resumed step: nothing after this draws from the global RNGs
        # except the training itself, as in the job that was not interrupted
        if self._to_restore is not None:
            _set_rng_state(self._to_restore)
            self._to_restore = None


def validation_follows(trainer) -> bool:
    """Whether Lightning runs a validation right after the current training batch (the same test
    its epoch loop makes next; private, so checked in tests/test_exact_resume.py)."""
    loop = trainer.fit_loop.epoch_loop
    if not trainer.enable_validation or trainer.limit_val_batches == 0:
        return False
    return bool(loop._should_check_val_fx(trainer.fit_loop._data_fetcher))


class CadenceCheckpoint(pl.Callback):
    """Write ``path`` (last.ckpt) every ``every`` optimizer steps at a training batch's end, unless
    a validation follows (then ``ModelCheckpoint(save_last=True)`` writes it at that validation's
    end, after its best is updated).

    The state is taken at the batch's end, but Lightning writes that batch's metrics row only
    after the batch-end hooks; a checkpoint published there would, if the job were killed in
    between, resume past a row that was never written. So it is saved to a temp file in
    ``checkpoints/`` and published (renamed over ``path``) at the next batch's start, the end of
    training, or an exception, once the row is on disk; a kill before that resumes from the
    previous checkpoint (the temp file is removed on resume)."""

    def __init__(self, path, every: int | None):
        self.path, self.every = Path(path), every
        self.pending = self.path.with_name(f"{TMP_PREFIX}{self.path.name}.pending{TMP_SUFFIX}")
        self._has_pending = False
        self.saved_step: int | None = None

    def due(self, trainer) -> bool:
        return bool(preemption.requested()) or bool(self.every and trainer.global_step % self.every == 0)

    def on_train_start(self, trainer, pl_module) -> None:
        preemption.install()  # over Lightning's SIGTERM handler (restored when fit ends)

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if not self.due(trainer) or validation_follows(trainer):
            return
        trainer.save_checkpoint(str(self.pending))
        self._has_pending = True

    def publish_pending(self, trainer) -> None:
        if self._has_pending:
            if trainer.is_global_zero:  # checkpoints.publish looked up now: tests wrap it
                checkpoints.publish(self.pending, self.path)
            self._has_pending = False
            self.saved_step = trainer.global_step

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        self.publish_pending(trainer)
        # stop only where last.ckpt holds this very state: published just now, or written by
        # ModelCheckpoint at the validation that just ended; else train on to this batch's end
        if preemption.requested() and trainer.global_step in (self.saved_step, *_validation_saves(trainer)):
            preemption.check(f"{self.path} holds step {trainer.global_step}")

    def on_train_end(self, trainer, pl_module) -> None:
        self.publish_pending(trainer)

    def on_exception(self, trainer, pl_module, exception) -> None:
        self.publish_pending(trainer)


def _validation_saves(trainer) -> list[int]:
    # ModelCheckpoint(save_last=True) records the step it last saved at (private, stable in 2.x)
    return [cb._last_global_step_saved for cb in trainer.checkpoint_callbacks
            if getattr(cb, "save_last", False) and hasattr(cb, "_last_global_step_saved")]
