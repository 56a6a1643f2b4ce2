"""The success labels of PROTOCOL v3, in wgripper and in the MuJoCo reference: a tall object gripped at its
top and held still through the shake succeeds, though its centre sits more than shake_radius below the
pinch centre (the v2 test failed it before the shake began)."""

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from wgripper.config import get_preset
from wgripper.gripper.design import FINGER_DROP, OPEN_GAP, DesignSpace
from wgripper.objects.mesh import prepare
from wgripper.sim.trials import run_trials
from wgripper.validate.crosscheck import turn_in_hand

SPACE = DesignSpace()


@pytest.fixture(scope="module")
def tall_bar():
    # 4 x 4 x 16 cm upright: the fingers span its top 5 cm, its centre is 8 cm up, the pinch 12 cm up.
    bar = trimesh.creation.box((0.04, 0.04, 0.16))
    bar.apply_translation((0.0, 0.0, 0.08))
    return [prepare(bar, "tall-bar", 0, normalise=False, pose_mode="as_given")]


def _preset():
    # Heavy grip, light bar, no shake: nothing moves in the hand, so only the label's definition decides.
    return get_preset("design", grip_force=30.0, mass_min=0.05, mass_max=0.05)


def test_a_tall_object_held_still_passes_the_shake(tall_bar, device):
    res = run_trials(SPACE.neutral, tall_bar, 2, 0.0, _preset(), seed=0, device=device, record_every=50)
    assert res.grasp.all() and res.shake.all(), (res.grasp, res.shake)
    traj = res.info["trajectory"]
    pinch = traj["hand"][-1, 0, 0] - np.array([0.0, 0.0, FINGER_DROP])
    below = pinch[:, 2] - traj["body_q"][-1, 0, 0, :, 2]
    # Its centre is further below the pinch than the shake radius: v2 would have called it dropped.
    assert np.all(below > _preset().trial.shake_radius), below
    # Each finger travelled half the open gap less half the bar's width along the closing axis.
    assert traj["slide"].shape == traj["time"].shape + (1, 1, 2)
    rot = Rotation.from_quat(traj["body_q"][-1, 0, 0, :, 3:]).as_matrix()  # Warp quaternions are (x, y, z, w)
    width = np.abs(rot[:, 0, :]) @ np.array([0.04, 0.04, 0.16])
    np.testing.assert_allclose(traj["slide"][-1, 0, 0], (OPEN_GAP - width) / 2, atol=1e-3)


def test_mujoco_labels_it_the_same(tall_bar):
    pytest.importorskip("mujoco")
    from wgripper.sim.scenario import make_scenario
    from wgripper.validate.mujoco_ref import run_mujoco_trials

    preset = _preset()
    sc = make_scenario(tall_bar, 2, preset.trial, 0.0, seed=0)
    res = run_mujoco_trials(tall_bar, sc, SPACE.to_control(SPACE.neutral), preset)
    assert res.grasp.all() and res.shake.all(), (res.grasp, res.shake)


@pytest.fixture(scope="module")
def bumped_fingers_on_boxes():
    # One bump in the middle of each pad: a box is held at one point per finger and swings about the closing
    # axis by 3 to 180 degrees in the shake, mostly with its centre still within shake_radius.
    from wgripper.gripper.design import GRID_V, GRID_W
    from wgripper.objects.datasets import load_dataset

    u = SPACE.neutral.copy().reshape(2, GRID_V, GRID_W)
    u[:, 2, 2], u[:, 1, 1] = 1.0, 0.0
    return u.reshape(-1), load_dataset("boxes", count=5).objects


LIMIT = 40.0
"""A turn bound that a few of the fixture's trials pass and most fail (the most each turned in the shake)."""


def _check_turn_bound(turn, shake, shake_bounded):
    clear = np.abs(turn - LIMIT) > 1.0
    assert clear.sum() >= 0.8 * turn.size, turn
    expected = shake & (turn < LIMIT)
    np.testing.assert_array_equal(shake_bounded[clear], expected[clear])
    assert (shake_bounded != shake).any(), "the bound changed no label: the test no longer exercises it"


def test_the_shake_tests_turn_bound(bumped_fingers_on_boxes, device):
    u, objs = bumped_fingers_on_boxes
    res = run_trials(u, objs, 4, 1.0, "design", seed=3, device=device, record_every=1)  # the bound is per step
    traj = res.info["trajectory"]
    assert traj["time"][-1] == pytest.approx(3.0)
    turn = turn_in_hand(traj["time"], traj["body_q"][:, 0, ..., 3:])[1]
    bounded = run_trials(u, objs, 4, 1.0, get_preset("design", shake_turn_limit=LIMIT), seed=3, device=device)
    np.testing.assert_array_equal(bounded.grasp, res.grasp)
    _check_turn_bound(turn, res.shake[0], bounded.shake[0])
    # 180 degrees is no bound: the labels of PROTOCOL v3.
    unbounded = run_trials(u, objs, 4, 1.0, get_preset("design", shake_turn_limit=180.0), seed=3, device=device)
    np.testing.assert_array_equal(unbounded.shake, res.shake)


def test_mujoco_applies_the_same_turn_bound(bumped_fingers_on_boxes):
    pytest.importorskip("mujoco")
    from wgripper.sim.scenario import make_scenario
    from wgripper.validate.mujoco_ref import run_mujoco_trials

    u, objs = bumped_fingers_on_boxes
    preset = get_preset("design")
    sc = make_scenario(objs, 4, preset.trial, 1.0, seed=3)
    res = run_mujoco_trials(objs, sc, SPACE.to_control(u), preset, record_every=1)
    traj = res.info["trajectory"]
    turn = turn_in_hand(traj["time"], traj["body_q"][..., 3:])[1]
    bounded = run_mujoco_trials(objs, sc, SPACE.to_control(u), get_preset("design", shake_turn_limit=LIMIT))
    np.testing.assert_array_equal(bounded.grasp, res.grasp)
    _check_turn_bound(turn, res.shake, bounded.shake)
