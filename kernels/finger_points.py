"""Point clouds of the fingers' inner surfaces in the gripper frame, from the control heights.

One thread writes one sample of one finger of one design. Differentiable in ``design_control`` (the
adjoint runs through ``finger_height``), so the learned model's gradient reaches the design vector.
"""

import warp as wp

from wgripper.gripper.design import OPEN_GAP

from .finger_field import finger_height

HALF_GAP = wp.constant(OPEN_GAP * 0.5)


@wp.kernel
def sample_finger_points(
    # In:
    design_control: wp.array4d[float],
    pad_vw: wp.array[wp.vec2],
    # Out:
    points_out: wp.array3d[wp.vec3],
):
    """points_out[design, finger * S + k] = inner-surface point k of a finger, in the pinch frame [m].

    design_control: control heights [m], shape [design_count, 2, 5, 5].
    pad_vw: finger-local (v, w) sample positions [m], shape [S].
    points_out: shape [design_count, 2 * S, 1] (x, y, z) with the pinch centre at the origin, fingers open.
    """
    design, j = wp.tid()
    s_count = pad_vw.shape[0]
    finger = j / s_count
    k = j - finger * s_count
    vw = pad_vw[k]
    hf = finger_height(design_control, design, finger, vw[0], vw[1])
    sign = -1.0
    y = vw[0]
    if finger == 1:
        sign = 1.0
    # Left inner face at x = -(gap/2 - h), right at +(gap/2 - h); z measured from the pinch centre.
    points_out[design, j, 0] = wp.vec3(sign * (HALF_GAP - hf[0]), y, vw[1])


def launch_sample(design_control: wp.array4d, pad_vw: wp.array, points: wp.array3d) -> None:
    """Fill ``points`` [D, 2 S, 1] vec3 from ``design_control`` [D, 2, 5, 5] and ``pad_vw`` [S]."""
    wp.launch(sample_finger_points, dim=(points.shape[0], points.shape[1]), inputs=[design_control, pad_vw],
              outputs=[points], device=design_control.device)
