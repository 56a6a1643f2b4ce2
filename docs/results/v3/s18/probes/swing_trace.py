"""Ad-hoc probe (session 18): one object's flat-finger trials of a cross-check report in wgripper and MuJoCo, with
trajectories: turn in the hand, how far it moved, its top's distance to the palm.

    python docs/results/v3/s18/probes/swing_trace.py REPORT OBJECT [TRIAL]
"""
import json, sys, numpy as np
sys.path.insert(0, "scripts")
from replay_labels import report_inputs
from wgripper.sim.scenario import make_scenario
from wgripper.sim.trials import run_trials
from wgripper.validate.mujoco_ref import run_mujoco_trials, object_geometry
from wgripper.validate.crosscheck import turn_in_hand
from wgripper.util import quiet_warp
quiet_warp()
rep = json.load(open(sys.argv[1])); name = sys.argv[2]
objs, preset, trials, sc, u, space = report_inputs(rep, "flat")
objs = [o for o in objs if o.name == name]
sc = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
o = objs[0]
print(name, "mass", sc.mass[0], "extent", np.ptp(o.vertices, 0))
ours = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space, record_every=10)
tr = ours.info["trajectory"]
mj = run_mujoco_trials(objs, sc, space.to_control(u), preset, record_every=40)
tm = mj.info["trajectory"]
for tag, t, q, hand, sh in (("wg", tr["time"], tr["body_q"][:, 0, 0], tr["hand"][:, 0, 0], ours.shake[0, 0]), ("mj", tm["time"], tm["body_q"][:, 0], tm["hand"][:, 0], mj.shake[0])):
    last, most, axis = turn_in_hand(t, q[..., 3:])
    i2 = np.argmin(abs(t - 2.0)); i3 = len(t) - 1
    rel = q[..., :3] - hand
    moved = np.linalg.norm((rel[i3] - rel[i2]), axis=-1)
    print(tag, "shake", sh.astype(int), "\n   turn most", np.round(most, 0), "\n   axis", np.round(axis, 1).tolist(), "\n   moved mm", np.round(moved * 1e3, 0))
    # also turn during lift (1.1 -> 2.0)
    l1, m1, a1 = turn_in_hand(t, q[..., 3:], start=1.1) if np.any(abs(t-1.1)<1e-6) else (None, None, None)
    if m1 is not None: print("   turn 1.1->end most", np.round(m1, 0))
from scipy.spatial.transform import Rotation
V = o.vertices
def palm_pen(t, q, hand):
    out = []
    for i in range(len(t)):
        R = Rotation.from_quat(q[i, 3:])
        w = R.apply(V) + q[i, :3]
        rel = w - hand[i]
        inside = (abs(rel[:, 0]) < 0.08) & (abs(rel[:, 1]) < 0.03)
        out.append((rel[inside, 2].max() + 0.01) if inside.any() else -1)
    return np.array(out)
k = int(sys.argv[3]) if len(sys.argv) > 3 else 4
for tag, t, q, hand in (("wg", tr["time"], tr["body_q"][:, 0, 0, k], tr["hand"][:, 0, 0, k]), ("mj", tm["time"], tm["body_q"][:, 0, k], tm["hand"][:, 0, k])):
    pen = palm_pen(t, q, hand)
    sel = t >= 1.8
    ang = np.degrees(2*np.arccos(np.clip(abs(np.sum(q[:, 3:] * q[np.argmin(abs(t-2.0)), 3:], axis=1)), 0, 1)))
    print(tag, "trial", k, "palm penetration max after 1.8 s [mm]", round(pen[sel].max()*1e3, 2), "at t", t[sel][pen[sel].argmax()].round(3))
    for tt in (1.9, 2.0, 2.1, 2.2, 2.3, 2.5, 2.7, 3.0):
        i = np.argmin(abs(t - tt)); rel = q[i, :3] - hand[i]
        print(f"   t {tt}: com rel palm {np.round(rel*1e3,1)} mm, turn {ang[i]:.0f} deg, palm pen {pen[i]*1e3:.1f} mm")
