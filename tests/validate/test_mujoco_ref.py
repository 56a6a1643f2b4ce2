"""The MuJoCo reference engine: finger pieces, schedule, grasps, solid fingers, the cross-check report."""

import dataclasses

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from scipy.spatial import ConvexHull  # noqa: E402

from wgripper.config import get_preset  # noqa: E402
from wgripper.gripper.design import (  # noqa: E402
    FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, H_MAX, OPEN_GAP, DesignSpace, field,
)
from wgripper.sim.scenario import make_scenario  # noqa: E402
from wgripper.validate import mujoco_ref as mr  # noqa: E402

SPACE = DesignSpace()


def _union_inner_x(pieces, v, w, inward):
    """Innermost x of the union of convex pieces on the lines (v, w), in the canonical (finger 0) frame."""
    best = np.full(v.shape, -np.inf)
    for p in pieces:
        q = p * np.array([inward, 1.0, 1.0])
        inside = (v >= q[:, 1].min() - 1e-12) & (v <= q[:, 1].max() + 1e-12)
        inside &= (w >= q[:, 2].min() - 1e-12) & (w <= q[:, 2].max() + 1e-12)
        if inside.any():
            eq = ConvexHull(q).equations
            eq = eq[eq[:, 0] > 1e-9]
            x = -(eq[:, 3][:, None] + eq[:, 1][:, None] * v[inside][None] + eq[:, 2][:, None] * w[inside][None])
            best[inside] = np.maximum(best[inside], np.min(x / eq[:, 0][:, None], axis=0))
    return best


@pytest.mark.parametrize("seed", [0, 1])
def test_random_design_pieces_match_field(seed):
    control = SPACE.to_control(np.random.default_rng(seed).uniform(0.0, 1.0, SPACE.size))
    rng = np.random.default_rng(100 + seed)
    v = rng.uniform(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, 3000)
    w = rng.uniform(-FINGER_HEIGHT / 2, FINGER_HEIGHT / 2, 3000)
    for finger, inward in ((0, 1.0), (1, -1.0)):
        fp = mr.finger_pieces(control[finger], finger)
        assert fp.box is None and fp.count > 1
        assert fp.max_deviation <= mr.FIELD_TOLERANCE
        # The cells tile the pad.
        area = ((fp.cells[:, 1] - fp.cells[:, 0]) * (fp.cells[:, 3] - fp.cells[:, 2])).sum()
        assert area == pytest.approx(FINGER_WIDTH * FINGER_HEIGHT, rel=1e-9)
        # Independently of the builder's own check: the union's inner surface at random points.
        x = _union_inner_x(fp.pieces, v, w, inward)
        h = field(control[finger], v, w)[0]
        assert np.abs(x - (FINGER_THICKNESS / 2 + h)).max() <= mr.FIELD_TOLERANCE + 1e-9
        # The back face stays flat at the neutral back.
        back = min(float((p[:, 0] * inward).min()) for p in fp.pieces)
        assert back == pytest.approx(-FINGER_THICKNESS / 2)


def test_flat_fingers_are_single_boxes():
    control = SPACE.to_control(SPACE.neutral)
    for finger in (0, 1):
        fp = mr.finger_pieces(control[finger], finger)
        assert fp.count == 1 and fp.box == (0.0, FINGER_THICKNESS / 2)
        assert fp.max_deviation == 0.0


def test_schedule_matches_wgripper_kernel():
    import warp as wp

    from wgripper.kernels import hand_schedule as hs

    @wp.kernel
    def eval_hand(times: wp.array[float], hover: float, grasp: float, lift: float, amp: float, d: float,
                  pos_out: wp.array[wp.vec3], vel_out: wp.array[wp.vec3]):
        i = wp.tid()
        p, v = hs.hand_state(times[i], hover, grasp, lift, amp, d)
        pos_out[i] = p
        vel_out[i] = v

    trial = get_preset("design").trial
    t = np.arange(1500) * 0.002 + 0.0011  # off the phase boundaries, where float32 and float64 may disagree
    hover, grasp, d = 0.17, 0.08, 0.75
    pos = wp.zeros(len(t), dtype=wp.vec3, device="cpu")
    vel = wp.zeros(len(t), dtype=wp.vec3, device="cpu")
    wp.launch(eval_hand, dim=len(t), inputs=[wp.array(t.astype(np.float32), dtype=float, device="cpu"), hover, grasp,
              trial.lift_height, trial.shake_amplitude, d], outputs=[pos, vel], device="cpu")
    p, v, slide = mr.schedule_targets(t, hover, grasp, d, trial)
    np.testing.assert_allclose(p, pos.numpy(), atol=2e-5)
    np.testing.assert_allclose(v, vel.numpy(), atol=2e-4)
    assert slide[t < 0.7].max() == 0.0 and slide[t > 0.7 + trial.close_time].min() == trial.max_slide


@pytest.fixture(scope="module")
def cube(bench):
    return [bench.objects[0]]


def test_flat_fingers_hold_a_cube_at_the_design_preset(cube):
    preset = get_preset("design")
    sc = make_scenario(cube, 3, preset.trial, 0.0, seed=0)
    res = mr.run_mujoco_trials(cube, sc, SPACE.to_control(SPACE.neutral), preset)
    assert res.grasp.shape == (1, 3)
    assert res.grasp.all() and res.shake.all(), (res.grasp, res.shake)
    assert not res.unstable.any()
    lift = res.final_position[..., 2] - res.rest_z
    np.testing.assert_allclose(lift, preset.trial.lift_height, atol=5e-3)
    # PROTOCOL v2 "Contact": at most 1 mm deep during the hold.
    assert res.hold_penetration.max() <= 1e-3
    assert res.geometries[0].representation == "hull"


def test_recorded_trajectory_and_grasp_contacts(cube):
    """record_every: the trajectory ends where the trial does, and the contacts of a cube held between flat
    fingers are counted per finger: MuJoCo's multi-contact gives an edge of the overlap, 2 points about the
    pad's 4 cm apart up the pad (z) and none across it (y)."""
    preset = get_preset("design")
    sc = make_scenario(cube, 2, preset.trial, 0.0, seed=0)
    plain = mr.run_mujoco_trials(cube, sc, SPACE.to_control(SPACE.neutral), preset)
    res = mr.run_mujoco_trials(cube, sc, SPACE.to_control(SPACE.neutral), preset, record_every=10)
    np.testing.assert_array_equal(res.grasp, plain.grasp)
    tr = res.info["trajectory"]
    assert tr["body_q"].shape == (len(tr["time"]), 1, 2, 7) and tr["hand"].shape == (len(tr["time"]), 1, 2, 3)
    np.testing.assert_allclose(tr["body_q"][-1, ..., :3], res.final_position, atol=1e-9)
    np.testing.assert_allclose(tr["hand"][-1], res.final_palm, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(tr["body_q"][..., 3:], axis=-1), 1.0, atol=1e-6)
    con = res.info["grasp_contacts"]
    assert (con["count"] >= 2).all(), con["count"]
    assert ((con["extent"][..., 1] > 0.03) & (con["extent"][..., 1] < 0.06)).all(), con["extent"]
    with pytest.raises(ValueError, match="record_every"):
        mr.run_mujoco_trials(cube, sc, SPACE.to_control(SPACE.neutral), preset, record_every=-1)


def _facing_bumps():
    control = np.zeros((2, 5, 5))
    control[:, 1:4, 1:4] = H_MAX
    return control


def _offset_bumps():
    # Finger 0 protrudes at v < 0 and finger 1 at v > 0 (v = world y for both): the bumps pass each other,
    # so the fingers close further than if either finger's v were mirrored.
    control = np.zeros((2, 5, 5))
    control[0, :2] = H_MAX
    control[1, 3:] = H_MAX
    return control


@pytest.mark.parametrize("make_control", [_facing_bumps, _offset_bumps])
def test_protruding_fingers_meet_each_other(cube, make_control):
    # Protrusions on both pads and no object between them (placed 30 cm aside): closing stops where they meet.
    control = make_control()
    preset = get_preset("design")
    sc = make_scenario(cube, 1, preset.trial, 0.0, seed=0)
    sc = dataclasses.replace(sc, position=sc.position + np.array([0.3, 0.0, 0.0]))
    res = mr.run_mujoco_trials(cube, sc, control, preset)
    assert all(f.box is None for f in res.fingers)
    v, w = np.meshgrid(np.linspace(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, 81),
                       np.linspace(-FINGER_HEIGHT / 2, FINGER_HEIGHT / 2, 121), indexing="ij")
    reach = (field(control[0], v, w)[0] + field(control[1], v, w)[0]).max()
    expected = (OPEN_GAP - reach) / 2
    assert expected < preset.trial.max_slide - 0.01
    assert res.final_slide[0, 0] == pytest.approx(expected, abs=1.5e-3)
    # The object, far aside, was left alone.
    assert not res.grasp.any()


def test_fingers_close_symmetrically_under_load(cube):
    """docs/protocol.md: the fingers are coupled to close symmetrically. A cube held while pushed 5 N
    sideways (along the closing axis): the fingers' travels stay within 0.3 mm of each other (MuJoCo's
    default equality softness let them differ by millimetres)."""
    preset = get_preset("design")
    sc = make_scenario(cube, 1, preset.trial, 0.0, seed=0)
    control = SPACE.to_control(SPACE.neutral)
    fingers = (mr.finger_pieces(control[0], 0, 5e-4), mr.finger_pieces(control[1], 1, 5e-4))
    model = mujoco.MjModel.from_xml_string(
        mr.build_mjcf(cube, [mr.object_geometry(cube[0])], sc, [(0, 0)], fingers, preset.trial))
    data = mujoco.MjData(model)
    times = (np.arange(int(round(1.1 / mr.DT))) + 1) * mr.DT
    pos, vel, slide = mr.schedule_targets(times, sc.hover_z[0, 0], sc.grasp_z[0, 0], 0.0, preset.trial)
    hand = model.joint("hx0").qposadr[0]
    data.qpos[hand:hand + 3] = (0.0, 0.0, sc.hover_z[0, 0])
    mujoco.mj_forward(model, data)
    s0, s1 = model.joint("slide0_0").qposadr[0], model.joint("slide1_0").qposadr[0]
    body = model.body("obj0").id
    for i in range(len(times)):
        data.xfrc_applied[body, 0] = 5.0 if times[i] > 0.9 else 0.0
        data.ctrl[:6] = np.concatenate([pos[i], vel[i]])
        data.ctrl[6:8] = slide[i]
        mujoco.mj_step(model, data)
    assert data.qpos[s0] > 0.01  # closed onto the cube
    assert abs(data.qpos[s0] - data.qpos[s1]) < 3e-4, (data.qpos[s0], data.qpos[s1])


def test_nudge_moves_every_pose_by_the_distance(cube):
    from scipy.spatial.transform import Rotation

    sc = make_scenario(cube, 4, get_preset("design").trial, 0.0, seed=0)
    nd = mr.nudge_scenario(sc, 1e-4, 0.1, seed=3)
    np.testing.assert_allclose(np.linalg.norm(nd.position - sc.position, axis=-1), 1e-4)
    rel = Rotation.from_quat(nd.quat.reshape(-1, 4)) * Rotation.from_quat(sc.quat.reshape(-1, 4)).inv()
    np.testing.assert_allclose(np.rad2deg(rel.magnitude()), 0.1, atol=1e-6)
    assert np.array_equal(nd.mass, sc.mass)
    again = mr.nudge_scenario(sc, 1e-4, 0.1, seed=3)
    assert np.array_equal(again.position, nd.position)


def test_non_convex_object_is_decomposed(tmp_path, monkeypatch):
    pytest.importorskip("coacd")
    import trimesh

    from wgripper.objects.mesh import prepare

    monkeypatch.setenv("WGRIPPER_CACHE", str(tmp_path))
    a = trimesh.creation.box((0.06, 0.02, 0.02))
    b = trimesh.creation.box((0.02, 0.02, 0.06))
    b.apply_translation((0.02, 0.0, 0.02))
    obj = prepare(trimesh.boolean.union([a, b], engine="manifold"), "L", 0, normalise=False, pose_mode="as_given")
    geom = mr.object_geometry(obj, cache=False)
    assert geom.representation == "coacd" and len(geom.parts) >= 2
    assert geom.hull_excess > mr.CONVEX_TOLERANCE
    # How far the parts fill the L's notch, measured and reported: the hull bridges the 40 x 40 mm notch of the
    # 20 mm thick L, and buries its floor up to 10 mm deep (the hull's side faces, 10 mm away, are nearest);
    # the decomposition follows the L.
    hull = mr.object_geometry(obj, convex_tolerance=10.0, cache=False)
    assert hull.representation == "hull" and 0.008 < hull.fill[1] <= 0.0101 and hull.fill[0] <= hull.fill[1]
    assert geom.fill[1] < 0.001
    assert geom.summary()["fill_mm"]["max"] == round(geom.fill[1] * 1e3, 2)
    mr.object_geometry(obj)
    assert len(list((tmp_path / "coacd").glob("*.npz"))) == 1
    # wgripper's copy of it on MuJoCo's geometry: a closed union of the parts, close to the L, same frame
    same = mr.as_simulated(obj, geom)
    union = trimesh.Trimesh(same.vertices, same.faces, process=False)
    lshape = trimesh.Trimesh(obj.vertices, obj.faces, process=False)
    assert union.is_volume and abs(union.volume / lshape.volume - 1.0) < 0.05
    assert same.mass == obj.mass and np.array_equal(same.inertia_per_mass, obj.inertia_per_mass)
    assert np.abs(trimesh.proximity.signed_distance(lshape, same.points)).max() < 2e-3


def test_bad_inputs_name_themselves(cube):
    sc = make_scenario(cube, 1, get_preset("design").trial, 0.0, seed=0)
    with pytest.raises(ValueError, match="control"):
        mr.run_mujoco_trials(cube, sc, SPACE.neutral, "design")
    with pytest.raises(ValueError, match="metres"):
        mr.run_mujoco_trials(cube, sc, np.ones((2, 5, 5)), "design")
    with pytest.raises(ValueError, match="scenario.position"):
        mr.run_mujoco_trials(cube * 2, sc, SPACE.to_control(SPACE.neutral), "design")
    with pytest.raises(ValueError, match="impratio"):
        mr.run_mujoco_trials(cube, sc, SPACE.to_control(SPACE.neutral), "design", impratio=0.5)
    with pytest.raises(ValueError, match="noslip_iterations"):
        mr.run_mujoco_trials(cube, sc, SPACE.to_control(SPACE.neutral), "design", noslip_iterations=2.5)


def test_solver_variants_parse_and_bad_ones_name_themselves():
    assert mr.parse_solver_variants("dt=1e-4;impratio=100,noslip_iterations=10;") == [
        {"dt": 1e-4}, {"impratio": 100.0, "noslip_iterations": 10}]
    with pytest.raises(ValueError, match="KEY one of"):
        mr.parse_solver_variants("solref=0.01")
    with pytest.raises(ValueError, match="noslip_iterations must be an integer"):
        mr.parse_solver_variants("noslip_iterations=ten")


def test_a_trial_replays_under_a_solver_variant(cube):
    # A cube lifted without a shake is held at the reference's settings and with a stiffer friction and
    # MuJoCo's noslip post-solve (scripts/reference_settings.py's path), and the run says which it used.
    sc = make_scenario(cube, 1, get_preset("design").trial, 0.0, seed=0)
    control = SPACE.to_control(SPACE.neutral)
    (variant,) = mr.parse_solver_variants("impratio=100,noslip_iterations=5")
    ref = mr.run_mujoco_trials(cube, sc, control, "design")
    var = mr.run_mujoco_trials(cube, sc, control, "design", **variant)
    assert ref.grasp.all() and var.grasp.all()
    assert "impratio=10 " in ref.info["solver"] and "noslip" not in ref.info["solver"]
    assert "impratio=100 " in var.info["solver"] and var.info["solver"].endswith("noslip=5")


def test_solver_settings_reach_the_model():
    # scripts/reference_settings.py replays trials under other solver settings: they must be the model's.
    for kw, (impratio, noslip) in (({}, (mr.IMPRATIO, 0)), ({"impratio": 100.0, "noslip_iterations": 20}, (100.0, 20))):
        m = mujoco.MjModel.from_xml_string(f"<mujoco>{mr.solver_xml(0.5, 0.005, 1e-4, **kw)}</mujoco>")
        assert (m.opt.timestep, m.opt.impratio, m.opt.noslip_iterations) == (1e-4, impratio, noslip)


def _sliding_box_lift(dt: float) -> float:
    """Mean height [mm] a flat 6 x 10 x 1 cm box sliding on the floor at 1.5 m/s spends above its resting
    height over 0.15 s, in a model with the reference's solver and contact settings at step ``dt``."""
    v = np.array([[x, y, z] for x in (-0.03, 0.03) for y in (-0.05, 0.05) for z in (-0.005, 0.005)])
    xml = f"""<mujoco>{mr.solver_xml(0.5, 0.005, dt)}
  <asset><mesh name="m" vertex="{mr._vec(v)}"/></asset>
  <worldbody><geom type="plane" size="0 0 1"/>
    <body pos="0 0 0.0049"><freejoint/><inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
      <geom type="mesh" mesh="m"/></body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    for _ in range(int(round(0.2 / dt))):
        mujoco.mj_step(m, d)
    rest = d.qpos[2]
    d.qvel[0] = 1.5
    lift = []
    for _ in range(int(round(0.15 / dt))):
        mujoco.mj_step(m, d)
        lift.append(d.qpos[2] - rest)
    assert d.qvel[0] < 1.2  # it slid on friction all the while
    return float(np.mean(lift)) * 1e3


def test_a_box_sliding_on_the_floor_stays_on_it_at_the_reference_step():
    # MuJoCo's convex contact lifts a sliding body off the surface it slides on, by an amount that
    # shrinks with the step (measured: 11.8 mm mean at 2 ms, 2.8 at 1 ms, 0.63 at 0.5, 0.27 at 0.25,
    # 0.08 at 0.1 ms; none at mu = 0). A grasped object sliding along the pads in the shake pushes the
    # F_grip-bounded fingers apart the same way, so the reference's step must keep it well under the
    # contact's own depth (about 0.4 mm at 15 N).
    assert _sliding_box_lift(mr.DT) < 0.35
    assert _sliding_box_lift(0.002) > 5.0  # the check can fail: at the old 2 ms step the box flies


def _union_distance(pieces, pts, inward):
    """For each point [k, 3] (canonical frame), min over pieces of the largest signed plane distance: 0 on the
    union's surface, < 0 inside, > 0 outside."""
    best = np.full(len(pts), np.inf)
    for p in pieces:
        eq = ConvexHull(p * np.array([inward, 1.0, 1.0])).equations
        best = np.minimum(best, (pts @ eq[:, :3].T + eq[:, 3]).max(1))
    return best


def test_warped_pieces_are_the_simulated_warped_finger():
    """The MuJoCo pieces of a warped design lie on its warped inner face, back and sides (``design.deform``, the
    map the simulation's samples go through) to the field tolerance, and keep the mount's top in place."""
    from wgripper.gripper.design import deform

    space = DesignSpace(warped=True)
    u = np.clip(space.neutral + np.random.default_rng(7).normal(0.0, 0.25, space.size), 0.0, 1.0)
    control, warp = space.to_control(u), space.to_warp(u)
    assert np.ptp(warp) > 0.005
    rng = np.random.default_rng(8)
    v = rng.uniform(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, 2000)
    w = rng.uniform(-FINGER_HEIGHT / 2, FINGER_HEIGHT / 2, 2000)
    lam = rng.uniform(0.0, 1.0, 2000)
    for finger, inward in ((0, 1.0), (1, -1.0)):
        fp = mr.finger_pieces(control[finger], finger, warp=warp[finger])
        assert fp.max_deviation <= mr.FIELD_TOLERANCE
        h = field(control[finger], v, w)[0]
        faces = {"inner": (h, v), "back": (np.full_like(v, -FINGER_THICKNESS), v),
                 "side": (-FINGER_THICKNESS + lam * (FINGER_THICKNESS + field(control[finger], np.sign(v) * FINGER_WIDTH / 2, w)[0]),
                          np.sign(v) * FINGER_WIDTH / 2)}
        for name, (a, vv) in faces.items():
            a2, v2, w2 = deform(warp[finger], a, vv, w)
            pts = np.stack([a2 + FINGER_THICKNESS / 2, v2, w2], 1)
            d = _union_distance(fp.pieces, pts, inward)
            assert np.abs(d).max() <= mr.FIELD_TOLERANCE + 1e-6, name
        # The warp leaves the finger's top (where the mount sits) in place.
        top = np.concatenate(fp.pieces)[:, 2].max()
        assert top == pytest.approx(FINGER_HEIGHT / 2)


def test_a_zero_warp_gives_the_relief_pieces():
    control = SPACE.to_control(np.random.default_rng(3).uniform(0.0, 1.0, SPACE.size))
    relief = mr.finger_pieces(control[0], 0)
    warped = mr.finger_pieces(control[0], 0, warp=np.zeros(8))
    assert warped.count == relief.count
    for a, b in zip(relief.pieces, warped.pieces):
        np.testing.assert_array_equal(a, b)
