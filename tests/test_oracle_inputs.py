"""model.oracle_inputs, the oracle-state diagnostic (issue 62): off is the model without the option,
bit for bit; on, the dataset serves each demo's meta.yaml values, the policy trains and loads with
their statistics, and every evaluation trial (serial and lock-step) hands it the true placement of
its own scene, the values a demo of that seed records; anything that cannot supply them is refused
with the key named."""

import json

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf, open_dict

from dabi_exp.policy.training import TrainingPlan
from dabi_exp.augment import Downsample
from dabi_exp.data import DabiDataModule
from dabi_exp.data.augmented_dataset import AugmentedDataset
from dabi_exp.evaluation.evaluator import evaluate_policy
from dabi_exp.evaluation.placements import check_oracle_supply
from dabi_exp.evaluation.rollout import oracle_values
from dabi_exp.formats.results import without_wall_clock
from dabi_exp.policy import BiActConfig, BiActLightningModule, load_policy, train_policy
from dabi_exp.policy.inference import InferencePolicy
from dabi_exp.util.config_dir import compose_config

KEYS = ["object_xy", "cabinet_xy"]
TINY = {"chunk_size": 5, "lr": 1e-3, "hidden_dim": 32, "dim_feedforward": 64, "enc_layers": 1,
        "dec_layers": 1, "style_enc_layers": 1, "nheads": 4, "dropout": 0.0, "kl_weight": 1.0,
        "backbone": {"name": "small_cnn", "channels": [8, 16], "lr": 1e-3}}
CAMS = ["overhead", "gripper"]
HW = (24, 32)
STATS = {"state_mean": np.zeros(15, np.float32), "state_std": np.ones(15, np.float32),
         "action_mean": np.zeros(15, np.float32), "action_std": np.ones(15, np.float32)}
ORACLE_STATS = {"oracle_mean": np.array([0.12, 0.16, 0.23, 0.0], np.float32),
                "oracle_std": np.array([0.02, 0.02, 0.01, 0.01], np.float32)}


def tiny(**over):
    return {**TINY, **over}


def batch(b=4, k=5, seed=0, oracle=False):
    g = torch.Generator().manual_seed(seed)
    out = {"images": torch.randint(0, 256, (b, 2, 3, *HW), dtype=torch.uint8, generator=g),
           "state": torch.randn(b, 15, generator=g), "actions": torch.randn(b, k, 15, generator=g),
           "is_pad": torch.zeros(b, k, dtype=torch.bool)}
    if oracle:
        out["oracle"] = torch.from_numpy(ORACLE_STATS["oracle_mean"]) + 0.01 * torch.randn(b, 4, generator=g)
    return out


def _steps(cfg, n=3):
    """Parameters and losses of ``n`` seeded optimizer steps of a freshly built module."""
    torch.manual_seed(0)
    module = BiActLightningModule(cfg, CAMS, HW, stats=STATS)
    opt = module.configure_optimizers()
    module.train()
    losses = []
    for i in range(n):
        out = module.compute_loss(batch(seed=i))
        opt.zero_grad()
        out["loss"].backward()
        opt.step()
        losses.append(out["loss"].detach())
    return module, torch.stack(losses), torch.random.get_rng_state()


def test_off_is_the_model_without_the_option_bit_for_bit():
    # the default and an explicit [] against a config written before the key existed
    plain, plain_losses, plain_rng = _steps({k: v for k, v in TINY.items()})
    off, off_losses, off_rng = _steps(tiny(oracle_inputs=[]))
    assert list(plain.state_dict()) == list(off.state_dict())
    assert not any("oracle" in k for k in off.state_dict())
    assert dict(plain.hparams) == dict(off.hparams)
    assert "oracle_dim" not in off.hparams and "oracle_inputs" not in off.hparams["model_cfg"]
    assert torch.equal(plain_losses, off_losses) and torch.equal(plain_rng, off_rng)  # no new draws
    for (name, a), b in zip(plain.state_dict().items(), off.state_dict().values()):
        assert torch.equal(a, b), name
    # a checkpoint of the defaults (no oracle fields) rebuilds and loads strictly
    rebuilt = BiActLightningModule.from_checkpoint_hparams(dict(off.hparams))
    rebuilt.load_state_dict(off.state_dict(), strict=True)
    assert rebuilt.oracle_dim == 0 and InferencePolicy(rebuilt).oracle_inputs == ()


def test_on_adds_one_token_with_its_own_position_and_its_stats_in_the_checkpoint():
    module = BiActLightningModule(tiny(oracle_inputs=KEYS), CAMS, HW, stats={**STATS, **ORACLE_STATS})
    plain = BiActLightningModule(tiny(), CAMS, HW, stats=STATS)
    new = sorted(set(module.state_dict()) - set(plain.state_dict()))
    assert new == ["model.oracle_pos.weight", "model.oracle_proj.bias", "model.oracle_proj.weight",
                   "normalizer.oracle_mean", "normalizer.oracle_std"]
    assert module.model.extra_pos_embed.weight.shape == plain.model.extra_pos_embed.weight.shape
    assert module.hparams["oracle_dim"] == 4 and module.hparams["model_cfg"]["oracle_inputs"] == KEYS
    np.testing.assert_array_equal(module.normalizer.oracle_std.numpy(), ORACLE_STATS["oracle_std"])
    assert BiActLightningModule.oracle_keys(BiActConfig.from_cfg(tiny(oracle_inputs=KEYS))) == tuple(KEYS)
    # the oracle token reaches the actions; state dropout never drops it (it is not the state token)
    module.eval()
    b = batch(oracle=True)
    a = module.predict_actions(b["images"], b["state"], oracle=b["oracle"])
    moved = module.predict_actions(b["images"], b["state"], oracle=b["oracle"] + 0.05)
    assert a.shape == (4, 5, 15) and not torch.allclose(a, moved)
    dropped = BiActLightningModule(tiny(oracle_inputs=KEYS, state_dropout=1.0), CAMS, HW, stats={**STATS, **ORACLE_STATS})
    dropped.train()
    torch.manual_seed(0)
    loss1 = dropped.compute_loss(b)["loss"]
    torch.manual_seed(0)
    loss2 = dropped.compute_loss({**b, "oracle": b["oracle"] + 0.05})["loss"]
    assert not torch.equal(loss1, loss2)
    rebuilt = BiActLightningModule.from_checkpoint_hparams(dict(module.hparams))
    rebuilt.load_state_dict(module.state_dict(), strict=True)
    assert rebuilt.oracle_inputs == KEYS and rebuilt.oracle_dim == 4


def test_the_errors_name_the_key():
    with pytest.raises(ValueError, match="model.oracle_inputs"):
        BiActConfig.from_cfg(tiny(oracle_inputs="object_xy"))
    with pytest.raises(ValueError, match="model.oracle_inputs"):
        BiActConfig.from_cfg(tiny(oracle_inputs=["object_xy", "object_xy"]))
    with pytest.raises(ValueError, match="model.oracle_inputs"):  # no oracle statistics from the data
        BiActLightningModule(tiny(oracle_inputs=KEYS), CAMS, HW, stats=STATS)
    module = BiActLightningModule(tiny(oracle_inputs=KEYS), CAMS, HW, stats={**STATS, **ORACLE_STATS})
    with pytest.raises(ValueError, match="model.oracle_inputs"):  # a batch without the oracle
        module.compute_loss(batch())
    policy = InferencePolicy(module)
    b = batch(oracle=True)
    img, st, orc = b["images"][0], b["state"][0].numpy(), b["oracle"][0].numpy()
    assert policy.oracle_inputs == tuple(KEYS) and policy(img, st, oracle=orc).shape == (5, 15)
    with pytest.raises(ValueError, match="model.oracle_inputs"):
        policy(img, st)
    with pytest.raises(ValueError, match=r"model.oracle_inputs.*shape"):
        policy(img, st, oracle=orc[:3])
    with pytest.raises(ValueError, match="model.oracle_inputs"):
        policy.predict_batch(b["images"], b["state"].numpy())
    with pytest.raises(ValueError, match=r"model.oracle_inputs.*shape"):
        policy.predict_batch(b["images"], b["state"].numpy(), oracles=b["oracle"][:2].numpy())
    np.testing.assert_allclose(policy.predict_batch(b["images"], b["state"].numpy(), oracles=b["oracle"].numpy())[0],
                               policy(img, st, oracle=orc), atol=1e-5)
    plain = InferencePolicy(BiActLightningModule(tiny(), CAMS, HW, stats=STATS))
    with pytest.raises(ValueError, match="without model.oracle_inputs"):
        plain(img, st, oracle=orc)
    # what an evaluation cannot supply, before any trial
    with pytest.raises(ValueError, match=r"model.oracle_inputs.*sim-only"):
        check_oracle_supply(KEYS, None, "put_in_drawer")
    with pytest.raises(ValueError, match=r"model.oracle_inputs.*'handle_xy'"):
        check_oracle_supply(["object_xy", "handle_xy"], {"object_xy": [0.1, 0.2], "in_demo_range": True}, "t")
    with pytest.raises(ValueError, match=r"model.oracle_inputs.*'in_demo_range'"):
        check_oracle_supply(["in_demo_range"], {"object_xy": [0.1, 0.2], "in_demo_range": True}, "t")


def _episodes(n=3):
    from dabi_exp.source.synthetic import synthetic_episode

    eps = [synthetic_episode(duration=0.3, image_shape=HW, seed=i) for i in range(n)]
    for i, ep in enumerate(eps):
        ep.meta.update(object_xy=[0.12 + 0.01 * i, 0.16 - 0.005 * i], cabinet_xy=[0.23, 0.0])
    return eps


def test_dataset_serves_each_demos_values_raw_and_refuses_missing_ones():
    eps = _episodes()
    ds = AugmentedDataset(eps, Downsample(ratio=10), 5, oracle_keys=KEYS)
    item, gathered = ds[0], ds.batch([0, len(ds) - 1])
    assert item["oracle"].dtype == torch.float32 and item["oracle"].shape == (4,)
    np.testing.assert_array_equal(item["oracle"].numpy(), np.float32(eps[0].meta["object_xy"] + eps[0].meta["cabinet_xy"]))
    assert torch.equal(gathered["oracle"][0], item["oracle"]) and gathered["oracle"].shape == (2, 4)
    np.testing.assert_array_equal(gathered["oracle"][1].numpy(), np.float32(eps[-1].meta["object_xy"] + [0.23, 0.0]))
    # a quantity the demos never vary (the cabinet here) gets the floor, not a division by 0
    assert ds.oracle_stats["oracle_std"][2] == np.float32(1e-3)
    assert "oracle" not in AugmentedDataset(eps, Downsample(ratio=10), 5)[0]
    del eps[1].meta["cabinet_xy"]
    with pytest.raises(ValueError, match=r"'cabinet_xy' \(model.oracle_inputs\) is missing"):
        AugmentedDataset(eps, Downsample(ratio=10), 5, oracle_keys=KEYS)


def _trainer_cfg(max_steps=4):
    tr = compose_config(overrides=["trainer=cpu"]).trainer
    OmegaConf.set_struct(tr, False)
    tr.max_steps, tr.val_check_interval, tr.log_every_n_steps = max_steps, max_steps, 1
    tr.enable_progress_bar, tr.limit_val_batches = False, 1
    return OmegaConf.create({"seed": 0, "model": tiny(oracle_inputs=KEYS), "trainer": tr})


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny oracle policy trained a few steps on the real data module; its checkpoint."""
    dm = DabiDataModule(_episodes(), Downsample(ratio=10), chunk_size=5, batch_size=4, val_fraction=0.34,
                        oracle_keys=KEYS)
    last = train_policy(TrainingPlan.from_cfg(_trainer_cfg()), dm, tmp_path_factory.mktemp("oracle_run"))
    return last, dm


def test_a_tiny_training_run_trains_and_loads_with_its_oracle_stats(trained):
    last, dm = trained
    assert "oracle" in dm.train_dataset.batch([0])
    ckpt = torch.load(last, map_location="cpu", weights_only=True)
    assert ckpt["hyper_parameters"]["oracle_dim"] == 4 and ckpt["global_step"] == 4
    policy = load_policy(last)
    assert policy.oracle_inputs == tuple(KEYS) and policy.oracle_dim == 4
    for key in ("oracle_mean", "oracle_std"):
        np.testing.assert_array_equal(getattr(policy.module.normalizer, key).numpy(), dm.stats[key])
    item = dm.val_dataset[0]
    assert policy(item["images"], item["state"], oracle=item["oracle"]).shape == (5, 15)
    with pytest.raises(ValueError, match="model.oracle_inputs"):
        policy(item["images"], item["state"])


class Spy(InferencePolicy):
    """The trained policy, noting every oracle vector it is handed."""

    def __init__(self, module):
        super().__init__(module)
        self.oracles: list[tuple] = []

    def __call__(self, images, state, oracle=None):
        self.oracles.append(tuple(np.asarray(oracle, np.float32).tolist()))
        return super().__call__(images, state, oracle=oracle)

    def predict_batch(self, images, states, oracles=None):
        self.oracles += [tuple(np.asarray(o, np.float32).tolist()) for o in oracles]
        return super().predict_batch(images, states, oracles=oracles)


class OracleDriver:
    """Deterministic, and driven by its oracle input (a row given another trial's oracle moves
    differently), so a lock-step run that mixed rows up would not match the serial one."""

    camera_names = CAMS
    chunk_size = 4
    oracle_inputs = tuple(KEYS)

    def __init__(self):
        self.image_shape = HW
        self.state_dim = self.action_dim = 15

    def __call__(self, images, state, oracle=None):
        ref = np.asarray(state, np.float32).copy()
        ref[5:] = 0.0
        ref[0] += 0.2 * (float(oracle[0]) - 0.12) + 0.01
        ref[1] += 0.2 * (float(oracle[1]) - 0.16)
        return np.repeat(ref[None], self.chunk_size, axis=0)

    def predict_batch(self, images, states, oracles=None):
        return np.stack([self(i, s, oracle=o) for i, s, o in zip(images, states, oracles)])


@pytest.fixture(scope="module")
def smoke():
    from hydra import compose, initialize_config_dir

    from dabi_exp.util.config_dir import CONF_DIR

    pytest.importorskip("pybullet")
    with initialize_config_dir(str(CONF_DIR), version_base=None):
        c = compose("config", overrides=["experiment=table2_smoke"])
    with open_dict(c):
        c.source.image = {"height": HW[0], "width": HW[1]}
        c.eval.objects = ["foam_ball", "bottle_cap"]
        c.eval.trials = 2
        c.eval.max_seconds = 0.2
        c.eval.stall_seconds = None
    return c


def _true(trial):
    return tuple(np.float32(trial["placement"]["object_xy"] + trial["placement"]["cabinet_xy"]).tolist())


def test_each_trial_gets_its_true_placement_serial_and_lockstep(trained, smoke, tmp_path):
    last, _ = trained
    module = load_policy(last).module
    runs, seen = {}, {}
    for envs in (1, 3):  # 3 envs for 4 trials: slots are reused, calls padded to 3 rows
        with open_dict(smoke):
            smoke.eval.envs = envs
        spy = Spy(module)
        evaluate_policy(spy, smoke.source, smoke.eval, tmp_path / f"envs{envs}", method="oracle", seed=0)
        runs[envs] = json.loads((tmp_path / f"envs{envs}" / "results.json").read_text())
        seen[envs] = set(spy.oracles)
    trials = {envs: [t for o in runs[envs]["objects"] for t in o["trials"]] for envs in runs}
    assert len(trials[1]) == 4 and runs[1]["oracle_inputs"] == KEYS
    truth = {_true(t) for t in trials[1]}
    assert len(truth) == 4  # every trial its own placement (range 1.2: some outside the demos')
    # every call got the true values of a trial's own scene, and every trial was asked about
    assert seen[1] == truth and seen[3] == truth
    assert [(t["seed"], t["placement"], t["steps"]) for t in trials[1]] == \
        [(t["seed"], t["placement"], t["steps"]) for t in trials[3]]

    # a deterministic policy driven by the oracle: lock-step equals serial, trial for trial
    driven = {}
    for envs in (1, 3):
        with open_dict(smoke):
            smoke.eval.envs = envs
        evaluate_policy(OracleDriver(), smoke.source, smoke.eval, tmp_path / f"drive{envs}", method="m", seed=0)
        driven[envs] = json.loads((tmp_path / f"drive{envs}" / "results.json").read_text())
    assert without_wall_clock(driven[1]) == without_wall_clock(driven[3])


def test_an_evaluation_without_a_true_scene_is_refused_before_any_trial(smoke, tmp_path, monkeypatch):
    from dabi_exp.tasks.seam import Task

    with open_dict(smoke):
        smoke.eval.envs = 1
    monkeypatch.setattr(Task, "placement", lambda self, source_cfg, seed, scale: None)
    calls = []

    class Counting(OracleDriver):
        def __call__(self, *a, **k):
            calls.append(1)
            return super().__call__(*a, **k)

    with pytest.raises(ValueError, match=r"model.oracle_inputs.*sim-only"):
        evaluate_policy(Counting(), smoke.source, smoke.eval, tmp_path / "none", method="m", seed=0)
    assert calls == [] and not (tmp_path / "none" / "results.json").exists()


def test_a_recorded_demo_holds_what_the_evaluator_supplies_for_its_seed(tmp_path):
    """The same frame and units: the sim recorder's meta.yaml (object_xy, cabinet_xy, world m) and
    the evaluator's oracle (the env's placement after reset) for the demo's seed, and the fixed
    evaluation set's recorded placement for a trial's seed."""
    pytest.importorskip("pybullet")
    import yaml
    from test_prepare_recordings import tiny_sim_cfg

    from dabi_exp.evaluation.evaluator import make_eval_env
    from dabi_exp.evaluation.placements import evaluation_set
    from dabi_exp.tasks.put_in_drawer.recorder import record_sim_dataset
    from dabi_exp.tasks.seam import load_task

    source = tiny_sim_cfg()  # one foam_ball demo at 24x32
    record_sim_dataset(source, tmp_path / "rec", progress=False)
    meta = yaml.safe_load((tmp_path / "rec" / "episode_0000" / "meta.yaml").read_text())
    task = load_task()
    demos = OmegaConf.create({"placement_range": 1.2, "scenes": "demos", "follower_force": True})
    env = make_eval_env(task, source, demos)  # the demos' own scenes: placement range 1
    try:
        env.reset(meta["object"], int(meta["seed"]))
        record = env.placement_record()
        for key in KEYS:
            assert record[key] == meta[key], key  # exact, after the YAML round trip
        np.testing.assert_array_equal(oracle_values(env, KEYS), np.float32(meta["object_xy"] + meta["cabinet_xy"]))
        # the fixed set: the placement a trial records is the scene its env resets to
        fixed = OmegaConf.create({"objects": ["foam_ball"], "trials": 2, "base_seed": 2147483648,
                                  "placement_seed": 0, "placement_range": 1.2, "scenes": "fixed",
                                  "follower_force": True})
        env.placement_range = 1.2
        for trial in evaluation_set(source, fixed, 0, task=task):
            env.reset(trial.object_name, trial.seed)
            assert {k: env.placement_record()[k] for k in KEYS} == {k: trial.placement[k] for k in KEYS}
    finally:
        env.close()


def test_the_oracle_model_config_is_bi_act_seeing_plus_the_placement():
    from hydra import compose, initialize_config_dir

    from dabi_exp.util.config_dir import CONF_DIR

    with initialize_config_dir(str(CONF_DIR), version_base=None):
        oracle = compose("config", overrides=["model=bi_act_seeing_oracle"]).model
        seeing = compose("config", overrides=["model=bi_act_seeing"]).model
    oracle, seeing = (OmegaConf.to_container(m, resolve=True) for m in (oracle, seeing))
    assert oracle.pop("oracle_inputs") == KEYS and oracle.pop("name") == "bi_act_seeing_oracle"
    seeing.pop("name")
    assert oracle == seeing
    oracle.pop("_target_")
    assert BiActConfig.from_cfg({**oracle, "oracle_inputs": KEYS}).oracle_inputs == KEYS
