"""Ad-hoc (session 22): adversarial/034's lift kick (flat, trial 5, seed 0's report), at the states of 1.316 and
1.318 s: which of the object's mesh points lie inside the left finger box and where, and the finger's own samples
along its fingertip edge against the exact signed distance of the mesh (trimesh) and against the object's
distance grid as the contact kernel interpolates it.

    python docs/results/v3/s22/probes/edge_edge.py docs/results/v3/refstep/labels/runs_v3runs_adversarial-es-s0_crosscheck_dt0.00025.json
"""
import os, sys
import numpy as np, trimesh
sys.path.insert(0, "docs/results/v3/s21/probes")
from report_setup import report_trials
from wgripper.gripper.design import FINGER_DROP, FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, OPEN_GAP
from wgripper.sim import trials as T
from wgripper.sim.layout import WorldLayout
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], "adversarial/034", "flat", {})
obj = objs[0]; k = 5
mesh = trimesh.Trimesh(obj.vertices, obj.faces, process=False)
pts = np.concatenate([trimesh.sample.sample_surface(mesh, 200_000, seed=0)[0], obj.vertices])
from wgripper.sim.geometry import object_sdf
org, sp, dims, vals = object_sdf(obj)
V = vals.reshape(tuple(int(x) for x in dims))
def tri(p):
    g = (p - org) / sp; i = np.floor(g).astype(int); f = g - i
    out = np.zeros(len(p))
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                wgt = (f[:, 0] if dx else 1 - f[:, 0]) * (f[:, 1] if dy else 1 - f[:, 1]) * (f[:, 2] if dz else 1 - f[:, 2])
                out += wgt * V[i[:, 0] + dx, i[:, 1] + dy, i[:, 2] + dz]
    return out
layout = WorldLayout(1, 1, trials); d, o, t = layout.decode()
sim = T.TrialSimulator(trials, preset.sim)
sim.load(d, o, t, objs, space.to_control(np.atleast_2d(u)), sc, preset.trial)
fs = sim.finger_sample.numpy()[0, 0]; fw = sim.finger_weight.numpy()[0, 0]
print("finger sample array", fs.shape, "real", (fw > 0).sum())
for i in range(int(round(1.318 / preset.sim.dt))):
    sim._step(i % 2)
    tt = (i + 1) * preset.sim.dt
    if tt >= 1.3159:
        b = sim.buffers[(i + 1) % 2]
        q = sim.states[(i + 1) % 2].body_q.numpy()[k]; hand = b.hand.numpy()[k]; slide = float(b.slide.numpy()[k])
        x, y, z, w = q[3:]
        R = trimesh.transformations.quaternion_matrix([w, x, y, z])[:3, :3]
        P = pts @ R.T + q[:3]
        face_x = hand[0] - (OPEN_GAP / 2 - slide)
        a = P[:, 0] - face_x; v = P[:, 1] - hand[1]; ww = P[:, 2] - (hand[2] - FINGER_DROP)
        inside = (a < 0) & (a > -FINGER_THICKNESS) & (np.abs(v) < FINGER_WIDTH / 2) & (np.abs(ww) < FINGER_HEIGHT / 2)
        print(f"t {tt:.3f}: {inside.sum()} object points inside the left finger; a [{a[inside].min()*1e3:.2f}, {a[inside].max()*1e3:.2f}] v [{v[inside].min()*1e3:.1f}, {v[inside].max()*1e3:.1f}] w [{ww[inside].min()*1e3:.2f}, {ww[inside].max()*1e3:.2f}] mm")
        # finger samples (finger frame a, v, w) of the left finger, in world; inside the mesh?
        S = fs[fw > 0]
        Wp = np.stack([face_x + S[:, 0], hand[1] + S[:, 1], hand[2] - FINGER_DROP + S[:, 2]], 1)
        local = (Wp - q[:3]) @ R
        near = (np.abs(S[:, 2] + 0.03) < 0.005) & (S[:, 0] > -0.004)
        inm = mesh.contains(local[near])
        sd = trimesh.proximity.signed_distance(mesh, local[near])
        print("  finger samples near the tip edge:", near.sum(), "inside the mesh:", inm.sum(), "max signed distance (in>0) %.2f mm" % (sd.max() * 1e3))
        g = tri(local[near])
        for jj in np.argsort(-sd)[:4]:
            print("   sample a %.1f v %.1f w %.1f: exact sd (in>0) %.2f mm, grid phi %.2f mm (inside <0)" % (*(S[near][jj] * 1e3), sd[jj] * 1e3, g[jj] * 1e3))

