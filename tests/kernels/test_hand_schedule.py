import numpy as np
import warp as wp

from wgripper.kernels import hand_schedule as hs


@wp.kernel
def _eval_hand(times: wp.array[float], hover: float, grasp: float, lift: float, amp: float, d: float,
               pos_out: wp.array[wp.vec3], vel_out: wp.array[wp.vec3]):
    i = wp.tid()
    p, v = hs.hand_state(times[i], hover, grasp, lift, amp, d)
    pos_out[i] = p
    vel_out[i] = v


def _smooth(x):
    t = np.clip(x, 0, 1)
    return t * t * (3 - 2 * t)


def reference(t, hover, grasp, lift, amp, d):
    """docs/protocol.md, 'One trial', written out in NumPy."""
    if t < 0.2:
        z = hover
    elif t < 0.7:
        z = hover + (grasp - hover) * _smooth((t - 0.2) / 0.5)
    elif t < 1.1:
        z = grasp
    else:
        z = grasp + lift * _smooth((t - 1.1) / 0.75)
    y = amp * np.sin(d / amp * (t - 2.0)) if t >= 2.0 else 0.0
    return np.array([0.0, y, z])


def test_hand_trajectory_matches_protocol():
    times = np.linspace(0.0, 3.0, 601).astype(np.float32)
    hover, grasp, lift, amp, d = 0.17, 0.08, 0.15, 0.03, 0.75
    pos = wp.zeros(len(times), dtype=wp.vec3, device="cpu")
    vel = wp.zeros(len(times), dtype=wp.vec3, device="cpu")
    wp.launch(_eval_hand, dim=len(times), inputs=[wp.array(times, dtype=float, device="cpu"), hover, grasp, lift, amp, d],
              outputs=[pos, vel], device="cpu")
    p = pos.numpy()
    ref = np.stack([reference(float(t), hover, grasp, lift, amp, d) for t in times])
    np.testing.assert_allclose(p, ref, atol=2e-6)
    # Velocity is the derivative of position (central differences away from phase boundaries).
    v = vel.numpy()
    dt = 1e-4
    for t in (0.45, 1.4, 2.3, 2.71):
        fd = (reference(t + dt, hover, grasp, lift, amp, d) - reference(t - dt, hover, grasp, lift, amp, d)) / (2 * dt)
        k = int(round(t / 0.005))
        np.testing.assert_allclose(v[k], fd, atol=2e-3)
    # Peak shake speed is the difficulty.
    assert abs(np.abs(v[times >= 2.0, 1]).max() - d) < 1e-3
