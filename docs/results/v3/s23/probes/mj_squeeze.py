"""Ad-hoc (session 23): how hard MuJoCo's fingers squeeze a held object through the shake. One object's trials of a
report in MuJoCo at 0.25 ms (one trial a model), at its reference settings and under solver variants: over
2.0-2.5 s, every 10 ms, the object-finger contacts' normal force per finger (the actuators push 15 N), as the
median and the 90th percentile over the samples and trials, and the shake labels.

    python docs/results/v3/s23/probes/mj_squeeze.py REPORT OBJECT flat|designed [VARIANT ...]   (VARIANT: a comma list of KEY=VALUE, mujoco_ref.SOLVER_VARIANT_KEYS but dt)
"""
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "s21" / "probes"))
from report_setup import report_trials  # noqa: E402

from wgripper.validate import mujoco_ref as M  # noqa: E402

name, fingers = sys.argv[2], sys.argv[3]
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers, None)
dt = 0.00025
orig = mujoco.mj_step
for kw in [{}] + M.parse_solver_variants(";".join(sys.argv[4:])):  # the reference's settings first
    forces = []
    count = {"i": 0}

    def step(m, d):
        orig(m, d)
        count["i"] += 1
        t = (count["i"] % int(round(3.0 / dt)) or int(round(3.0 / dt))) * dt
        if count["i"] % 40 or not 2.0 <= t <= 2.5:
            return
        obj = m.body("obj0").id
        per = np.zeros(2)
        fz = np.zeros(6)
        for c in range(d.ncon):
            con = d.contact[c]
            b1, b2 = m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]
            if obj not in (b1, b2):
                continue
            other = m.body(b2 if b1 == obj else b1).name
            if other.startswith("finger") and other.endswith("_0"):
                mujoco.mj_contactForce(m, d, c, fz)
                per[int(other[6])] += fz[0]
        forces.extend(per)

    mujoco.mj_step = step
    try:
        mj = M.run_mujoco_trials(objs, sc, space.to_control(np.atleast_2d(u))[0], preset, dt=dt, envs_per_model=1, **kw)
    finally:
        mujoco.mj_step = orig
    f = np.array(forces)
    print(f"{name} {fingers} MuJoCo {kw or 'reference'}: shake {np.asarray(mj.shake).reshape(-1).astype(int)}; "
          f"normal force per finger 2.0-2.5 s: median {np.median(f):.1f} N, p90 {np.percentile(f, 90):.1f} N, "
          f"share of samples above 15.5 N {np.mean(f > 15.5):.2f}")
