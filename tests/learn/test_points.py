"""FingerPoints follows Warp's torch-interop pattern: the input is saved for backward, on every device."""

import numpy as np
import pytest
import torch

from wgripper.gripper.design import DesignSpace
from wgripper.learn.points import FingerPoints, finger_cloud, pad_samples


def test_gradient_on_each_device_matches_the_cpu_and_an_inplace_change_is_caught(torch_device):
    space = DesignSpace()
    u0 = np.random.default_rng(0).uniform(0.1, 0.9, (2, space.size))
    pad = torch.tensor(pad_samples(3, 4))
    grads = []
    for dev in dict.fromkeys(("cpu", torch_device)):
        u = torch.tensor(u0, device=dev, requires_grad=True)
        pts = finger_cloud(u, space, pad.to(dev))
        (pts * torch.linspace(-1, 1, pts.numel(), device=dev).reshape(pts.shape)).sum().backward()
        grads.append(u.grad.cpu().numpy())
    np.testing.assert_allclose(grads[-1], grads[0], rtol=1e-5, atol=1e-7)
    control = space.to_control(torch.tensor(u0[:1], device=torch_device)).float().requires_grad_()
    leaf = control * 1.0
    pts = FingerPoints.apply(leaf, pad.to(torch_device))
    leaf.add_(0.001)  # changes the saved input: backward must refuse rather than use stale heights
    with pytest.raises(RuntimeError, match="modified by an inplace operation"):
        pts.sum().backward()
