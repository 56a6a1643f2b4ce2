"""Ad-hoc (session 23): how fast a rigid Coulomb grip must sink to carry a held object's weight while the object
swings about the closing axis. A pad's contact spins at w about its centre (the swing) and sinks at v_z; each
contact point's friction opposes its slip (elliptic cone with a twist term w x lever, as in MuJoCo's condim 4 and
wgripper's per-sample twist), with equal normal shares. Prints the sink speed at which the contact's vertical
friction is a given share of mu N, for a uniform 40 x 50 mm patch (13 x 11 points) with a 5 mm twist lever, the
same patch with wgripper's lever at patch_torsion 2 (5 mm + 2 x its rms radius of 18.5 mm, 42 mm), the pad's
four corners with 5 mm (MuJoCo's box-on-box contacts), and half of the force on three points of the object's top
edge across the pad (wgripper's two touching pairs on a large box, session 22).

    python docs/results/v3/s23/probes/patch_sink.py
"""
import numpy as np
from scipy.optimize import brentq

W = 8.0  # spin [rad/s], about the swing's rate on boxes/054 in every engine


def support(vz, pts, lever):
    """Vertical friction over mu N of equal-share contacts at pts (y, z) [m] about the spin centre."""
    vy = -W * pts[:, 1]
    vzz = W * pts[:, 0] + vz
    return float(np.mean(vzz / np.sqrt(vy ** 2 + vzz ** 2 + (W * lever) ** 2)))


yy, zz = np.meshgrid(np.linspace(-0.02, 0.02, 11), np.linspace(-0.025, 0.025, 13))
patch = np.c_[yy.ravel(), zz.ravel()]
corners = np.array([[0.02, 0.025], [-0.02, 0.025], [0.02, -0.025], [-0.02, -0.025]])
edge = np.array([[-0.013, 0.025], [0.0, 0.025], [0.013, 0.025]])
cases = (("uniform patch, twist 5 mm", lambda v: support(v, patch, 0.005)),
         ("uniform patch, twist 42 mm (patch_torsion 2)", lambda v: support(v, patch, 0.042)),
         ("four corners, twist 5 mm", lambda v: support(v, corners, 0.005)),
         ("half on 3 top-edge points, twist 42 mm", lambda v: 0.5 * support(v, patch, 0.042) + 0.5 * support(v, edge, 0.042)))
for need in (0.33, 0.5):
    for label, f in cases:
        vz = brentq(lambda v: f(v) - need, 0.0, 10.0)
        print(f"vertical friction {need:.2f} mu N, {label:45s}: sink {vz * 1e3:6.1f} mm/s at {W} rad/s")
