import numpy as np
import torch

from wgripper.gripper.design import OPEN_GAP, DesignSpace, field
from wgripper.learn.points import finger_cloud, pad_samples


def test_points_match_field_and_gradient_matches_finite_difference():
    space = DesignSpace()
    rng = np.random.default_rng(0)
    u0 = rng.uniform(0.1, 0.9, (2, space.size))
    pad = torch.tensor(pad_samples(4, 5))
    u = torch.tensor(u0, requires_grad=True)
    pts = finger_cloud(u, space, pad)
    assert pts.shape == (2, 40, 3)
    ctrl = space.to_control(u0)
    h, _, _ = field(ctrl[1, 0], pad[:, 0].numpy().astype(np.float64), pad[:, 1].numpy().astype(np.float64))
    np.testing.assert_allclose(pts[1, :20, 0].detach().numpy(), -(OPEN_GAP / 2 - h), atol=1e-6)
    weights = torch.tensor(rng.standard_normal(pts.shape), dtype=torch.float32)
    loss = (pts * weights).sum()
    loss.backward()
    g = u.grad.numpy()
    eps = 1e-3
    for (d, k) in [(0, 3), (1, 30), (0, 49), (1, 12)]:
        up, um = u0.copy(), u0.copy()
        up[d, k] += eps
        um[d, k] -= eps
        fp = (finger_cloud(torch.tensor(up), space, pad) * weights).sum().item()
        fm = (finger_cloud(torch.tensor(um), space, pad) * weights).sum().item()
        fd = (fp - fm) / (2 * eps)
        assert abs(g[d, k] - fd) <= 2e-3 * max(1.0, abs(fd)), (d, k, g[d, k], fd)
