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


def test_warped_finger_clouds_are_the_relief_clouds_through_the_warp():
    from wgripper.gripper.design import OPEN_GAP, DesignSpace, deform, field

    space = DesignSpace(warped=True)
    u = np.random.default_rng(2).uniform(size=(2, space.size))
    pad = torch.tensor(pad_samples())
    ut = torch.tensor(u, dtype=torch.float32, requires_grad=True)
    pts = finger_cloud(ut, space, pad)
    control, warp = space.to_control(u), space.to_warp(u)
    v, w = pad[:, 0].numpy().astype(float), pad[:, 1].numpy().astype(float)
    S = len(v)
    for d in range(2):
        for f, sign in ((0, -1.0), (1, 1.0)):
            a, v2, w2 = deform(warp[d, f], field(control[d, f], v, w)[0], v, w)
            want = np.stack([sign * (OPEN_GAP / 2 - a), v2, w2], 1)
            np.testing.assert_allclose(pts[d, f * S:(f + 1) * S].detach().numpy(), want, atol=2e-6)
    pts[:, :, 1].sum().backward()  # the width of the pads depends on the side offsets
    assert ut.grad[:, 50:56].abs().sum() > 0
