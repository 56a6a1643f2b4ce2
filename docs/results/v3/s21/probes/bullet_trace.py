"""Ad-hoc (session 21): the same trials in Bullet at 0.25 ms (one trial a world): every 20 ms the first trial's
turn about the closing axis and its centre of mass relative to the palm (y, z, mm, from t = 1.91 s).

    python docs/results/v3/s21/probes/bullet_trace.py REPORT OBJECT flat|designed
"""
import json, sys
import numpy as np
import pybullet
sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from report_setup import report_trials  # noqa: E402
from wgripper.validate import bullet_ref as B
name, fingers = sys.argv[2], sys.argv[3]
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers, None)
W = {"w": None}
init = B._World.__init__
def winit(self, *a, **k):
    init(self, *a, **k); W["w"] = self
B._World.__init__ = winit
orig = pybullet.stepSimulation
st = {"i": 0, "rows": []}
import inspect
dt = 0.00025
def step(*a, **k):
    r = orig(*a, **k)
    st["i"] += 1
    t = st["i"] * dt
    w = W["w"]
    if st['i'] % 80 == 0 and 1.9 <= t <= 3.0 and w is not None:
        b, h = w.objects[0], w.hands[0]
        N = np.zeros(2); F = np.zeros(3)
        for cp in pybullet.getContactPoints(bodyA=b, bodyB=h, physicsClientId=w.c):
            if cp[4] in (B._F0, B._F1):
                fi = 0 if cp[4] == B._F0 else 1
                n = np.array(cp[7]); N[fi] += cp[9]
                F += -(cp[9] * n + cp[10] * np.array(cp[11]) + cp[12] * np.array(cp[13]))  # on A = object? sign check
        pos, quat = w.object_pose(); q, v = w.joints(); st['rows'].append((t, N.copy(), F.copy(), pos[0].copy(), quat[0].copy(), q[0].copy()))
    return r
pybullet.stepSimulation = step
sig = inspect.signature(B.run_bullet_trials)
res = B.run_bullet_trials(objs, sc, space.to_control(np.atleast_2d(u))[0], preset, **({"envs_per_world": 1} if "envs_per_world" in sig.parameters else {}))
print("bullet shake", np.asarray(res.shake).reshape(-1).astype(int) if hasattr(res, "shake") else res)
r0 = st['rows'][5]
for t, N, F, pos, quat, q in st['rows']:
    ang = np.degrees(2 * np.arctan2(quat[0], quat[3])) - np.degrees(2 * np.arctan2(r0[4][0], r0[4][3]))
    print(f"t {t:.2f} turn_x {ang:+.0f} rel y {1e3*(pos[1]-q[1]-(r0[3][1]-r0[5][1])):+.0f} z {1e3*(pos[2]-q[2]-(r0[3][2]-r0[5][2])):+.0f} joints {np.round(q,3)}")
