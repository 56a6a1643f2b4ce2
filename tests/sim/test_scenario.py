"""Initial conditions of trials (docs/protocol.md, "One trial")."""

import numpy as np
import pytest

from wgripper.config import get_preset
from wgripper.gripper.design import OPEN_GAP
from wgripper.sim.scenario import make_scenario, reach_past_fingers


@pytest.fixture(scope="module")
def chairs():
    from wgripper.objects.datasets import load_dataset

    return load_dataset("chairs", count=6).objects


def test_extent_placement_keeps_objects_between_the_fingers(chairs):
    trial = get_preset("design", placement="com").trial
    com = make_scenario(chairs, 8, trial, 1.0, seed=2)
    extent = make_scenario(chairs, 8, get_preset("design", placement="extent").trial, 1.0, seed=2)
    # Centred on the centre of mass, chairs (mass off the middle of their extent) often reach into a finger.
    assert (reach_past_fingers(chairs, com) > 0.005).any()
    limit = OPEN_GAP - trial.fit_clearance
    assert reach_past_fingers(chairs, extent).max() <= limit / 2 - OPEN_GAP / 2 + 1e-6
    # Same draws otherwise: the same poses and heights, only the x/y placement differs.
    np.testing.assert_array_equal(com.quat, extent.quat)
    np.testing.assert_array_equal(com.grasp_z, extent.grasp_z)
    assert com.fits.all() and extent.fits.all()


def test_placement_must_be_known():
    with pytest.raises(ValueError, match="placement"):
        get_preset("design", placement="middle")


def test_an_object_lower_than_the_fingertips_still_gets_a_pose():
    """A 5 mm slab lies wholly below the 1 cm fingertip height: it is placed, not refused with a crash."""
    import trimesh

    from wgripper.objects.mesh import prepare

    slab = prepare(trimesh.creation.box((0.04, 0.04, 0.005)), "slab", 0, normalise=False, pose_mode="as_given")
    sc = make_scenario([slab], 2, get_preset("design").trial, 0.0, seed=0)
    assert np.isfinite(sc.position).all() and sc.fits.all()
