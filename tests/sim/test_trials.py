"""Physical sanity of whole trials: each of these can fail if the simulation is wrong."""

import numpy as np
import pytest

from wgripper.config import SimConfig, get_preset
from wgripper.gripper.design import DesignSpace
from wgripper.sim.executor import merge_by_objects
from wgripper.sim.trials import run_trials

NEUTRAL = DesignSpace().neutral


@pytest.mark.parametrize("mass", [0.1, 0.3])
def test_object_left_alone_stays_at_rest(bench, mass, device):
    # No grip force: the fingers never close and the hand passes around the object.
    preset = get_preset("bench", grip_force=0.0, mass_min=mass, mass_max=mass)
    res = run_trials(NEUTRAL, bench.objects, 2, preset=preset, seed=0, device=device)
    drift = np.linalg.norm(res.final_position - res.scenario.position[None], axis=-1)[0]
    flat_based = [0, 1, 3]  # cube, upright cylinder, hull on its face
    assert drift[flat_based].max() < 2e-3, drift
    # A (faceted) sphere on a plane is neutrally stable: it may roll onto three samples, never sink or jump.
    assert drift[2].max() < 1.5e-2
    dz = np.abs(res.final_position[..., 2] - res.scenario.position[None, ..., 2])
    assert dz.max() < 2e-3, dz
    assert not res.grasp.any() and not res.shake.any()
    assert res.max_penetration.max() < 3e-3


def test_zero_friction_drops_every_object(bench, device):
    res = run_trials(NEUTRAL, bench.objects, 2, preset=get_preset("bench", mu=0.0), seed=0, device=device)
    assert not res.grasp.any()
    assert np.all(res.final_position[..., 2] < 0.05)


def test_neutral_fingers_hold_bench_objects_at_30N(bench, device):
    res = run_trials(NEUTRAL, bench.objects, 4, preset="bench", seed=7, device=device)
    assert res.grasp.all(), res.grasp
    assert res.shake.mean() >= 0.9
    assert not res.nonfinite.any()


def test_identical_designs_give_identical_trials(bench, device):
    res = run_trials(np.stack([NEUTRAL, NEUTRAL]), bench.objects[:2], 2, preset="bench", seed=3, device=device)
    np.testing.assert_array_equal(res.final_position[0], res.final_position[1])
    np.testing.assert_array_equal(res.grasp[0], res.grasp[1])


def test_splitting_a_batch_by_objects_changes_nothing(bench, device):
    whole = run_trials(NEUTRAL, bench.objects, 2, preset="bench", seed=5, device=device)
    parts = [run_trials(NEUTRAL, bench.objects[:1], 2, preset="bench", seed=5, device=device),
             run_trials(NEUTRAL, bench.objects[1:], 2, preset="bench", seed=5, device=device)]
    merged = merge_by_objects(parts)
    np.testing.assert_array_equal(merged.final_position, whole.final_position)
    np.testing.assert_array_equal(merged.shake, whole.shake)


def test_batches_larger_than_a_cpu_chunk_match_their_parts(bench, device):
    """Two full chunks on one cached simulator: each chunk's results must survive the next chunk."""
    from wgripper.sim.trials import CPU_CHUNK_WORLDS

    per_object = CPU_CHUNK_WORLDS // 2
    whole = run_trials(NEUTRAL, bench.objects, per_object, preset="bench", seed=9, device=device)  # 4 objects: 2 chunks
    first = run_trials(NEUTRAL, bench.objects[:2], per_object, preset="bench", seed=9, device=device)
    second = run_trials(NEUTRAL, bench.objects[2:], per_object, preset="bench", seed=9, device=device)
    np.testing.assert_array_equal(whole.final_position[0, :2], first.final_position[0])
    np.testing.assert_array_equal(whole.final_position[0, 2:], second.final_position[0])


def test_given_scenario_replays_the_drawn_one_and_a_moved_object_moves(bench, device):
    import copy

    drawn = run_trials(NEUTRAL, bench.objects[:2], 2, preset="bench", seed=4, device=device)
    replay = run_trials(NEUTRAL, bench.objects[:2], 2, preset="bench", seed=123, scenario=drawn.scenario, device=device)
    np.testing.assert_array_equal(replay.final_position, drawn.final_position)
    moved = copy.deepcopy(drawn.scenario)
    moved.position[..., 1] += 0.004  # 4 mm along the pads: the object ends 4 mm further along y
    shifted = run_trials(NEUTRAL, bench.objects[:2], 2, preset="bench", scenario=moved, device=device)
    held = drawn.grasp[0] & shifted.grasp[0]
    assert held.any()
    dy = shifted.final_position[0, ..., 1] - drawn.final_position[0, ..., 1]
    np.testing.assert_allclose(dy[held], 0.004, atol=1.5e-3)
    with pytest.raises(ValueError, match="scenario has shape"):
        run_trials(NEUTRAL, bench.objects[:1], 2, preset="bench", scenario=drawn.scenario, device=device)


def test_bad_inputs_are_refused(bench):
    with pytest.raises(ValueError, match="length"):
        run_trials(np.zeros(3), bench.objects, 1)
    with pytest.raises(ValueError, match="non-finite"):
        run_trials(np.full(50, np.nan), bench.objects, 1)
    with pytest.raises(ValueError, match="trials"):
        run_trials(NEUTRAL, bench.objects, 0)
    with pytest.raises(ValueError, match="preset"):
        run_trials(NEUTRAL, bench.objects, 1, preset="nope")


def test_finger_sample_spacing_sets_the_finger_template():
    from wgripper.kernels import finger_contact, finger_surface
    from wgripper.sim.geometry import finger_template

    inner = {}
    for spacing in (0.004, 0.002):
        face, param, area = finger_template(finger_contact.FINGER_TILE, finger_contact.FINGER_GROUP, spacing)
        real = (face == finger_surface.FACE_INNER) & (area > 0)
        inner[spacing] = (real.sum(), area[real].max(), param[real])
        # The inner face's samples span the whole pad, edges included, in both.
        assert np.allclose(param[real].min(0), [-0.02, -0.03]) and np.allclose(param[real].max(0), [0.02, 0.03])
    assert inner[0.004][0] == 11 * 16 and inner[0.002][0] == 21 * 31
    assert inner[0.002][1] == pytest.approx(inner[0.004][1] / 4)
    with pytest.raises(ValueError, match="finger_sample_spacing"):
        SimConfig(finger_sample_spacing=0.02)
