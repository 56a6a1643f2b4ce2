"""Ad-hoc (session 24): how each engine's grip pushes a held object at the end of the hold (t = 1.95 s), for every
trial of a cross-check report: per finger, the vertical share of its normal force on the object,
sum(f_n n_z) / sum(f_n) (negative: the squeeze pushes the object down, a wedge its friction must carry), and the
share of its normal force at the finger's edges (within 0.5 mm of the tip's or a side's edge line on the inner
face); beside each trial's shake labels (wgripper, MuJoCo, Bullet).

    python docs/results/v3/s24/probes/wedge.py REPORT flat|designed [--max-objects N] [--out FILE.jsonl]
"""
import json
import sys
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "s21" / "probes"))
from report_setup import heldout_probe_args  # noqa: E402

from wgripper.gripper.design import FINGER_DROP, FINGER_HEIGHT, FINGER_WIDTH, OPEN_GAP  # noqa: E402
from wgripper.kernels.finger_contact import POINTS_PER_THREAD  # noqa: E402
from wgripper.sim import trials as T  # noqa: E402
from wgripper.sim.geometry import chunked_samples  # noqa: E402
from wgripper.sim.layout import WorldLayout  # noqa: E402
from wgripper.sim.scenario import Scenario  # noqa: E402
from wgripper.validate import mujoco_ref as M  # noqa: E402

AT = 1.95
HW, HH = FINGER_WIDTH / 2, FINGER_HEIGHT / 2
EDGE = 0.5e-3


def at_edge(loc: np.ndarray) -> bool:
    """Finger-frame (a, v, w) [m] on the inner face's tip or side edge line."""
    return loc[0] > -EDGE and (loc[2] < -HH + EDGE or abs(loc[1]) > HW - EDGE)


def summary(parts) -> dict:
    """[(f_n [N], unit normal on the object, at an edge)] of one finger -> its shares."""
    fn = sum(f for f, _, _ in parts)
    if fn <= 0:
        return {"fn": 0.0, "nz": 0.0, "edge": 0.0}
    return {"fn": round(float(fn), 2), "nz": round(float(sum(f * n[2] for f, n, _ in parts) / fn), 3),
            "edge": round(float(sum(f for f, _, e in parts if e) / fn), 3)}


a, rep, objs, preset, trials, u, space, sc, _ = heldout_probe_args(__doc__.splitlines()[0])
labels = {(t["object"], t["trial"]): t[a.fingers] for t in rep["trials"]}
control = space.to_control(np.atleast_2d(u))
dt_mj = 0.00025
per_trial = int(round(3.0 / dt_mj))
target = int(round(AT / dt_mj))
rows = []
for o, obj in enumerate(objs):
    # MuJoCo, one trial a model: every contact of the object with a finger at t = AT.
    mjrow = {}
    orig = mujoco.mj_step
    count = {"i": 0}

    def step(m, d):
        orig(m, d)
        count["i"] += 1
        k, i = divmod(count["i"] - 1, per_trial)
        if i + 1 != target:
            return
        ob = m.body("obj0").id
        fz = np.zeros(6)
        parts = {0: [], 1: []}
        for c in range(d.ncon):
            con = d.contact[c]
            b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
            if ob not in (b1, b2):
                continue
            other = m.body(b2 if b1 == ob else b1).name
            if not other.startswith("finger"):
                continue
            f = int(other[6])
            mujoco.mj_contactForce(m, d, c, fz)
            n = (1.0 if b2 == ob else -1.0) * con.frame[:3]
            body = m.body(other).id
            loc = d.xmat[body].reshape(3, 3).T @ (con.pos - d.xpos[body])
            # finger frame: a toward the object from the inner face, v along y, w along z from the centre
            sign = 1.0 if f == 0 else -1.0
            parts[f].append((fz[0], n, at_edge(np.array([sign * loc[0] - 0.01, loc[1], loc[2]]))))
        mjrow[k] = [summary(parts[0]), summary(parts[1])]

    sco = Scenario(**{fld: getattr(sc, fld)[o:o + 1] for fld in Scenario.__dataclass_fields__})
    mujoco.mj_step = step
    try:
        M.run_mujoco_trials([obj], sco, control[0], preset, dt=dt_mj, envs_per_model=1)
    finally:
        mujoco.mj_step = orig
    # wgripper, stepped uncaptured to AT.
    d_, o_, t_ = WorldLayout(1, 1, trials).decode()
    sim = T.TrialSimulator(trials, preset.sim)
    sim.load(d_, o_, t_, [obj], control, sco, preset.trial)
    points, _, normals = chunked_samples(obj, POINTS_PER_THREAD)[:3]
    steps = int(round(AT / preset.sim.dt))
    for i in range(steps):
        sim._step(i % 2)
    b = sim.buffers[steps % 2]
    st = b.step.numpy() - 1
    q = sim.states[steps % 2].body_q.numpy()
    hand, slide, cone = b.hand.numpy(), b.slide.numpy(), b.cone.numpy()
    fst, face, stamp = b.finger_stamp.numpy(), b.face.numpy(), b.stamp.numpy()
    idx, dep, nrm = (x.numpy() for x in (sim.finger_contact_index, sim.finger_contact_depth, sim.finger_contact_normal))
    pts, wts = sim.finger_sample.numpy()[0], sim.finger_weight.numpy()[0]
    for k in range(trials):
        out = []
        R = Rotation.from_quat(q[k, 3:7])
        for f in (0, 1):
            sign = 1.0 if f == 0 else -1.0
            parts = []
            m = int((fst[k, f] == st[k]).sum())
            s_pair = sum(wts[f, idx[k, f, c]] * dep[k, f, c] for c in range(m) if dep[k, f, c] > 0)
            for c in range(m):
                j = idx[k, f, c]
                if dep[k, f, c] > 0:
                    parts.append((wts[f, j] * dep[k, f, c] / s_pair * cone[k, 4 + f], nrm[k, f, c],
                                  at_edge(pts[f, j])))
            on = np.flatnonzero((stamp[k, :len(points)] == st[k]) & (face[k, :len(points), f] >= 0))
            for j in on:  # the object's feature samples: pushed along the finger face's normal (flat: inner = +-x)
                p = R.apply(points[j]) + q[k, :3]
                face_x = hand[k, 0] - sign * (OPEN_GAP / 2 - slide[k])
                loc = np.array([sign * (p[0] - face_x), p[1] - hand[k, 1], p[2] - (hand[k, 2] - FINGER_DROP)])
                fn_dir = {0: np.array([sign, 0, 0]), 1: np.array([-sign, 0, 0]), 2: np.array([0, np.sign(loc[1]), 0]),
                          3: np.array([0, 0, -1.0])}[int(face[k, j, f])]
                parts.append((cone[k, f] / len(on), fn_dir, at_edge(loc)))
            out.append(summary(parts))
        lab = labels[(obj.name, k)]
        row = {"object": obj.name, "trial": k, "shake": [int(lab[e]["shake"]) for e in ("wgripper", "mujoco", "bullet")],
               "grasp": [int(lab[e]["grasp"]) for e in ("wgripper", "mujoco", "bullet")], "wg": out, "mj": mjrow[k]}
        rows.append(row)
        print(json.dumps(row), flush=True)
if a.out:
    a.out.write_text("".join(json.dumps(r) + "\n" for r in rows))
