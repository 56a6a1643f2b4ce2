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
