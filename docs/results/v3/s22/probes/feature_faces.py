"""Ad-hoc (session 22): which finger face the object's feature samples are pushed out through while a box is held,
and how much normal force each face's samples carry, under two edge samplings. One object's trials of a
cross-check report (flat fingers), stepped uncaptured; at each time of TIMES the feature samples inside either
finger, counted by the face they are pushed out of (inner, back, side, tip), with the sum of their normal
forces' magnitudes and their net force [N], and the finger samples' (face-on-face) normal force beside them.

    python docs/results/v3/s22/probes/feature_faces.py REPORT OBJECT [field=value ...]
"""
import sys

import numpy as np

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parents[2] / "s21" / "probes"))
from report_setup import report_trials  # noqa: E402

from wgripper.sim import trials as T  # noqa: E402
from wgripper.sim.layout import WorldLayout  # noqa: E402

TIMES = (1.9, 2.2, 2.5, 2.8)
FACES = ("inner", "back", "side", "tip")


def value(v: str):
    return int(v) if v.lstrip("-").isdigit() else float(v)


report, name = sys.argv[1], sys.argv[2]
ov = {a.split("=")[0]: value(a.split("=")[1]) for a in sys.argv[3:]}
rep, objs, preset, trials, u, space, sc = report_trials(report, name, "flat", ov)
obj = objs[0]
feature = np.linalg.norm(obj.point_normal, axis=1) < 0.5
print(f"{name}: {len(obj.points)} samples, {int(feature.sum())} features; overrides {ov}")
layout = WorldLayout(1, 1, trials)
d, o, t = layout.decode()
sim = T.TrialSimulator(trials, preset.sim)
sim.load(d, o, t, objs, space.to_control(np.atleast_2d(u)), sc, preset.trial)
targets = [int(round(x / preset.sim.dt)) for x in TIMES]
steps = int(round(T.TRIAL_DURATION / preset.sim.dt))
for i in range(steps):
    a = i % 2
    sim._step(a)
    if i + 1 in targets:
        b = sim.buffers[1 - a]
        st = b.step.numpy()
        stamp = b.stamp.numpy()
        face = b.face.numpy()
        nrm = sim.sums.normal.numpy()[:, :, 0]
        rows = []
        for k in range(trials):
            fresh = stamp[k] == st[k] - 1
            counts = np.zeros((2, 4), int)
            for finger in range(2):
                f = face[k, fresh, finger]
                for j in range(4):
                    counts[finger, j] = int((f == j).sum())
            rows.append(counts)
        rows = np.array(rows)
        print(f"t {(i + 1) * preset.sim.dt:.2f} s, summed over {trials} trials: feature samples inside by face "
              + ", ".join(f"{FACES[j]} {rows[:, :, j].sum()}" for j in range(4))
              + f"; mean normal force object-sample pairs L, R {nrm[:, 0].mean():.1f} {nrm[:, 1].mean():.1f} N, "
              f"finger-sample pairs {nrm[:, 4].mean():.1f} {nrm[:, 5].mean():.1f} N", flush=True)
