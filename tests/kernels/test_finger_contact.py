"""The solid-gripper contact: the normals the protocol asks for, solid fingers and palm, fingers that meet,
and the fast (looping) kernels against their one-sample-a-thread taped twins."""

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from wgripper.config import get_preset
from wgripper.gripper.design import FINGER_DROP, GRID_W, H_MAX, H_MIN, OPEN_GAP, DesignSpace, field
from wgripper.objects.mesh import prepare
from wgripper.sim.geometry import slide_limit
from wgripper.sim.layout import WorldLayout
from wgripper.sim.scenario import make_scenario
from wgripper.sim.trials import ContactSums, StepBuffers, TrialSimulator, run_trials

HAND_Z = 0.25
"""Palm height of the static contact tests [m]: far above the floor."""


def _box(size, name="box"):
    return prepare(trimesh.creation.box(size), name, 0, normalise=False, pose_mode="as_given")


def _contact_force(obj, control, position, quat, slide=0.0, **sim_overrides):
    """Contact force [N] on ``obj`` at the given pose, with the hand at HAND_Z, from one contact evaluation
    (``sim_overrides``: SimConfig fields)."""
    preset = get_preset("design", **sim_overrides)
    scenario = make_scenario([obj], 1, preset.trial, 0.0, 0)
    scenario.position[0, 0] = position
    scenario.quat[0, 0] = quat
    sim = TrialSimulator(1, preset.sim, "cpu")
    sim.load(np.zeros(1, int), np.zeros(1, int), np.zeros(1, int), [obj], control, scenario, preset.trial)
    for b in sim.buffers:
        b.hand.assign(np.array([[0.0, 0.0, HAND_Z]], dtype=np.float32))
        b.slide.assign(np.array([slide], dtype=np.float32))
    sim.step(sim.states[0], sim.states[1], sim.buffers[0], sim.buffers[1], sim.sums)
    return sim.sums.wrench.numpy()[0, :3]


def _angle(a, b):
    return np.degrees(np.arccos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1)))


def _left_surface(control, res=0.0005):
    """World points of the left finger's inner face [N, 3] with the hand at HAND_Z, fingers open."""
    v, w = np.meshgrid(np.arange(-0.02, 0.02 + 1e-9, res), np.arange(-0.03, 0.03 + 1e-9, res), indexing="ij")
    h = field(control[0, 0], v, w)[0]
    return np.stack([-OPEN_GAP / 2 + h, v, HAND_Z - FINGER_DROP + w], -1).reshape(-1, 3)


def test_flat_face_on_a_ridge_is_pushed_along_the_face_normal():
    """Tolerance 2 degrees (docs/protocol.md, "Contact"): a flat face pressed 1 mm onto a lopsided ridge
    moves along its own normal, although the ridge's slopes under it do not cancel."""
    control = np.zeros((1, 2, 5, 5))
    control[0, 0, :, 1] = 0.02  # a lopsided horizontal ridge across the left pad
    control[0, 0, :, 2] = 0.012
    surface = _left_surface(control)
    apex = surface[np.argmax(surface[:, 0])]
    depth = 1e-3
    # A box wider than the pad (no edge of it on the ridge), its -x face 1 mm behind the ridge's apex.
    obj = _box((0.06, 0.06, 0.04))
    centre = (apex[0] - depth + 0.03, 0.0, apex[2])
    force = _contact_force(obj, control, centre, [0.0, 0.0, 0.0, 1.0])
    assert np.linalg.norm(force) > 1.0
    assert _angle(force, np.array([1.0, 0.0, 0.0])) < 2.0


def test_corner_on_a_sloped_face_is_pushed_along_the_finger_normal():
    """Tolerance 2 degrees: an object's corner takes the finger face's normal."""
    control = np.zeros((1, 2, 5, 5))
    control[0, 0] = np.linspace(0.005, 0.025, GRID_W)[None, :]  # h rises linearly up the left pad
    slope = 0.02 / 0.06
    n_finger = np.array([1.0, 0.0, -slope]) / np.hypot(1.0, slope)
    obj = _box((0.04, 0.04, 0.04))
    # Turn the cube so its corner (-1, -1, -1) points along -n_finger, at the pad's centre.
    corner = np.array([-1.0, -1.0, -1.0]) / np.sqrt(3.0)
    rot, _ = Rotation.align_vectors([-n_finger], [corner])
    depth = 3e-4
    h0 = 0.015  # the field at the pad centre
    tip = np.array([-OPEN_GAP / 2 + h0, 0.0, HAND_Z - FINGER_DROP]) - depth * n_finger
    centre = tip - rot.apply(corner * 0.02 * np.sqrt(3.0))
    force = _contact_force(obj, control, centre, rot.as_quat())
    assert np.linalg.norm(force) > 0.5
    assert _angle(force, n_finger) < 2.0


def _edge_across_the_tip(edge, outward, depth, offset=0.0):
    """(centre, quaternion) of a 4 cm box whose convex edge runs along unit ``edge`` with its faces' outward
    normals bracketing unit ``outward`` (normal to ``edge``; the bisector of the two faces), placed so that the
    edge passes ``depth`` [m] beyond the left fingertip's edge along ``outward`` at v = ``offset`` [m]."""
    half = 0.02
    local = np.stack([np.array([-1.0, 1.0, 0.0]) / np.sqrt(2.0), [0.0, 0.0, 1.0]], 1)
    world = np.stack([outward, edge], 1)
    local = np.concatenate([local, np.cross(local[:, 0], local[:, 1])[:, None]], 1)
    world = np.concatenate([world, np.cross(world[:, 0], world[:, 1])[:, None]], 1)
    rot = world @ local.T
    tip_edge = np.array([-OPEN_GAP / 2, offset, HAND_Z - FINGER_DROP - 0.03])
    crest = tip_edge + depth * outward
    return crest - rot @ np.array([-half, half, 0.0]), Rotation.from_matrix(rot).as_quat()


def test_edges_that_cross_are_pushed_along_their_common_normal():
    """Tolerance 2 degrees (rigid engines' edge-edge contact): a box's edge crossing the fingertip's edge at 45
    degrees to both of the fingertip's faces is pushed along the two edges' cross product, not along either
    face's normal; and the force does not depend on where between two finger samples the crossing lies (2%)."""
    edge = np.array([0.5, 1.0, 0.5]) / np.linalg.norm([0.5, 1.0, 0.5])
    common = np.cross([0.0, 1.0, 0.0], edge)
    common /= np.linalg.norm(common)  # (1, 0, -1) / sqrt 2: out of the finger and down
    obj = _box((0.04, 0.04, 0.04))
    control = np.zeros((1, 2, 5, 5))
    forces = []
    for offset in (0.0, 0.0007, 0.0013, 0.0019):  # the finger samples lie every 4 mm from v = 0
        centre, quat = _edge_across_the_tip(edge, -common, 3e-4, offset)
        forces.append(_contact_force(obj, control, centre, quat, edge_crossings=1))
    for f in forces:
        assert np.linalg.norm(f) > 1.0
        assert _angle(f, common) < 2.0
    sizes = [np.linalg.norm(f) for f in forces]
    assert max(sizes) / min(sizes) < 1.02
    # Without the crossing (contact v3.5) the samples carry it: on a sample (22 degrees off the common normal
    # when written) it is pushed along the object's distance gradient there, between two samples not at all.
    on_sample = _contact_force(obj, control, *_edge_across_the_tip(edge, -common, 3e-4, 0.0), edge_crossings=0)
    between = _contact_force(obj, control, *_edge_across_the_tip(edge, -common, 3e-4, 0.0019), edge_crossings=0)
    assert _angle(on_sample, common) > 5.0
    assert np.linalg.norm(between) == 0.0


def test_nothing_passes_through_a_finger_at_any_depth():
    """A box deep inside the left finger's solid (behind its inner face) is still pushed out of it."""
    obj = _box((0.02, 0.02, 0.02))
    control = np.zeros((1, 2, 5, 5))
    # Its centre 8 mm behind the neutral inner face: v1's inner-face-only contact lost such points.
    force = _contact_force(obj, control, (-OPEN_GAP / 2 - 0.008, 0.0, HAND_Z - FINGER_DROP), [0, 0, 0, 1])
    assert np.linalg.norm(force) > 10.0


def test_fingertip_lowered_onto_a_box_top_stops_on_it():
    """A bar wider than the gap: the fingertips land on its top and the palm stops above its target."""
    bar = _box((0.14, 0.04, 0.03), "bar")
    preset = get_preset("design")
    scenario = make_scenario([bar], 1, preset.trial, 0.0, 0)
    scenario.position[0, 0] = (0.0, 0.0, 0.015)
    scenario.quat[0, 0] = (0.0, 0.0, 0.0, 1.0)
    res = run_trials(DesignSpace().neutral, [bar], 1, preset=preset, scenario=scenario)
    # The palm's target puts the tips 2 cm below the bar's top; it must stay above that by most of it.
    assert not res.grasp[0, 0]
    assert res.final_position[0, 0, 0, 2] < 0.03  # the bar was pushed down, not lifted
    assert res.max_penetration[0, 0] < 0.01


def test_fingertip_landing_on_a_box_edge_stops_on_it():
    """A box's edge 1 cm under the left fingertip's inner edge: the tip lands on the edge and stays on it,
    as in MuJoCo (which stops on it from 6 mm; 1.3 mm and 4 mm slide off in either engine or both).

    Past the edge's medial plane the nearest face of the finger is its inner face and the box's distance
    gradient turns sideways: a contact that took the nearest face each step let the hand's 500 N press
    the tip 15 mm in and slide it down past the box, which the fingers then grasped. Kept entry faces
    and the hardening spring hold it within 8 mm (measured 6.5: 3 mm into the box, 3.5 mm of the box into the
    floor under 500 N; MuJoCo's stiffer contact sinks under 1 mm; the target puts the tips 5 cm lower).
    """
    from wgripper.gripper.design import FINGER_HEIGHT

    overlap, top = 0.010, 0.10
    x_lo, x_hi = -OPEN_GAP / 2 - overlap, 0.02  # the right finger (inner face at +5 cm) is clear of it
    obj = _box((x_hi - x_lo, 0.03, top), "tall")
    preset = get_preset("design")
    scenario = make_scenario([obj], 1, preset.trial, 0.0, 0)
    scenario.position[0, 0] = ((x_lo + x_hi) / 2, 0.0, top / 2)
    scenario.quat[0, 0] = (0.0, 0.0, 0.0, 1.0)
    tip_below = FINGER_DROP + FINGER_HEIGHT / 2  # palm height minus fingertip height [m]
    assert scenario.grasp_z[0, 0] - tip_below < top - 0.01  # the target puts the tips 5 cm down its side
    res = run_trials(DesignSpace().neutral, [obj], 1, preset=preset, scenario=scenario, record_every=10)
    palm_z = res.info["trajectory"]["hand"][:, 0, 0, 0, 2]
    assert palm_z.min() - tip_below > top - 8e-3  # stopped on the edge
    assert not res.grasp[0, 0]
    assert res.max_penetration[0, 0] < 5e-3


def test_patch_lever_adds_the_rms_radius_of_the_patch():
    """torsion_length + scale x the rms radius about the patch centre: a uniform square of half-side a
    has rms radius a sqrt(2/3), wherever the square lies relative to the centre of mass."""
    import warp as wp

    from wgripper.kernels import finger_contact as fc

    @wp.kernel
    def lever(r: wp.array[wp.vec3], w: wp.array[float], out: wp.array[float]):
        s = float(0.0)
        moment = wp.vec4(0.0)
        for i in range(r.shape[0]):
            s += w[i]
            moment += fc.patch_moment(w[i], r[i])
        out[0] = fc.patch_lever(s, moment, 0.005, 1.0)

    a = 0.02
    u, v = np.meshgrid(np.linspace(-a, a, 201), np.linspace(-a, a, 201), indexing="ij")
    pts = np.stack([np.full(u.size, 0.03), u.ravel() + 0.01, v.ravel() - 0.02], -1).astype(np.float32)
    out = wp.zeros(1, dtype=float, device="cpu")
    wp.launch(lever, dim=1, inputs=[wp.array(pts, dtype=wp.vec3, device="cpu"),
                                    wp.full(len(pts), 0.5, dtype=float, device="cpu"), out], device="cpu")
    assert out.numpy()[0] == pytest.approx(0.005 + a * np.sqrt(2.0 / 3.0), rel=2e-2)


def test_friction_and_torsion_share_one_elliptic_limit():
    """Contact v3.3's limit, (|f_t| / mu f_n)^2 + (tau / mu lever f_n)^2 <= 1 (MuJoCo's elliptic cone): a
    sample that slides at many times its friction keeps only a small share of its torsion, one that only
    twists keeps its whole torsion limit, and one inside the limit keeps its springs' forces."""
    import warp as wp

    from wgripper.kernels import finger_contact as fc

    @wp.kernel
    def force(v: wp.array[wp.vec3], stick: wp.array[wp.vec3], twist: wp.array[float], lever: float,
              f_out: wp.array[wp.vec3], tau_out: wp.array[float]):
        i = wp.tid()
        f, tau, s_f, tw_f, imp = fc.pair_force(
            0.001, wp.vec3(1.0, 0.0, 0.0), v[i], wp.vec3(0.0), stick[i], twist[i], 1.0, 0.5, 4.0e4, 0.0, 8.0e3,
            0.0, lever, 0.0025, 25.0, 0.002, 40.0)
        f_out[i] = f
        tau_out[i] = tau[0]

    mu, f_n, lever, kt = 0.5, 40.0, 0.045, 8.0e3
    limit, tau_limit = mu * f_n, mu * lever * f_n
    at_limit = tau_limit / (kt * lever ** 2)  # the twist whose spring carries the torsion limit
    cases = [  # (stick along z [m], twist [rad])
        (-0.1, at_limit),                        # a friction load 40 x its limit, twisted to its limit
        (0.0, 3.0 * at_limit),                   # twisted past its limit, no friction load
        (-0.5 * limit / kt, 0.5 * at_limit),     # inside the limit
    ]
    dev = "cpu"
    n = len(cases)
    f_out, tau_out = wp.zeros(n, dtype=wp.vec3, device=dev), wp.zeros(n, dtype=float, device=dev)
    wp.launch(force, dim=n, inputs=[wp.zeros(n, dtype=wp.vec3, device=dev),
                                   wp.array([[0.0, 0.0, c[0]] for c in cases], dtype=wp.vec3, device=dev),
                                   wp.array([c[1] for c in cases], dtype=float, device=dev), lever, f_out, tau_out],
              device=dev)
    f, tau = f_out.numpy(), tau_out.numpy()
    assert f[:, 0] == pytest.approx(f_n, rel=1e-4)  # 1 mm deep at 4e4 N/m, at rest
    q = np.hypot(0.1 * kt / limit, 1.0)  # both scaled back along the ray onto the ellipse
    assert np.linalg.norm(f[0, 1:]) == pytest.approx(limit * 40.0 / q, rel=1e-3)
    assert abs(tau[0]) == pytest.approx(tau_limit / q, rel=1e-3)
    assert (np.linalg.norm(f[0, 1:]) / limit) ** 2 + (tau[0] / tau_limit) ** 2 == pytest.approx(1.0, rel=1e-3)
    assert abs(tau[1]) == pytest.approx(tau_limit, rel=1e-4) and np.linalg.norm(f[1, 1:]) < 1e-6
    assert abs(f[2, 2]) == pytest.approx(0.5 * limit, rel=1e-3)
    assert abs(tau[2]) == pytest.approx(0.5 * tau_limit, rel=1e-3)


def test_fingers_stop_where_their_inner_faces_meet():
    control = np.zeros((2, 2, 5, 5))
    control[1, :, 2, 2] = H_MAX  # both fingers bulge at the centre
    limit = slide_limit(control, 0.05)
    assert limit[0] == pytest.approx(0.05)
    v, w = np.meshgrid(np.linspace(-0.02, 0.02, 41), np.linspace(-0.03, 0.03, 61), indexing="ij")
    reach = (field(control[1, 0], v, w)[0] + field(control[1, 1], v, w)[0]).max()
    assert limit[1] == pytest.approx((OPEN_GAP - reach) / 2, abs=2e-4)
    # With no object, closing stops there.
    preset = get_preset("design")
    obj = _box((0.02, 0.02, 0.02))
    scenario = make_scenario([obj], 1, preset.trial, 0.0, 0)
    scenario.position[0, 0] = (0.5, 0.5, 0.01)  # far away
    sim = TrialSimulator(1, preset.sim, "cpu")
    sim.load(np.zeros(1, int), np.zeros(1, int), np.zeros(1, int), [obj], control[1:], scenario, preset.trial)
    out = sim.advance(int(round(1.0 / preset.sim.dt)))
    assert sim.buffers[out].slide.numpy()[0] == pytest.approx(limit[1], abs=1e-6)


@pytest.mark.parametrize("edge_crossings, warped", [(0, False), (1, False), (0, True)])
def test_fast_and_taped_contact_kernels_agree(bench, edge_crossings, warped):
    """One step from the same mid-grasp state through both kernel variants: the same forces (also for fingers of
    the warped space, whose object samples are taken back through the warp)."""
    preset = get_preset("design", edge_crossings=edge_crossings)
    space = DesignSpace(warped=warped)
    rng = np.random.default_rng(3)
    designs = np.clip(space.neutral + rng.normal(0, 0.15 if warped else 0.08, (2, space.size)), 0, 1)
    objs = bench.objects
    layout = WorldLayout(2, len(objs), 2)
    scenario = make_scenario(objs, 2, preset.trial, 0.5, 1)
    d, o, t = layout.decode()
    W = layout.world_count
    sim = TrialSimulator(W, preset.sim, "cpu")
    sim.load(d, o, t, objs, space.to_control(designs), scenario, preset.trial,
             space.to_warp(designs) if warped else None)
    a = sim.advance(int(round(1.5 / preset.sim.dt)))
    results = []
    for differentiable in (False, True):
        out = StepBuffers.zeros(W, sim.point_capacity, sim.finger_sample_count, sim.device)
        sums = ContactSums.zeros(W, sim.device)
        state = sim.model.state()
        sim.step(sim.states[a], state, sim.buffers[a], out, sums, differentiable=differentiable)
        results.append((sums.wrench.numpy(), sums.finger_force.numpy(), sums.implicit_mat.numpy(),
                        sums.normal.numpy(), sums.normal_row.numpy(), state.body_q.numpy(), out.slide.numpy(),
                        out.cone.numpy()))
    in_contact = np.abs(results[0][0]).sum() > 0
    assert in_contact
    for fast, taped in zip(*results):
        np.testing.assert_allclose(fast, taped, rtol=1e-4, atol=1e-5)


def test_friction_is_bounded_by_the_normal_force_the_step_resolved():
    """A slab held by two ridged pads through a hard shake (d = 2 m/s): the friction on it never carries
    more than mu times the normal force the fingers press it with.

    The normal force is measured on the finger slide, independently of the contact kernels: with the
    drive saturated, 2 F_grip - N = m_slide dv/dt. The friction is the slab's contact force across the
    closing axis. A ridge touches the slab's flat side along a line, a few samples whose explicit spring
    force chatters from step to step; while friction was clamped at mu times that force (before
    ``StepBuffers.cone``) it carried up to 2.3 x mu N here (now 1.08), and designed fingers that crowned their pads
    held consoles through the shake that MuJoCo drops (docs/protocol.md, "Contact").
    """
    from wgripper.gripper.design import GRID_V
    from wgripper.sim.trials import TRIAL_DURATION

    slab = _box((0.05, 0.09, 0.045), "slab")
    preset = get_preset("design")
    space = DesignSpace()
    control = np.zeros((2, GRID_V, GRID_W))
    control[:, GRID_V // 2, :] = 0.008  # a ridge up the middle of each pad, 8 mm proud
    u = ((control - H_MIN) / (H_MAX - H_MIN)).reshape(-1)
    W = 4
    scenario = make_scenario([slab], W, preset.trial, 2.0, 0)
    for k in range(W):
        scenario.position[0, k] = (0.0, 0.004 * k, 0.0225)
        scenario.quat[0, k] = (0.0, 0.0, 0.0, 1.0)
    scenario.mass[0, :] = 0.12
    sim = TrialSimulator(W, preset.sim, "cpu")
    sim.load(np.zeros(W, int), np.zeros(W, int), np.arange(W), [slab], space.to_control(u[None]), scenario,
             preset.trial)
    dt = preset.sim.dt
    slide_mass = 2.0 * preset.trial.finger_mass * preset.sim.finger_inertia_scale
    ratio = []
    for i in range(int(round(TRIAL_DURATION / dt))):
        sim._step(i % 2)
        if (i + 1) * dt >= 2.0:  # the shake
            friction = np.linalg.norm(sim.states[i % 2].body_f.numpy()[:, 1:3], axis=1)
            normal = 2.0 * preset.trial.grip_force - slide_mass * sim.sums.slide_dv.numpy() / dt
            ratio.append(friction / (preset.trial.mu * np.maximum(normal, 1e-9)))
    held = sim.shake.numpy().astype(bool)
    assert held.sum() >= 2  # the test needs slabs that stayed in the hand
    # One step late (the cone is the previous step's resolved force): a few percent over at most.
    assert np.max(np.array(ratio)[:, held]) < 1.15


def test_far_object_feels_nothing():
    obj = _box((0.03, 0.03, 0.03))
    force = _contact_force(obj, np.zeros((1, 2, 5, 5)), (0.4, 0.4, 0.5), [0, 0, 0, 1])
    np.testing.assert_array_equal(force, 0.0)
    assert H_MIN < 0 < H_MAX


def test_edge_crossing_depth_is_differentiable_in_the_finger_sample():
    """The crossing's depth through a taped launch of ``edge_crossing`` against central differences in the
    sample's position (the design gradient reaches the contact through the finger samples' positions)."""
    import warp as wp

    from wgripper.kernels import finger_contact as fc

    @wp.kernel
    def depth_of(q: wp.array[wp.vec3], t: wp.array3d[wp.vec3], m1: wp.array3d[wp.vec3], m2: wp.array3d[wp.vec3],
                 s_range: wp.array3d[wp.vec2], a: wp.array[wp.vec3], b: wp.array[wp.vec3], n1: wp.array[wp.vec3],
                 n2: wp.array[wp.vec3], out: wp.array[float]):
        d, n, p = fc.edge_crossing(wp.transform_identity(), q[0], 0, 0, 0, 0, t, m1, m2, s_range, a, b, n1, n2)
        out[0] = d

    edge = np.array([0.5, 1.0, 0.5]) / np.linalg.norm([0.5, 1.0, 0.5])
    outward = -np.cross([0.0, 1.0, 0.0], edge)
    outward /= np.linalg.norm(outward)
    side = np.cross(edge, outward)  # the two faces' normals: the outward bisector turned 45 degrees either way
    n1, n2 = (outward + side) / np.sqrt(2.0), (outward - side) / np.sqrt(2.0)
    crest = np.array([0.0, 0.0005, 0.0]) + 3e-4 * outward
    finger = [wp.array(np.array(x, np.float32).reshape(1, 1, 1, -1), dtype=dtype) for x, dtype in (
        ([0.0, 1.0, 0.0], wp.vec3), ([1.0, 0.0, 0.0], wp.vec3), ([0.0, 0.0, -1.0], wp.vec3), ([-0.002, 0.002], wp.vec2))]
    arrays = finger + [wp.array([x.astype(np.float32)], dtype=wp.vec3)
                       for x in (crest - 0.02 * edge, crest + 0.02 * edge, n1, n2)]

    def depth(q, grad=False):
        qa = wp.array([q.astype(np.float32)], dtype=wp.vec3, requires_grad=grad)
        out = wp.zeros(1, dtype=float, requires_grad=grad)
        tape = wp.Tape()
        with tape:
            wp.launch(depth_of, dim=1, inputs=[qa, *arrays], outputs=[out])
        if not grad:
            return float(out.numpy()[0])
        tape.backward(grads={out: wp.array([1.0], dtype=float)})
        return float(out.numpy()[0]), qa.grad.numpy()[0]

    q0 = np.zeros(3)
    value, grad = depth(q0, grad=True)
    assert value == pytest.approx(3e-4, rel=1e-3)
    h = 2e-5
    fd = np.array([(depth(q0 + h * e) - depth(q0 - h * e)) / (2 * h) for e in np.eye(3)])
    np.testing.assert_allclose(grad, fd, atol=2e-3)
    # Moving the finger edge along the common normal changes the depth one for one; along the edge, not at all.
    np.testing.assert_allclose(grad, -outward, atol=2e-3)
