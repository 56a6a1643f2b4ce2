"""Initial conditions of trials (PROTOCOL.md, "One trial")."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wgripper.config import get_preset
from wgripper.gripper.design import OPEN_GAP
from wgripper.sim.scenario import TIP_BELOW_TOP, TIP_MIN_Z, make_scenario


def _reach(objects, sc):
    """How far each placed object reaches past a finger's inner face at grasp height [m], [O, T]."""
    out = np.zeros(sc.position.shape[:2])
    for o, obj in enumerate(objects):
        cloud = np.concatenate([obj.vertices, obj.points.astype(np.float64)])
        for t in range(out.shape[1]):
            p = cloud @ Rotation.from_quat(sc.quat[o, t]).as_matrix().T + sc.position[o, t]
            x = p[p[:, 2] >= max(TIP_MIN_Z, p[:, 2].max() - TIP_BELOW_TOP), 0]
            out[o, t] = max(x.max(), -x.min()) - OPEN_GAP / 2
    return out


@pytest.fixture(scope="module")
def chairs():
    from wgripper.objects.datasets import load_dataset

    return load_dataset("chairs", count=6).objects


def test_extent_placement_keeps_objects_between_the_fingers(chairs):
    trial = get_preset("design").trial
    com = make_scenario(chairs, 8, trial, 1.0, seed=2)
    extent = make_scenario(chairs, 8, get_preset("design", placement="extent").trial, 1.0, seed=2)
    # Centred on the centre of mass, chairs (mass off the middle of their extent) often reach into a finger.
    assert (_reach(chairs, com) > 0.005).any()
    limit = OPEN_GAP - trial.fit_clearance
    assert _reach(chairs, extent).max() <= limit / 2 - OPEN_GAP / 2 + 1e-6
    # Same draws otherwise: the same poses and heights, only the x/y placement differs.
    np.testing.assert_array_equal(com.quat, extent.quat)
    np.testing.assert_array_equal(com.grasp_z, extent.grasp_z)
    assert com.fits.all() and extent.fits.all()


def test_placement_must_be_known():
    with pytest.raises(ValueError, match="placement"):
        get_preset("design", placement="middle")
