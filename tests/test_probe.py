"""The vision probe: linear-probe R², the image-swap ratio, the pixel footprint and the app."""

import numpy as np
import pytest

from dabi_exp.evaluation.probe import linear_probe_r2, swap_sensitivity
from dabi_exp.formats.recording import CameraStream, Episode


def test_linear_probe_finds_a_linear_code_and_not_noise():
    rng = np.random.default_rng(0)
    groups = np.repeat(np.arange(20), 5)
    xy = np.repeat(rng.uniform(-0.03, 0.03, (20, 2)), 5, axis=0)
    mixing = rng.normal(size=(2, 30))
    coded = xy @ mixing + 0.001 * rng.normal(size=(100, 30))
    assert linear_probe_r2(coded, xy, groups) > 0.95
    noise = rng.normal(size=(100, 30))
    assert linear_probe_r2(noise, xy, groups) < 0.2
    with pytest.raises(ValueError, match="at least 3 demos"):
        linear_probe_r2(coded[:10], xy[:10], groups[:10])


def _episode(name, x, frames=20, ratio=10):
    t_robot = np.arange(frames * ratio) / 1000.0
    leader = np.zeros((len(t_robot), 15), np.float32)
    leader[:, 0] = x  # the demo's leader stream sits at its object's x
    images = np.full((frames, 8, 8, 3), int(100 + 1000 * x), np.uint8)
    cams = {c: CameraStream(np.arange(frames) * ratio / 1000.0, images) for c in ("overhead", "gripper")}
    return Episode(t_robot, leader, leader.copy(), cams, {"object": "foam_ball", "object_xy": [x, 0.0]},
                   path=None)


class _Policy:
    """Predicts joint 0 from the images' brightness (seeing) or from the state (copycat)."""

    camera_names = ["overhead", "gripper"]

    def __init__(self, sees: bool):
        self.sees = sees

    def __call__(self, images, state):
        value = (float(images[0, 0, 0, 0]) - 100) / 1000.0 if self.sees else float(state[0])
        out = np.zeros((5, 15), np.float32)
        out[:, 0] = value
        return out


def test_swap_ratio_separates_a_seeing_policy_from_a_copycat():
    demos = [_episode("a", 0.01), _episode("b", 0.03), _episode("c", 0.05)]
    seeing = swap_sensitivity(_Policy(True), demos)
    copycat = swap_sensitivity(_Policy(False), demos)
    assert seeing["pairs"] == 2 and seeing["ratio"] == pytest.approx(1.0, abs=0.02)
    assert copycat["ratio"] == pytest.approx(0.0, abs=1e-6)
    assert set(seeing["by_fraction"]) == {"0.1", "0.2", "0.3", "0.4"}


def test_footprint_grows_with_the_framed_overhead_camera():
    from hydra import compose, initialize_config_dir
    from dabi_exp.util.config_dir import CONF_DIR

    from dabi_exp.tasks.put_in_drawer.footprint import describe_footprint, pixel_footprint

    with initialize_config_dir(str(CONF_DIR), version_base=None):
        study = compose("config", overrides=["source=sim_study", "source.image.height=48", "source.image.width=64"])
        framed = compose("config", overrides=["source=sim_framed", "source.image.height=48", "source.image.width=64"])
    a = pixel_footprint(study.source, "red_bouncy")
    b = pixel_footprint(framed.source, "red_bouncy")
    assert set(a["cameras"]) == {"overhead", "gripper@home", "gripper@above_object"}
    assert b["cameras"]["overhead"]["object_px"] > 1.5 * a["cameras"]["overhead"]["object_px"]
    assert b["cameras"]["overhead"]["placement_shift_px"] > a["cameras"]["overhead"]["placement_shift_px"]
    assert "overhead:" in describe_footprint(b)


def test_sim_seeing_records_the_demos_the_wrist_calibration_ran_on():
    """source=sim_seeing is the calibrated `see_wrist_*` setting: the same source hash, so the
    same demos and cache entry, as sim_framed with the wrist camera back on the palm."""
    from hydra import compose, initialize_config_dir

    from dabi_exp.source.prepare import source_hash
    from dabi_exp.util.config_dir import CONF_DIR

    with initialize_config_dir(str(CONF_DIR), version_base=None):
        seeing = compose("config", overrides=["source=sim_seeing"])
        wrist = compose("config", overrides=["source=sim_framed", "source.scene.gripper_cam_mount=[0.07,0.0,0.03]",
                                             "source.scene.gripper_cam_tilt_deg=20.0"])
        full = compose("config", overrides=["source=sim_full_seeing"])
        default = compose("config", overrides=["source=sim"])
    assert source_hash(seeing.source) == source_hash(wrist.source)
    assert full.source.scene.overhead_fov == seeing.source.scene.overhead_fov
    assert list(full.source.scene.gripper_cam_mount) == list(seeing.source.scene.gripper_cam_mount)
    assert full.source.operator == default.source.operator  # the person-like operator kept
    assert full.source.scene.cabinet_jitter == default.source.scene.cabinet_jitter


def test_probe_app_names_a_checkpoint_that_is_no_run_s(tmp_path):
    from omegaconf import OmegaConf

    from dabi_exp.probe import probe

    cfg = OmegaConf.create({"checkpoint": str(tmp_path / "missing.ckpt"), "recordings": None, "threads": 1})
    with pytest.raises(ValueError, match=r"checkpoint=.*missing\.ckpt: no such file"):
        probe(cfg)
    loose = tmp_path / "checkpoints" / "last.ckpt"
    loose.parent.mkdir()
    loose.write_bytes(b"not used")
    cfg.checkpoint = str(loose)
    with pytest.raises(ValueError, match="config_resolved.yaml"):
        probe(cfg)
    assert not (tmp_path / "probe.json").exists()


def _grasp_episode(frames=200, ratio=10, grasp_at=0.45, arm=(0.1, 0.6, -0.9, 0.3)):
    """A demo whose leader holds the arm still and closes the gripper around ``grasp_at``."""
    t_robot = np.arange(frames * ratio) / 1000.0
    leader = np.zeros((len(t_robot), 15), np.float32)
    leader[:, :4] = arm
    n = len(t_robot)
    leader[:, 4] = 0.016
    close = int(grasp_at * n)
    leader[close:close + 20, 4] = np.linspace(0.016, 0.002, 20)
    leader[close + 20:, 4] = 0.002
    images = np.zeros((frames, 8, 8, 3), np.uint8)
    cams = {c: CameraStream(np.arange(frames) * ratio / 1000.0, images) for c in ("overhead", "gripper")}
    return Episode(t_robot, leader, leader.copy(), cams, {"object": "foam_ball", "object_xy": [0.1, 0.0]},
                   path=None)


class _ArmPolicy:
    """Predicts the arm pose ``arm`` for the whole chunk."""

    camera_names = ["overhead", "gripper"]

    def __init__(self, arm):
        self.arm = np.asarray(arm, np.float32)

    def __call__(self, images, state):
        out = np.zeros((60, 15), np.float32)
        out[:, :4] = self.arm
        return out


def test_grasp_fit_measures_the_predicted_tool_point_at_the_grasp():
    from dabi_exp.evaluation.probe import grasp_fit, grasp_sample
    from dabi_exp.source.sim.kinematics import JOINT1_ORIGIN, forward_kinematics

    arm = (0.1, 0.6, -0.9, 0.3)
    ep = _grasp_episode(arm=arm)
    g = grasp_sample(ep.leader)
    assert 900 <= g < 920  # inside the closing ramp
    exact = grasp_fit(_ArmPolicy(arm), [ep, _grasp_episode(arm=arm)])
    assert exact["demos"] == 2
    assert set(exact["by_lead_s"]) == {"0.1", "0.3", "0.5"}
    assert all(v["max_cm"] < 1e-4 for v in exact["by_lead_s"].values())
    off = (arm[0] + 0.05, *arm[1:])  # the base turned 0.05 rad: the tool point moves a chord of it
    r = float(np.linalg.norm(forward_kinematics(np.array(arm, np.float32))[:2] - JOINT1_ORIGIN[:2]))
    missed = grasp_fit(_ArmPolicy(off), [ep])
    for v in missed["by_lead_s"].values():
        assert v["median_cm"] == pytest.approx(100 * 2 * r * np.sin(0.025), rel=1e-3)
    # a demo whose gripper never closes has no grasp, and then there is nothing to measure
    still = _grasp_episode(arm=arm)
    still.leader[:, 4] = 0.016
    assert grasp_sample(still.leader) is None and grasp_fit(_ArmPolicy(arm), [still]) is None
