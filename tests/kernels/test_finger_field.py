import numpy as np
import warp as wp

from wgripper.gripper.design import FINGER_HEIGHT, FINGER_WIDTH, H_MAX, H_MIN, DesignSpace, field
from wgripper.kernels import finger_field as ff


def _random_control(rng, designs=3):
    return rng.uniform(H_MIN, H_MAX, (designs, 2, 5, 5)).astype(np.float32)


def test_warp_field_matches_numpy(rng):
    ctrl = _random_control(rng)
    n = 200
    d = rng.integers(0, 3, n)
    f = rng.integers(0, 2, n)
    vw = np.stack([rng.uniform(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, n), rng.uniform(-FINGER_HEIGHT / 2, FINGER_HEIGHT / 2, n)], 1)
    out = wp.zeros(n, dtype=wp.vec3, device="cpu")
    wp.launch(ff.eval_finger_field, dim=n, inputs=[wp.array(ctrl, dtype=float), wp.array(d, dtype=int),
              wp.array(f, dtype=int), wp.array(vw, dtype=wp.vec2)], outputs=[out], device="cpu")
    got = out.numpy()
    for k in range(n):
        h, hv, hw = field(ctrl[d[k], f[k]].astype(np.float64), vw[k, 0], vw[k, 1])
        np.testing.assert_allclose(got[k], [h, hv, hw], rtol=1e-4, atol=1e-6)


def test_neutral_field_is_flat():
    ctrl = DesignSpace().to_control(DesignSpace().neutral)
    v, w = np.meshgrid(np.linspace(-0.02, 0.02, 7), np.linspace(-0.03, 0.03, 9))
    h, hv, hw = field(ctrl[0], v, w)
    assert np.abs(h).max() < 1e-12 and np.abs(hv).max() < 1e-9 and np.abs(hw).max() < 1e-9


def test_field_stays_within_control_bounds(rng):
    ctrl = rng.uniform(H_MIN, H_MAX, (5, 5))
    v, w = np.meshgrid(np.linspace(-0.02, 0.02, 41), np.linspace(-0.03, 0.03, 61))
    h, _, _ = field(ctrl, v, w)
    assert h.min() >= ctrl.min() - 1e-12 and h.max() <= ctrl.max() + 1e-12


def test_table_lookup_matches_direct_field(rng):
    ctrl = _random_control(rng, 2)
    table = wp.zeros((2, 2, ff.TABLE_NV, ff.TABLE_NW), dtype=wp.vec3, device="cpu")
    ff.launch_tabulate(wp.array(ctrl, dtype=float, device="cpu"), table)
    t = table.numpy()
    # Nodes hold the exact field.
    i, j = 7, 33
    v = -FINGER_WIDTH / 2 + i * FINGER_WIDTH / (ff.TABLE_NV - 1)
    w = -FINGER_HEIGHT / 2 + j * FINGER_HEIGHT / (ff.TABLE_NW - 1)
    np.testing.assert_allclose(t[1, 0, i, j], field(ctrl[1, 0].astype(np.float64), v, w), rtol=1e-4, atol=1e-6)
    # Between nodes, bilinear interpolation of a smooth patch is within 0.05 mm.
    v, w = np.meshgrid(np.linspace(-0.0199, 0.0199, 13), np.linspace(-0.0299, 0.0299, 17))
    h_exact, _, _ = field(ctrl[0, 1].astype(np.float64), v, w)
    fv = (v + FINGER_WIDTH / 2) / (FINGER_WIDTH / (ff.TABLE_NV - 1))
    fw = (w + FINGER_HEIGHT / 2) / (FINGER_HEIGHT / (ff.TABLE_NW - 1))
    i0, j0 = np.floor(fv).astype(int), np.floor(fw).astype(int)
    a, b = fv - i0, fw - j0
    H = t[0, 1, :, :, 0]
    h_interp = (H[i0, j0] * (1 - a) + H[i0 + 1, j0] * a) * (1 - b) + (H[i0, j0 + 1] * (1 - a) + H[i0 + 1, j0 + 1] * a) * b
    assert np.abs(h_interp - h_exact).max() < 5e-5


def test_tabulate_gradient_matches_finite_difference(rng):
    ctrl = _random_control(rng, 1)
    c = wp.array(ctrl, dtype=float, device="cpu", requires_grad=True)
    table = wp.zeros((1, 2, ff.TABLE_NV, ff.TABLE_NW), dtype=wp.vec3, device="cpu", requires_grad=True)
    tape = wp.Tape()
    with tape:
        ff.launch_tabulate(c, table)
    seed = np.zeros(table.shape + (3,), np.float32)
    seed[0, 1, 10, 20, 0] = 1.0  # d h(node) / d control
    tape.backward(grads={table: wp.array(seed, dtype=wp.vec3, device="cpu")})
    g = c.grad.numpy()[0, 1]
    v = -0.02 + 10 * 0.001
    w = -0.03 + 20 * 0.001
    eps = 1e-4
    for (i, j) in [(0, 0), (2, 3), (4, 4), (1, 2)]:
        cp = ctrl[0, 1].astype(np.float64).copy()
        cm = cp.copy()
        cp[i, j] += eps
        cm[i, j] -= eps
        fd = (field(cp, v, w)[0] - field(cm, v, w)[0]) / (2 * eps)
        assert abs(g[i, j] - fd) < 1e-4, (i, j, g[i, j], fd)
