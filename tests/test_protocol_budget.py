"""The compute budget (trainer.budget, trainer.epochs, data.sampling), the split over copies, the
schedule/EMA and the checkpoint rule, on small real-format recordings."""

import math

import pytest
import torch
from omegaconf import OmegaConf

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.augment import Dabi, Downsample
from dabi_exp.data import DabiDataModule
from dabi_exp.data.sampling import EpisodicSampler, steps_per_epoch
from dabi_exp.policy import train_policy
from dabi_exp.policy.budget import pop_budget_keys
from dabi_exp.policy.checkpoint_rule import parse_rule
from dabi_exp.policy.protocol import TrainingProtocol, read_training_record
from dabi_exp.policy.schedule import Schedule
from dabi_exp.formats.recording import load_dataset
from dabi_exp.source.synthetic import write_synthetic_dataset

TINY = {"chunk_size": 3, "lr": 1e-3, "hidden_dim": 16, "dim_feedforward": 32,
        "enc_layers": 1, "dec_layers": 1, "style_enc_layers": 1, "nheads": 2, "dropout": 0.0,
        "kl_weight": 1.0, "backbone": {"name": "small_cnn", "channels": [4], "lr": 1e-3}}


@pytest.fixture(scope="module")
def five_demos(tmp_path_factory):
    """5 episodes of 0.3 s (31 frames each) at 16x16: the paper's 5 demos, tiny."""
    root = write_synthetic_dataset(tmp_path_factory.mktemp("rec5") / "rec", n_episodes=5, duration=0.3,
                                   image_shape=(16, 16))
    return load_dataset(root)


def trainer_cfg(**over):
    from dabi_exp.util.config_dir import compose_config

    tr = compose_config(overrides=["trainer=cpu"]).trainer  # extends trainer/default.yaml
    OmegaConf.set_struct(tr, False)
    tr.update({"max_steps": 5, "val_check_interval": None, "check_val_every_n_epoch": 1,
               "limit_val_batches": 2, "log_every_n_steps": 1, "enable_progress_bar": False, **over})
    return tr


def make_cfg(trainer, schedule=None, checkpoint="last", curve_steps=(), seed=0):
    return OmegaConf.create({"seed": seed, "model": TINY, "trainer": trainer,
                             "schedule": schedule or {"name": "constant"},
                             "eval": {"checkpoint": checkpoint, "curve_steps": list(curve_steps)}})


def dm_for(episodes, augmenter, sampling="episodes", split="copies", val_fraction=0.2, seed=0):
    return DabiDataModule(episodes, augmenter, chunk_size=TINY["chunk_size"], batch_size=8,
                          val_fraction=val_fraction, sampling=sampling, split=split, seed=seed)


# -- sampling ------------------------------------------------------------------------------------

def test_episodic_epoch_is_one_item_per_copy_last_batch_kept(five_demos):
    down = dm_for(five_demos, Downsample(), val_fraction=0.0)
    dabi = dm_for(five_demos, Dabi(), val_fraction=0.0)
    # 5 copies at batch 8 = 1 step per epoch; 50 copies = ceil(50 / 8) = 7 steps (last batch of 2 kept)
    assert down.epoch_items() == 5 and down.steps_per_epoch() == 1
    assert dabi.epoch_items() == 50 and dabi.steps_per_epoch() == 7
    assert [len(b["state"]) for b in dabi.train_dataloader()] == [8] * 6 + [2]
    # frames: every (episode, copy, frame) sample
    frames = dm_for(five_demos, Downsample(), sampling="frames", val_fraction=0.0)
    assert frames.epoch_items() == 5 * 31 and frames.steps_per_epoch() == math.ceil(155 / 8)
    assert steps_per_epoch(5, 8) == 1 and steps_per_epoch(50, 8) == 7 and steps_per_epoch(16, 8, world_size=2) == 1


def test_episodic_draws_each_copy_once_with_a_seeded_random_frame(five_demos):
    dm = dm_for(five_demos, Dabi(), val_fraction=0.0)
    dm.setup()
    ds = dm.train_dataset
    sampler = EpisodicSampler(ds.index, seed=3)
    first = list(sampler)
    pairs = [tuple(ds.index[i][:2]) for i in first]
    assert sorted(pairs) == sorted({tuple(r[:2]) for r in ds.index})  # each (episode, copy) once
    assert first == list(EpisodicSampler(ds.index, seed=3))  # reproducible for (seed, epoch)
    sampler.set_epoch(1)
    second = list(sampler)
    assert second != first and sorted(tuple(ds.index[i][:2]) for i in second) == sorted(pairs)
    assert list(EpisodicSampler(ds.index, seed=4)) != first
    # a draw can be any frame of its copy: over many epochs a copy's frames are all visited
    seen = set()
    for epoch in range(200):
        sampler.set_epoch(epoch)
        seen |= {int(ds.index[i][2]) for i in sampler if tuple(ds.index[i][:2]) == (0, 4)}
    assert len(seen) > 20


def test_split_over_copies_holds_out_copies_not_demos(five_demos):
    dm = dm_for(five_demos, Dabi(), val_fraction=0.2)
    dm.setup()
    train = {tuple(r[:2]) for r in dm.train_dataset.index}
    val = {tuple(r[:2]) for r in dm.val_dataset.index}
    assert len(train) == 40 and len(val) == 10 and not train & val
    assert {e for e, _ in val} <= {e for e, _ in train} or len({e for e, _ in val}) >= 1
    # normalisation from the training copies only
    assert dm.stats["state_mean"].shape == (15,)
    down = dm_for(five_demos, Downsample(), val_fraction=0.2)
    down.setup()
    assert len({tuple(r[:2]) for r in down.train_dataset.index}) == 4
    # one copy per demo: the copy split holds a whole demo out, and the record says so
    assert down.coverage == {"demos": 5, "demos_trained": 4, "demos_held_out": 1}
    assert dm.coverage["demos"] == 5 and dm.coverage["demos_trained"] + dm.coverage["demos_held_out"] == 5
    by_demo = dm_for(five_demos, Downsample(), split="episodes", val_fraction=0.4)
    by_demo.setup()
    assert by_demo.coverage == {"demos": 5, "demos_trained": 3, "demos_held_out": 2}
    with pytest.raises(ValueError, match="data.split"):
        dm_for(five_demos, Dabi(), split="frames")
    with pytest.raises(ValueError, match="data.sampling"):
        dm_for(five_demos, Dabi(), sampling="copies")


# -- budget --------------------------------------------------------------------------------------

def test_budget_keys_are_checked_and_not_passed_to_lightning():
    tc = {"budget": "epochs", "epochs": 3, "max_steps": 100}
    b = pop_budget_keys(tc)
    assert b.budget == "epochs" and b.epochs == 3 and tc == {"max_steps": 100}
    with pytest.raises(ValueError, match="trainer.budget"):
        pop_budget_keys({"budget": "flops"})
    with pytest.raises(ValueError, match=r"trainer\.epochs"):
        pop_budget_keys({"budget": "epochs", "epochs": None})
    with pytest.raises(ValueError, match=r"trainer\.epochs"):
        pop_budget_keys({"budget": "epochs", "epochs": 0})


@pytest.mark.parametrize("augmenter, steps", [(Downsample(), 3 * 1), (Dabi(), 3 * 5)])
def test_epochs_budget_gives_each_method_its_own_steps(tmp_path, five_demos, augmenter, steps):
    # 80/20 over copies: downsample trains 4 copies (1 step/epoch), DABI 40 (5 steps/epoch)
    cfg = make_cfg(trainer_cfg(budget="epochs", epochs=3))
    last = train_policy(TrainingPlan.from_cfg(cfg), dm_for(five_demos, augmenter), tmp_path)
    assert torch.load(last, map_location="cpu", weights_only=False)["global_step"] == steps
    record = read_training_record(tmp_path)
    assert record["optimizer_steps"] == steps and record["epochs_run"] == 3
    assert record["budget"]["planned_steps"] == steps and record["budget"]["steps_per_epoch"] == steps // 3
    assert record["budget"]["sampling"] == "episodes" and record["checkpoint_rule"] == "last"


def test_steps_budget_is_equal_across_methods(tmp_path, five_demos):
    for aug in (Downsample(), Dabi()):
        run = tmp_path / type(aug).__name__
        train_policy(TrainingPlan.from_cfg(make_cfg(trainer_cfg(max_steps=4))), dm_for(five_demos, aug, sampling="frames"), run)
        record = read_training_record(run)
        assert record["optimizer_steps"] == 4
        assert record["epochs_run"] == math.ceil(4 / record["budget"]["steps_per_epoch"])


def test_off_slot_pair_records_its_count_even_when_it_is_zero(tmp_path, five_demos):
    # a clean stream paired with window.off_slot=pair puts no frame off its slot: the record says 0
    # (the control of the timing study), while the default rule records nothing
    for name, aug in (("pair", Dabi(off_slot="pair")), ("refuse", Dabi())):
        train_policy(TrainingPlan.from_cfg(make_cfg(trainer_cfg(max_steps=2))), dm_for(five_demos, aug, sampling="frames"),
                     tmp_path / name)
    paired = read_training_record(tmp_path / "pair")["off_slot_frames"]
    assert paired["frames"] == 0 and paired["of"] > 0
    assert "off_slot_frames" not in read_training_record(tmp_path / "refuse")


def test_epochs_run_counts_from_steps_not_from_lightnings_epoch_counter():
    # after a resume from the last step's checkpoint Lightning's current_epoch lags the uncut run's;
    # the record counts the passes the steps began, so a resumed job records what an uncut one does
    from dabi_exp.policy.protocol import epochs_touched
    assert [epochs_touched(s, 20, lightning_epoch=0) for s in (1, 19, 20, 21, 40, 60)] == [1, 1, 1, 2, 2, 3]
    assert epochs_touched(60, None, lightning_epoch=7) == 7


# -- schedule, EMA, checkpoint rule --------------------------------------------------------------

def test_warmup_cosine_factors():
    s = Schedule.from_cfg({"name": "warmup_cosine", "warmup_steps": 4, "min_lr_ratio": 0.1})
    assert [s.lr_factor(i, 14) for i in range(4)] == [0.25, 0.5, 0.75, 1.0]
    assert s.lr_factor(9, 14) == pytest.approx(0.1 + 0.9 * 0.5)  # half way through the decay
    assert s.lr_factor(14, 14) == pytest.approx(0.1) and s.lr_factor(99, 14) == pytest.approx(0.1)
    assert Schedule.from_cfg({"name": "constant"}).lr_factor(5, 10) == 1.0
    for bad, key in [({"name": "step"}, "schedule.name"), ({"ema_decay": 1.5}, "schedule.ema_decay"),
                     ({"warmup_steps": -1}, "schedule.warmup_steps"), ({"lr": 1}, "schedule.lr")]:
        with pytest.raises(ValueError, match=key.replace(".", r"\.")):
            Schedule.from_cfg(bad)


def test_schedule_and_ema_in_training(tmp_path, five_demos):
    sched = {"name": "warmup_cosine", "warmup_steps": 2, "min_lr_ratio": 0.0, "ema_decay": 0.5}
    cfg = make_cfg(trainer_cfg(max_steps=6, val_check_interval=None), schedule=sched, curve_steps=[3])
    last = train_policy(TrainingPlan.from_cfg(cfg), dm_for(five_demos, Dabi(), sampling="frames", val_fraction=0.0), tmp_path)
    # EMA: a checkpoint's weights are the average, the raw weights are kept beside them; at the end
    # the average becomes the model (last.ckpt holds it as both)
    key = "model.action_head.weight"
    mid = torch.load(tmp_path / "checkpoints" / "step_3.ckpt", map_location="cpu", weights_only=False)
    assert not torch.equal(mid["state_dict"][key], mid["current_model_state"][key])
    ckpt = torch.load(last, map_location="cpu", weights_only=False)
    assert torch.equal(ckpt["state_dict"][key], ckpt["current_model_state"][key])
    sched_state = ckpt["lr_schedulers"][0]
    assert sched_state["last_epoch"] == 6 and sched_state["_last_lr"][0] == pytest.approx(0.0, abs=1e-12)
    assert read_training_record(tmp_path)["schedule"]["ema_decay"] == 0.5


def test_checkpoint_rules_are_kept_and_selected(tmp_path, five_demos):
    cfg = make_cfg(trainer_cfg(max_steps=6, check_val_every_n_epoch=None, val_check_interval=2),
                   checkpoint="best_val", curve_steps=[2, 4, 6, 50])
    train_policy(TrainingPlan.from_cfg(cfg), dm_for(five_demos, Dabi(), sampling="frames"), tmp_path)
    record = read_training_record(tmp_path)
    assert {"last", "best_val", "step_2", "step_4", "step_6"} <= set(record["checkpoints"])
    assert record["checkpoints"]["best_val"]["step"] in (2, 4, 6)
    assert record["demo_coverage"]["demos"] == 5  # which demos training saw goes into its record
    for s in (2, 4, 6):
        assert torch.load(tmp_path / "checkpoints" / f"step_{s}.ckpt", weights_only=False)["global_step"] == s
    primary, curve = TrainingProtocol.from_cfg(cfg).select(record)
    assert primary.rule == "best_val" and primary.step == record["checkpoints"]["best_val"]["step"]
    assert [c.step for c in curve] == [2, 4, 6]  # step 50 was never reached
    step_rule = TrainingProtocol.from_cfg(make_cfg(trainer_cfg(), checkpoint=4)).select(record)[0]
    assert step_rule.rule == "step" and step_rule.step == 4 and step_rule.path.name == "step_4.ckpt"


def test_checkpoint_rule_errors(tmp_path, five_demos):
    assert parse_rule("last") == "last" and parse_rule(300) == 300 and parse_rule("300") == 300
    with pytest.raises(ValueError, match="eval.checkpoint"):
        parse_rule("best")
    with pytest.raises(ValueError, match="eval.checkpoint=best_val needs a validation set"):
        train_policy(TrainingPlan.from_cfg(make_cfg(trainer_cfg(), checkpoint="best_val")),
                     dm_for(five_demos, Dabi(), val_fraction=0.0), tmp_path)
    with pytest.raises(ValueError, match="eval.checkpoint=99: the budget stops at 5"):
        train_policy(TrainingPlan.from_cfg(make_cfg(trainer_cfg(), checkpoint=99)), dm_for(five_demos, Dabi()), tmp_path)
    assert not (tmp_path / "checkpoints" / "last.ckpt").exists()
