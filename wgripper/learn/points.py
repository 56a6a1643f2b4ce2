"""Point clouds for the learned model: finger surfaces (Warp, differentiable) and objects in trial pose.

Frame: the pinch frame, origin at the pinch centre at grasp time (midpoint between the neutral pads,
4 cm below the palm centre), axes as the gripper's (x closing, z up), fingers fully open.

Finger points come from ``kernels.finger_points`` through ``FingerPoints``, a torch.autograd.Function:
the control heights and the output points are shared between Warp and torch (``wp.from_torch`` /
``wp.to_torch``, no copies), the input is kept with ``ctx.save_for_backward``, backward launches the
kernel's adjoint, and on CUDA both run on torch's current stream (``wp.stream_from_torch``).
"""

from __future__ import annotations

import numpy as np
import torch
import warp as wp

from ..gripper.design import FINGER_DROP, FINGER_HEIGHT, FINGER_WIDTH, DesignSpace, deform
from ..objects.mesh import PreparedObject
from ..sim.scenario import Scenario

FLAG_LEFT, FLAG_RIGHT, FLAG_OBJECT = 0, 1, 2
"""Body flag of each point: which body it lies on."""


def pad_samples(nv: int = 8, nw: int = 12) -> np.ndarray:
    """A regular (v, w) grid over the pad [m], shape [nv * nw, 2], float32."""
    v = np.linspace(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, nv)
    w = np.linspace(-FINGER_HEIGHT / 2, FINGER_HEIGHT / 2, nw)
    V, W = np.meshgrid(v, w, indexing="ij")
    return np.stack([V.ravel(), W.ravel()], 1).astype(np.float32)


class FingerPoints(torch.autograd.Function):
    """control [D, 2, 5, 5] (torch, metres) -> finger points [D, 2 S, 3] in the pinch frame.

    Warp's torch-interop pattern (``warp/examples/core/example_torch.py``): the input tensor is kept with
    ``ctx.save_for_backward`` (so autograd catches an in-place change before backward), Warp sees it
    through ``wp.from_torch`` (shared memory, no copy), and backward launches the kernel's adjoint
    explicitly. On CUDA both launches go on the current torch stream; on the CPU there is no stream.
    """

    @staticmethod
    def forward(ctx, control: torch.Tensor, pad_vw: torch.Tensor) -> torch.Tensor:
        from ..kernels import finger_points
        from ..util import quiet_warp

        quiet_warp()  # idempotent; from_torch needs the runtime
        ctx.save_for_backward(control)
        D, S = control.shape[0], pad_vw.shape[0]
        with _torch_stream(control):
            ctx.control = wp.from_torch(control.detach().float().contiguous(), dtype=wp.float32)
            ctx.pad = wp.from_torch(pad_vw.detach().float().contiguous(), dtype=wp.vec2)
            ctx.points = wp.zeros((D, 2 * S, 1), dtype=wp.vec3, device=ctx.control.device)
            finger_points.launch_sample(ctx.control, ctx.pad, ctx.points)
        return wp.to_torch(ctx.points).reshape(D, 2 * S, 3)

    @staticmethod
    def backward(ctx, grad_points: torch.Tensor):
        from ..kernels import finger_points

        (control,) = ctx.saved_tensors  # PyTorch's version check of the input
        D, P, _ = grad_points.shape
        adj_control = torch.zeros(control.shape, dtype=torch.float32, device=control.device)
        with _torch_stream(grad_points):
            wp_adj_control = wp.from_torch(adj_control, dtype=wp.float32)
            wp_adj_pad = wp.zeros_like(ctx.pad)  # the pad samples get no gradient; a buffer to write to
            wp_adj_points = wp.from_torch(grad_points.float().contiguous().reshape(D, P, 1, 3), dtype=wp.vec3)
            wp.launch(finger_points.sample_finger_points, dim=(D, P), inputs=[ctx.control, ctx.pad],
                      outputs=[ctx.points], adj_inputs=[wp_adj_control, wp_adj_pad], adj_outputs=[wp_adj_points],
                      device=ctx.control.device, adjoint=True)
        return adj_control, None


def _torch_stream(tensor: torch.Tensor) -> wp.ScopedStream:
    """Warp launches on the current torch stream of ``tensor``'s CUDA device; a no-op on the CPU."""
    if tensor.is_cuda:
        return wp.ScopedStream(wp.stream_from_torch(tensor.device))
    return wp.ScopedStream(None)


def finger_cloud(u: torch.Tensor, space: DesignSpace, pad_vw: torch.Tensor) -> torch.Tensor:
    """Finger surface points [D, 2 S, 3] of designs u [D, n] (differentiable in u).

    A warped space's points are the relief points taken through each finger's warp (``design.deform``, in torch):
    the left finger's a runs along +x, the right's along -x."""
    control = space.to_control(u)
    pts = FingerPoints.apply(control.float(), pad_vw)
    if not space.warped:
        return pts
    warp = space.to_warp(u).to(pts.dtype)
    S = pad_vw.shape[0]
    fingers = []
    for f, sign in ((0, 1.0), (1, -1.0)):
        p = pts[:, f * S:(f + 1) * S]
        a, v, w = deform(warp[:, f], torch.zeros_like(p[..., 0]), p[..., 1], p[..., 2])
        fingers.append(torch.stack([p[..., 0] + sign * a, v, w], -1))
    return torch.cat(fingers, 1)


def finger_flags(samples: int) -> np.ndarray:
    """Body flags of a finger cloud: S left then S right, shape [2 S], int64."""
    return np.concatenate([np.full(samples, FLAG_LEFT), np.full(samples, FLAG_RIGHT)])


def object_cloud(obj: PreparedObject, scenario: Scenario, o: int, t: int, count: int, seed: int = 0) -> np.ndarray:
    """Object surface points in trial (o, t)'s initial pose, in the pinch frame at grasp [m], [count, 3]."""
    return posed_cloud(obj, scenario.position[o, t], scenario.quat[o, t], scenario.grasp_z[o, t], count, seed)


def posed_cloud(obj: PreparedObject, position, quat, grasp_z: float, count: int, seed: int = 0) -> np.ndarray:
    """Object surface points at centre of mass ``position`` [m] and orientation ``quat`` (x, y, z, w), in the
    pinch frame of a grasp with the palm centre at height ``grasp_z`` [m]; shape [count, 3]."""
    from scipy.spatial.transform import Rotation

    R = Rotation.from_quat(np.asarray(quat, dtype=np.float64)).as_matrix()
    pts = obj.points.astype(np.float64) @ R.T + np.asarray(position, dtype=np.float64)
    pinch = np.array([0.0, 0.0, float(grasp_z) - FINGER_DROP])
    idx = np.random.default_rng(seed).choice(len(pts), count, replace=len(pts) < count)
    return (pts[idx] - pinch).astype(np.float32)
