"""The contact kernel against a NumPy reference, its gradient in the design, and world invariance."""

import numpy as np
import pytest
import warp as wp
from scipy.spatial.transform import Rotation

from wgripper.gripper.design import FINGER_DROP, FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, H_MAX, OPEN_GAP, field
from wgripper.kernels import finger_contact as fc
from wgripper.kernels import finger_field as ff

KE, KD, KT, KTD, DT, MU, LT = 4.0e3, 8.0, 4.0e3, 4.0, 1e-3, 0.6, 0.005


def _table_np(ctrl):
    nv, nw = ff.TABLE_NV, ff.TABLE_NW
    v = np.linspace(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, nv)
    w = np.linspace(-FINGER_HEIGHT / 2, FINGER_HEIGHT / 2, nw)
    V, W = np.meshgrid(v, w, indexing="ij")
    return np.stack([np.stack(field(ctrl[f].astype(np.float64), V, W), -1) for f in range(2)])


def _lookup(table, f, v, w):
    dv, dw = FINGER_WIDTH / (ff.TABLE_NV - 1), FINGER_HEIGHT / (ff.TABLE_NW - 1)
    fv = np.clip((v + FINGER_WIDTH / 2) / dv, 0, ff.TABLE_NV - 1)
    fw = np.clip((w + FINGER_HEIGHT / 2) / dw, 0, ff.TABLE_NW - 1)
    i, j = min(int(fv), ff.TABLE_NV - 2), min(int(fw), ff.TABLE_NW - 2)
    a, b = fv - i, fw - j
    T = table[f]
    return (T[i, j] * (1 - a) + T[i + 1, j] * a) * (1 - b) + (T[i, j + 1] * (1 - a) + T[i + 1, j + 1] * a) * b


def _penalty(depth, n, v_rel, stick, weight):
    v_n = v_rel @ n
    f_n = max(weight * (KE * depth - KD * v_n), 0.0)
    v_t = v_rel - n * v_n
    s = stick - n * (stick @ n) + v_t * DT
    f_t = -weight * KT * s - weight * KTD * v_t
    lim = MU * f_n
    if np.linalg.norm(f_t) > lim:
        f_t = f_t * lim / (np.linalg.norm(f_t) + 1e-12)
        s = -f_t / (weight * KT + 1e-12)
    return n * f_n + f_t, s


def _torsion(f_n, n, omega, twist, weight):
    w_n = omega @ n
    tw = twist + w_n * DT
    tau = -weight * KT * LT**2 * tw - weight * KTD * LT**2 * w_n
    lim = MU * LT * f_n
    if abs(tau) > lim:
        tau = np.sign(tau) * lim
        tw = -tau / (weight * KT * LT**2 + 1e-20)
    return n * tau, tw


def reference(points, weights, pos, quat, lin, ang, hand, hand_v, slide, slide_v, table, stick):
    R = Rotation.from_quat(quat).as_matrix()
    force_sum, torque_sum, slide_force = np.zeros(3), np.zeros(3), 0.0
    stick_new = np.zeros_like(stick)
    for i, (pl, wgt) in enumerate(zip(points, weights)):
        p = R @ pl + pos
        r = p - pos
        vp = lin + np.cross(ang, r)
        force, torque = np.zeros(3), np.zeros(3)
        if p[2] < 0:
            up = np.array([0, 0, 1.0])
            f, s = _penalty(-p[2], up, vp, stick[i, 2], wgt)
            tau, tw = _torsion(f @ up, up, ang, stick[i, 3, 2], wgt)
            force += f
            torque += tau
            stick_new[i, 2] = s
            stick_new[i, 3, 2] = tw
        for finger in range(2):
            sign = 1.0 if finger == 0 else -1.0
            v, w = p[1] - hand[1], p[2] - (hand[2] - FINGER_DROP)
            if abs(v) > FINGER_WIDTH / 2 or abs(w) > FINGER_HEIGHT / 2:
                continue
            face = hand[0] - sign * (OPEN_GAP / 2 - slide)
            ahead = sign * (p[0] - face)
            if ahead > H_MAX:
                continue
            h, hv, hw = _lookup(table, finger, v, w)
            pen = h - ahead
            if pen <= 0 or pen > FINGER_THICKNESS + h:
                continue
            n = np.array([sign, -hv, -hw])
            n /= np.linalg.norm(n)
            vs = hand_v + np.array([sign * slide_v, 0, 0])
            f, s = _penalty(pen * abs(n[0]), n, vp - vs, stick[i, finger], wgt)
            tau, tw = _torsion(f @ n, n, ang, stick[i, 3, finger], wgt)
            torque += tau
            stick_new[i, 3, finger] = tw
            force += f
            slide_force -= sign * f[0]
            stick_new[i, finger] = s
        force_sum += force
        torque_sum += np.cross(r, force) + torque
    return force_sum, torque_sum, slide_force, stick_new


def _scene(rng, world_count=1):
    """An object pressed against the left finger and the floor, tilted, moving."""
    n = 40
    pts = rng.uniform(-0.03, 0.03, (n, 3)).astype(np.float32)
    pts[:, 0] = rng.uniform(-0.048, 0.0, n)
    weights = rng.uniform(0.3, 1.0, n).astype(np.float32)
    ctrl = rng.uniform(-0.005, 0.01, (1, 2, 5, 5)).astype(np.float32)
    return dict(
        points=pts, weights=weights, ctrl=ctrl,
        pos=np.array([0.0, 0.002, 0.028]), quat=Rotation.from_euler("xyz", [0.1, -0.05, 0.3]).as_quat(),
        lin=np.array([0.01, -0.02, -0.03]), ang=np.array([0.5, -0.2, 0.1]),
        hand=np.array([0.0, 0.0, 0.065]), hand_v=np.array([0.0, 0.05, 0.0]), slide=0.004, slide_v=0.01,
        stick=(rng.standard_normal((n, 4, 3)) * 1e-4).astype(np.float32),
    )


def _launch(sc, world_count=1, ctrl=None, requires_grad=False):
    n = len(sc["points"])
    W = world_count
    dev = "cpu"
    ctrl = sc["ctrl"] if ctrl is None else ctrl
    c = wp.array(ctrl, dtype=float, device=dev, requires_grad=requires_grad)
    table = wp.zeros((1, 2, ff.TABLE_NV, ff.TABLE_NW), dtype=wp.vec3, device=dev, requires_grad=requires_grad)
    body_q = wp.array(np.tile(np.concatenate([sc["pos"], sc["quat"]]), (W, 1)), dtype=wp.transform, device=dev)
    body_qd = wp.array(np.tile(np.concatenate([sc["lin"], sc["ang"]]), (W, 1)), dtype=wp.spatial_vector, device=dev)
    rep = lambda x, dt: wp.array(np.tile(np.asarray(x), (W, 1)) if np.ndim(x) else np.full(W, x), dtype=dt, device=dev)  # noqa: E731
    stick_in = wp.array(np.tile(sc["stick"][None], (W, 1, 1, 1)), dtype=wp.vec3, device=dev)
    stick_out = wp.zeros((W, n, fc.STICK_SLOTS), dtype=wp.vec3, device=dev)
    body_f = wp.zeros(W, dtype=wp.spatial_vector, device=dev, requires_grad=requires_grad)
    slide_f = wp.zeros(W, dtype=float, device=dev, requires_grad=requires_grad)
    pen = wp.zeros(W, dtype=float, device=dev)
    tape = wp.Tape() if requires_grad else None
    def go():
        ff.launch_tabulate(c, table)
        wp.launch(fc.eval_finger_contact, dim=fc.contact_launch_dim(W, n), inputs=[
            body_q, body_qd, wp.zeros(W, dtype=int, device=dev), wp.zeros(W, dtype=int, device=dev),
            wp.full(W, MU, dtype=float, device=dev), wp.full(W, 1.0, dtype=float, device=dev),
            wp.array([0], dtype=int, device=dev),
            wp.array([n], dtype=int, device=dev), wp.array([0.1], dtype=float, device=dev),
            wp.array(sc["points"], dtype=wp.vec3, device=dev), wp.array(sc["weights"], dtype=float, device=dev),
            table, rep(sc["hand"], wp.vec3), rep(sc["hand_v"], wp.vec3), rep(sc["slide"], float),
            rep(sc["slide_v"], float), stick_in, KE, KD, KT, KTD, LT, DT,
        ], outputs=[stick_out, body_f, slide_f, pen], device=dev)
    if tape is not None:
        with tape:
            go()
    else:
        go()
    return dict(body_f=body_f, slide_f=slide_f, stick=stick_out, pen=pen, c=c, tape=tape)


def test_contact_matches_numpy_reference(rng):
    sc = _scene(rng)
    out = _launch(sc)
    table = _table_np(sc["ctrl"][0])
    f, t, sf, stick = reference(sc["points"].astype(np.float64), sc["weights"], sc["pos"], sc["quat"], sc["lin"],
                                sc["ang"], sc["hand"], sc["hand_v"], sc["slide"], sc["slide_v"], table,
                                sc["stick"].astype(np.float64))
    bf = out["body_f"].numpy()[0]
    assert np.linalg.norm(f) > 1.0, "the scene must be in contact for this test to mean anything"
    np.testing.assert_allclose(bf[:3], f, rtol=2e-3, atol=2e-3)
    np.testing.assert_allclose(bf[3:], t, rtol=2e-3, atol=1e-4)
    np.testing.assert_allclose(out["slide_f"].numpy()[0], sf, rtol=2e-3, atol=2e-3)
    np.testing.assert_allclose(out["stick"].numpy()[0], stick, atol=2e-6)


def test_identical_worlds_give_identical_contact(rng):
    sc = _scene(rng)
    out = _launch(sc, world_count=5)
    bf = out["body_f"].numpy()
    assert np.abs(bf[0]).sum() > 0
    for w in range(1, 5):
        np.testing.assert_array_equal(bf[w], bf[0])
        np.testing.assert_array_equal(out["stick"].numpy()[w], out["stick"].numpy()[0])


def test_no_contact_far_from_everything(rng):
    sc = _scene(rng)
    sc["pos"] = np.array([0.0, 0.3, 0.5])
    out = _launch(sc)
    assert np.all(out["body_f"].numpy() == 0) and np.all(out["stick"].numpy() == 0)


@pytest.mark.parametrize("component", [0, 1, 4])
def test_contact_gradient_in_design_matches_finite_difference(rng, component):
    """d body_f[component] / d control heights, through the field table and the contact kernel."""
    sc = _scene(rng)
    sc["lin"] = np.zeros(3)  # keep the damping terms smooth
    sc["stick"] = np.zeros_like(sc["stick"])
    out = _launch(sc, requires_grad=True)
    seed = np.zeros((1, 6), np.float32)
    seed[0, component] = 1.0
    out["tape"].backward(grads={out["body_f"]: wp.array(seed, dtype=wp.spatial_vector, device="cpu")})
    grad = out["c"].grad.numpy()[0, 0]  # left finger is the one in contact
    assert np.abs(grad).max() > 0
    eps = 2e-4  # float32 sums of tens of newtons: a smaller step drowns in rounding
    checked = 0
    for (i, j) in [(0, 2), (1, 1), (2, 2), (3, 1), (2, 0)]:
        cp, cm = sc["ctrl"].copy(), sc["ctrl"].copy()
        cp[0, 0, i, j] += eps
        cm[0, 0, i, j] -= eps
        fp = _launch(sc, ctrl=cp)["body_f"].numpy()[0, component]
        fm = _launch(sc, ctrl=cm)["body_f"].numpy()[0, component]
        fd = (fp - fm) / (2 * eps)
        scale = max(abs(fd), abs(grad[i, j]), 1.0)
        assert abs(grad[i, j] - fd) / scale < 0.05, (i, j, grad[i, j], fd)
        checked += 1
    assert checked == 5
