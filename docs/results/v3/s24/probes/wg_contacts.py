"""Ad-hoc (session 24): wgripper's contacts of one trial at chosen times, beside ``mj_contacts.py``: per finger
the surface samples inside the object (finger frame (a, v, w) [mm], depth [mm], push direction (world), share of
the pair's normal force [N]) and the object's feature samples inside the finger (finger frame, face, depth); the
pairs' resolved normal forces.

    python docs/results/v3/s24/probes/wg_contacts.py REPORT OBJECT flat|designed TRIAL T0,T1,... [field=value ...]
"""
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "s23" / "probes"))
from loaded_sim import loaded_sim  # noqa: E402

from wgripper.gripper.design import FINGER_DROP, OPEN_GAP  # noqa: E402
from wgripper.kernels.finger_contact import POINTS_PER_THREAD  # noqa: E402
from wgripper.sim.geometry import chunked_samples  # noqa: E402

FACES = ("inner", "back", "side", "tip")
name, fingers, w = sys.argv[2], sys.argv[3], int(sys.argv[4])
times = [float(x) for x in sys.argv[5].split(",")]
rep, objs, preset, trials, u, space, sc, over, sim = loaded_sim(sys.argv[1], name, fingers, sys.argv[6:])
dt = preset.sim.dt
obj = objs[0]
points, _, normals = chunked_samples(obj, POINTS_PER_THREAD)[:3]  # the buffers' order
feature = np.linalg.norm(normals, axis=1) < 0.5
targets = {int(round(x / dt)) for x in times}


def to_finger(p, finger, hand, slide):
    sign = 1.0 if finger == 0 else -1.0
    face_x = hand[0] - sign * (OPEN_GAP / 2 - slide)
    return np.array([sign * (p[0] - face_x), p[1] - hand[1], p[2] - (hand[2] - FINGER_DROP)])


for i in range(max(targets) + 1):
    a = i % 2
    sim._step(a)
    if i not in targets:
        continue
    b_in, b_out = sim.buffers[a], sim.buffers[1 - a]
    step = int(b_out.step.numpy()[w]) - 1
    q = sim.states[1 - a].body_q.numpy()[w]
    hand, slide = b_out.hand.numpy()[w], float(b_out.slide.numpy()[w])
    cone = b_out.cone.numpy()[w]
    print(f"t {(i + 1) * dt:.3f} obj z {q[2] * 1e3:.1f} mm, hand z {hand[2] * 1e3:.1f} mm, slide {slide * 1e3:.2f} mm; resolved normal force "
          f"objL {cone[0]:.2f} objR {cone[1]:.2f} floor {cone[2]:.2f} palm {cone[3]:.2f} finL {cone[4]:.2f} "
          f"finR {cone[5]:.2f} N")
    R = Rotation.from_quat(q[3:7])
    fst = b_out.finger_stamp.numpy()[w]
    idx = sim.finger_contact_index.numpy()[w]
    dep = sim.finger_contact_depth.numpy()[w]
    nrm = sim.finger_contact_normal.numpy()[w]
    pts = sim.finger_sample.numpy()[0]
    wts = sim.finger_weight.numpy()[0]
    for finger in (0, 1):
        m = int((fst[finger] == step).sum())
        s_pair = sum(wts[finger, idx[finger, c]] * dep[finger, c] for c in range(m) if dep[finger, c] > 0)
        for c in range(m):
            j = idx[finger, c]
            share = wts[finger, j] * max(dep[finger, c], 0) / (s_pair + 1e-12) * cone[4 + finger]
            print(f"  fin{finger} sample {j:4d} at {np.round(pts[finger, j] * 1e3, 1)} depth {dep[finger, c] * 1e3:.2f}"
                  f" push {np.round(nrm[finger, c], 2)} share {share:.2f}")
        st = b_out.stamp.numpy()[w]
        face = b_out.face.numpy()[w]
        n_pts = len(points)
        on = (st[:n_pts] == step) & (face[:n_pts, finger] >= 0)
        for j in np.flatnonzero(on):
            p = R.apply(points[j]) + q[:3]
            loc = to_finger(p, finger, hand, slide)
            print(f"  obj{finger} sample {j:5d} ({'feature' if feature[j] else 'face'}) at {np.round(loc * 1e3, 1)} "
                  f"face {FACES[face[j, finger]]}" + ("" if feature[j] else f" n {np.round(R.apply(normals[j]), 2)}"))
