"""The warped design space (``DesignSpace(warped=True)``): the warp of the whole finger solid, its NumPy and Warp
twins, contact on warped faces, and that a zero warp is the relief finger exactly."""

import numpy as np
import pytest
import trimesh
import warp as wp
from scipy.spatial.transform import Rotation

from wgripper.config import get_preset
from wgripper.gripper.design import (BEND_TOP, FINGER_DROP, FINGER_HEIGHT, FINGER_WIDTH, OPEN_GAP, WARP_SIZE,
                                     DesignSpace, deform, deform_normal, field, undeform, warp_profiles)
from wgripper.objects.mesh import prepare
from wgripper.sim.geometry import slide_limit
from wgripper.sim.scenario import make_scenario
from wgripper.sim.trials import TrialSimulator, run_trials

HAND_Z = 0.25
"""Palm height of the static contact tests [m]: far above the floor."""


def _random_warp(rng, designs=1):
    space = DesignSpace(warped=True)
    return space.to_warp(rng.uniform(size=(designs, space.size)))


def _box(size, name="box"):
    return prepare(trimesh.creation.box(size), name, 0, normalise=False, pose_mode="as_given")


def _contact_force(obj, control, warp, position, quat):
    """Contact force [N] on ``obj`` at the given pose, hand at HAND_Z, fingers open: one contact evaluation."""
    preset = get_preset("design")
    scenario = make_scenario([obj], 1, preset.trial, 0.0, 0)
    scenario.position[0, 0] = position
    scenario.quat[0, 0] = quat
    sim = TrialSimulator(1, preset.sim, "cpu")
    sim.load(np.zeros(1, int), np.zeros(1, int), np.zeros(1, int), [obj], control, scenario, preset.trial, warp)
    for b in sim.buffers:
        b.hand.assign(np.array([[0.0, 0.0, HAND_Z]], dtype=np.float32))
    sim.step(sim.states[0], sim.states[1], sim.buffers[0], sim.buffers[1], sim.sums)
    return sim.sums.wrench.numpy()[0, :3]


def _angle(a, b):
    return np.degrees(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1)))


def test_the_warp_is_one_to_one_and_its_normal_is_the_inverse_transpose(rng):
    g = _random_warp(rng)[0, 0]
    a, v, w = (rng.uniform(lo, hi, 200) for lo, hi in ((-0.02, 0.025), (-0.02, 0.02), (-0.03, 0.03)))
    back = undeform(g, *deform(g, a, v, w))
    np.testing.assert_allclose(np.stack(back), np.stack([a, v, w]), atol=1e-12)
    # J^-T n against a central-difference Jacobian, away from the bend's top where its slope is cut.
    eps = 1e-7
    for k in range(20):
        p = np.array([a[k], v[k], w[k] if abs(w[k] - BEND_TOP) > 1e-3 else w[k] - 2e-3])
        J = np.stack([(np.array(deform(g, *(p + eps * e))) - np.array(deform(g, *(p - eps * e)))) / (2 * eps)
                      for e in np.eye(3)], 1)
        n = rng.normal(size=3)
        np.testing.assert_allclose(deform_normal(g, p[1], p[2], n), np.linalg.solve(J.T, n), rtol=1e-5, atol=1e-8)
        assert np.linalg.det(J) >= 0.75 - 1e-9


def test_the_top_and_the_mounts_do_not_move(rng):
    g = _random_warp(rng)[0, 0]
    v = np.linspace(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, 9)
    a2, v2, _ = deform(g, np.full_like(v, -0.01), v, np.full_like(v, FINGER_HEIGHT / 2))
    np.testing.assert_allclose(v2, v, atol=1e-15)
    w = np.linspace(BEND_TOP, FINGER_HEIGHT / 2, 20)
    assert np.abs(warp_profiles(g, w)[2]).max() < 1e-15  # no bend above BEND_TOP: the back face stays put


def test_warp_twins_agree(rng):
    from wgripper.kernels import finger_field

    g = _random_warp(rng)
    ws = np.linspace(-FINGER_HEIGHT / 2 + 1e-4, FINGER_HEIGHT / 2 - 1e-4, 97)
    ws = ws[np.abs(ws - BEND_TOP) > 1e-4]
    value = wp.zeros(len(ws), dtype=wp.vec3)
    slope = wp.zeros(len(ws), dtype=wp.vec3)

    @wp.kernel
    def eval_warp(design_warp: wp.array3d[float], w_in: wp.array[float], value: wp.array[wp.vec3],
                  slope: wp.array[wp.vec3]):
        i = wp.tid()
        val, slo = finger_field.finger_warp(design_warp, 0, 1, w_in[i])
        value[i] = val
        slope[i] = slo

    wp.launch(eval_warp, dim=len(ws), inputs=[wp.array(g, dtype=float), wp.array(ws, dtype=float)],
              outputs=[value, slope])
    want = warp_profiles(g[0, 1], ws)
    np.testing.assert_allclose(value.numpy(), np.stack(want[:3], 1), atol=1e-7)
    np.testing.assert_allclose(slope.numpy(), np.stack(want[3:], 1), atol=2e-5)


def test_warped_finger_samples_are_the_relief_samples_taken_through_the_warp(bench, rng):
    preset = get_preset("design")
    obj = bench.objects[0]
    scenario = make_scenario([obj], 1, preset.trial, 0.0, 0)
    space = DesignSpace(warped=True)
    u = rng.uniform(size=space.size)
    control, warp = space.to_control(u[None]), space.to_warp(u[None])
    sim = TrialSimulator(1, preset.sim, "cpu")
    sim.load(np.zeros(1, int), np.zeros(1, int), np.zeros(1, int), [obj], control, scenario, preset.trial)
    relief, relief_w = sim.finger_sample.numpy().copy(), sim.finger_weight.numpy().copy()
    sim.load(np.zeros(1, int), np.zeros(1, int), np.zeros(1, int), [obj], control, scenario, preset.trial, warp)
    warped, warped_w = sim.finger_sample.numpy(), sim.finger_weight.numpy()
    for f in range(2):
        a, v, w = relief[0, f].T
        np.testing.assert_allclose(warped[0, f], np.stack(deform(warp[0, f], a, v, w), 1), atol=2e-6)
    # The warped surface's area: the pad's width grows with the side offsets.
    assert warped_w.sum() != pytest.approx(relief_w.sum(), rel=1e-3)


def test_zero_warp_is_the_relief_finger_exactly(bench, rng):
    relief = DesignSpace()
    warped = DesignSpace(warped=True)
    u = np.clip(relief.neutral + rng.normal(0, 0.1, (2, relief.size)), 0, 1)
    uw = np.concatenate([u, np.tile(warped.neutral[relief.size:], (2, 1))], 1)
    assert not warped.to_warp(uw).any()
    objs = bench.objects[:2]
    a = run_trials(u, objs, 2, 1.0, "design", seed=5)
    b = run_trials(uw, objs, 2, 1.0, "design", seed=5, design_space=warped)
    np.testing.assert_array_equal(a.final_position, b.final_position)
    np.testing.assert_array_equal(a.shake, b.shake)


def test_corner_on_a_bent_face_is_pushed_along_the_warped_normal():
    """Tolerance 2 degrees: the bent inner face's normal is J^-T n of the flat one."""
    control = np.zeros((1, 2, 5, 5))
    warp = np.zeros((1, 2, WARP_SIZE))
    warp[0, 0, 6:] = (0.015, 0.005)  # the left finger's tip curls 15 mm toward the object
    w0 = -0.02
    b, b_w = warp_profiles(warp[0, 0], np.array(w0))[2], warp_profiles(warp[0, 0], np.array(w0))[5]
    n_finger = np.array([1.0, 0.0, -float(b_w)]) / np.hypot(1.0, float(b_w))
    assert abs(float(b_w)) > 0.2  # a slope well away from flat
    obj = _box((0.04, 0.04, 0.04))
    corner = np.array([-1.0, -1.0, -1.0]) / np.sqrt(3.0)
    rot, _ = Rotation.align_vectors([-n_finger], [corner])
    depth = 3e-4
    tip = np.array([-OPEN_GAP / 2 + float(b), 0.0, HAND_Z - FINGER_DROP + w0]) - depth * n_finger
    centre = tip - rot.apply(corner * 0.02 * np.sqrt(3.0))
    force = _contact_force(obj, control, warp, centre, rot.as_quat())
    assert np.linalg.norm(force) > 0.5
    assert _angle(force, n_finger) < 2.0
    # The same corner on the unbent finger is 15 mm in front of its face: untouched.
    assert np.linalg.norm(_contact_force(obj, control, None, centre, rot.as_quat())) == 0.0


def test_a_widened_side_pushes_what_lies_beside_the_relief_finger():
    """A small block 7 mm beside the neutral pad's +y side, at the finger's depth, is touched once that side
    moves 10 mm outward, and pushed along +y."""
    control = np.zeros((1, 2, 5, 5))
    warp = np.zeros((1, 2, WARP_SIZE))
    warp[0, 0, 3:6] = 0.01
    obj = _box((0.006, 0.01, 0.01))
    centre = (-OPEN_GAP / 2 - 0.01, FINGER_WIDTH / 2 + 0.007 + 0.005, HAND_Z - FINGER_DROP - 0.022)
    assert np.linalg.norm(_contact_force(obj, control, None, centre, [0, 0, 0, 1])) == 0.0
    force = _contact_force(obj, control, warp, centre, [0, 0, 0, 1])
    assert np.linalg.norm(force) > 1.0
    assert _angle(force, np.array([0.0, 1.0, 0.0])) < 10.0


def test_bent_fingers_stop_where_they_meet():
    control = np.zeros((1, 2, 5, 5))
    warp = np.zeros((1, 2, WARP_SIZE))
    warp[0, :, 6] = 0.015  # both tips curl in
    w = np.linspace(-FINGER_HEIGHT / 2, FINGER_HEIGHT / 2, 61)
    reach = 2 * warp_profiles(warp[0, 0], w)[2].max()
    assert reach == pytest.approx(0.03)
    assert slide_limit(control, 0.05, warp)[0] == pytest.approx((OPEN_GAP - reach) / 2, abs=1e-6)
    assert slide_limit(control, 0.05)[0] == pytest.approx(0.05)


def _central_differences(loss, g0, h):
    fd = np.zeros_like(g0)
    for idx in np.ndindex(*g0.shape[1:]):
        e = g0.copy()
        e[(0, *idx)] += h
        a = loss(e)
        e[(0, *idx)] -= 2 * h
        fd[(0, *idx)] = (a - loss(e)) / (2 * h)
    return fd


def _warped_design(seed):
    space = DesignSpace(warped=True)
    rng = np.random.default_rng(seed)
    u = space.neutral.copy()
    u[:50] = np.clip(u[:50] + rng.normal(0, 0.05, 50), 0.05, 0.95)
    u[50:] = np.clip(u[50:] + rng.uniform(0.05, 0.15, 16), 0.05, 0.95)
    return space.to_control(u[None]).astype(np.float32), space.to_warp(u[None])


def test_the_warp_placement_and_solid_depth_have_exact_adjoints():
    """d/d(warp) of the finger samples' positions and areas (``place_finger_samples``) and of the depth and normal
    of points inside the warped solids (``finger_solid_depth``), through taped launches, against central
    differences: within 1% of the gradient's norm."""
    from wgripper.kernels import finger_contact as fc
    from wgripper.kernels import finger_field as ff
    from wgripper.kernels import finger_surface as fs
    from wgripper.sim.geometry import finger_template

    control, g0 = _warped_design(1)
    table = wp.zeros((1, 2, ff.TABLE_NV, ff.TABLE_NW), dtype=wp.vec3)
    ff.launch_tabulate(wp.array(control, dtype=float), table)
    face, param, area = finger_template(fc.FINGER_TILE, fc.FINGER_GROUP, 0.004)
    tmpl = (wp.array(face, dtype=int), wp.array(param.astype(np.float32), dtype=wp.vec2),
            wp.array(area.astype(np.float32), dtype=float))
    S = len(face)
    rng = np.random.default_rng(2)
    r_pos = wp.array(rng.normal(size=(1, 2, S, 3)).astype(np.float32), dtype=wp.vec3)
    r_area = wp.array(rng.normal(size=(1, 2, S)).astype(np.float32) * 1e-4, dtype=float)
    # Points inside both warped solids: the relief solid's interior taken through the warp.
    v, w, lam = rng.uniform(-0.02, 0.02, 300), rng.uniform(-0.03, 0.03, 300), rng.uniform(0.05, 0.95, 300)
    points = []
    for f, sign in ((0, 1.0), (1, -1.0)):
        a = -0.02 + lam * (0.02 + field(control[0, f].astype(float), v, w)[0])
        a2, v2, w2 = deform(g0[0, f], a, v, w)
        points.append(np.stack([-sign * OPEN_GAP / 2 + sign * a2, v2, w2 + HAND_Z - FINGER_DROP], 1))
    P = wp.array(np.concatenate(points).astype(np.float32), dtype=wp.vec3)
    fingers = wp.array(np.repeat([0, 1], 300).astype(np.int32), dtype=int)
    r_depth = wp.array(rng.normal(size=(600, 4)).astype(np.float32), dtype=wp.vec4)

    @wp.kernel
    def placement_loss(p: wp.array3d[wp.vec3], wt: wp.array3d[float], r1: wp.array3d[wp.vec3], r2: wp.array3d[float],
                       out: wp.array[float]):
        d, f, i = wp.tid()
        wp.atomic_add(out, 0, wp.dot(p[d, f, i], r1[d, f, i]) + wt[d, f, i] * r2[d, f, i])

    @wp.kernel
    def depth_loss(table: wp.array4d[wp.vec3], warp: wp.array3d[float], P: wp.array[wp.vec3], F: wp.array[int],
                   R: wp.array[wp.vec4], out: wp.array[float]):
        i = wp.tid()
        d, n, face = fc.finger_solid_depth(table, warp, 0, F[i], P[i], wp.vec3(0.0, 0.0, HAND_Z), 0.0, -1)
        r = R[i]
        wp.atomic_add(out, 0, r[0] * d * 100.0 + r[1] * n[0] + r[2] * n[1] + r[3] * n[2])

    def placement(g, grad=False):
        warp = wp.array(g.astype(np.float32), dtype=float, requires_grad=grad)
        pts = wp.zeros((1, 2, S), dtype=wp.vec3, requires_grad=grad)
        wt = wp.zeros((1, 2, S), dtype=float, requires_grad=grad)
        out = wp.zeros(1, dtype=float, requires_grad=grad)
        tape = wp.Tape()
        with tape:
            wp.launch(fs.place_finger_samples, dim=(1, 2, S), inputs=[table, warp, *tmpl],
                      outputs=[pts, wp.zeros((1, 2, S), dtype=wp.vec3), wt])
            wp.launch(placement_loss, dim=(1, 2, S), inputs=[pts, wt, r_pos, r_area], outputs=[out])
        if grad:
            tape.backward(loss=out)
            return warp.grad.numpy()
        return float(out.numpy()[0])

    def depth(g, grad=False):
        warp = wp.array(g.astype(np.float32), dtype=float, requires_grad=grad)
        out = wp.zeros(1, dtype=float, requires_grad=grad)
        tape = wp.Tape()
        with tape:
            wp.launch(depth_loss, dim=600, inputs=[table, warp, P, fingers, r_depth], outputs=[out])
        if grad:
            tape.backward(loss=out)
            return warp.grad.numpy()
        return float(out.numpy()[0])

    for loss, h in ((placement, 1e-4), (depth, 2e-5)):
        taped, fd = loss(g0, True), _central_differences(loss, g0, h)
        assert np.linalg.norm(taped - fd) <= 0.01 * np.linalg.norm(fd), (loss.__name__, taped, fd)
