"""Ad-hoc (session 22): one trial of one object, stepped uncaptured like lift_forces.py, printing at each step of a
window the *true* deepest point of the object's mesh inside each finger's solid (flat fingers: boxes), from a
dense sampling of the mesh surface (200,000 points plus its vertices), beside the contact kernel's touching
sample counts and normal forces. Tells a real separation from a contact the samples miss.

    STEPS=T0,T1 python docs/results/v3/s22/probes/true_depth.py REPORT OBJECT flat TRIAL

The finger-local position of the deepest point is given as v (across the pad), w (up it from its centre; the
fingertip is at w = -30 mm) and a (in front of the neutral inner face; negative: behind it, inside the finger).
"""
import os
import sys

import numpy as np
import trimesh

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parents[2] / "s21" / "probes"))
from report_setup import report_trials
from wgripper.gripper.design import FINGER_DROP, FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, OPEN_GAP
from wgripper.sim import trials as T
from wgripper.sim.layout import WorldLayout

name, fingers, k = sys.argv[2], sys.argv[3], int(sys.argv[4])
assert fingers == "flat", "the finger solids here are the flat boxes"
t0, t1 = map(float, os.environ.get("STEPS", "1.30,1.33").split(","))
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers, {})
obj = objs[0]
mesh = trimesh.Trimesh(obj.vertices, obj.faces, process=False)
pts = np.concatenate([trimesh.sample.sample_surface(mesh, 200_000, seed=0)[0], obj.vertices])
layout = WorldLayout(1, 1, trials); d, o, t = layout.decode()
sim = T.TrialSimulator(trials, preset.sim)
sim.load(d, o, t, objs, space.to_control(np.atleast_2d(u)), sc, preset.trial)


def box_depths(p, hand, slide):
    """Per finger: (deepest point inside its box [mm], or minus the gap to its inner face of the nearest point
    over the pad if none is inside; how many points are inside)."""
    out = []
    for sign in (1.0, -1.0):
        face_x = hand[0] - sign * (OPEN_GAP / 2 - slide)
        a = sign * (p[:, 0] - face_x)
        v = p[:, 1] - hand[1]
        w = p[:, 2] - (hand[2] - FINGER_DROP)
        dep = np.minimum.reduce([-a, a + FINGER_THICKNESS, FINGER_WIDTH / 2 - np.abs(v), w + FINGER_HEIGHT / 2,
                                 FINGER_HEIGHT / 2 - w])
        inside = dep > 0
        over = (np.abs(v) < FINGER_WIDTH / 2) & (np.abs(w) < FINGER_HEIGHT / 2) & (a > 0)
        best = dep[inside].max() if inside.any() else (-a[over].min() if over.any() else np.nan)
        j = int(np.argmax(np.where(inside, dep, -np.inf))) if inside.any() else -1
        where = (f"at v {v[j]*1e3:5.1f} w {w[j]*1e3:5.1f} a {a[j]*1e3:5.2f}") if j >= 0 else ""
        out.append((best * 1e3, int(inside.sum()), where))
    return out


steps = int(round(T.TRIAL_DURATION / preset.sim.dt))
for i in range(steps):
    a_ = i % 2
    sim._step(a_)
    tt = (i + 1) * preset.sim.dt
    if tt > t1 + 1e-9:
        break
    if tt >= t0 - 1e-9:
        b = sim.buffers[1 - a_]
        q = sim.states[1 - a_].body_q.numpy()[k]
        hand = b.hand.numpy()[k]; slide = float(b.slide.numpy()[k])
        x, y, z, w = q[3:]
        R = trimesh.transformations.quaternion_matrix([w, x, y, z])[:3, :3]
        world = pts @ R.T + q[:3]
        (dl, nl, wl), (dr, nr, wr) = box_depths(world, hand, slide)
        nrm = sim.sums.normal.numpy()[k, :, 0]
        st = b.step.numpy()[k]
        fin = (b.finger_stamp.numpy()[k] == st - 1).sum(-1)
        print(f"t {tt:.3f} slide {slide*1e3:6.2f} mm  true depth L {dl:6.2f} mm ({nl:5d} pts {wl})  R {dr:6.2f} mm ({nr:5d} pts)"
              f"  | kernel normal L,R,fL,fR {nrm[[0, 1, 4, 5]].round(1)} finger samples in {fin}", flush=True)
