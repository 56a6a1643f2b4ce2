"""Ad-hoc (session 23): one object's trials of a cross-check report in MuJoCo under solver variants: the shake
labels and each trial's drop in the hand from 2.0 to 2.5 s [mm], at the reference's settings first.

    python docs/results/v3/s23/probes/mj_variants.py REPORT OBJECT flat|designed [VARIANT ...]
    (VARIANT: a comma list of KEY=VALUE of mujoco_ref.SOLVER_VARIANT_KEYS, e.g. noslip_iterations=10 impratio=1)
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "s21" / "probes"))
from report_setup import report_trials  # noqa: E402

from wgripper.validate.mujoco_ref import parse_solver_variants, run_mujoco_trials  # noqa: E402

name, fingers = sys.argv[2], sys.argv[3]
rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], name, fingers)
control = space.to_control(np.atleast_2d(u))[0]
for kw in [{}] + parse_solver_variants(";".join(sys.argv[4:])):  # the reference's settings first
    mj = run_mujoco_trials(objs, sc, control, preset, record_every=40, **{"dt": 0.00025, **kw})
    tr = mj.info["trajectory"]
    t = tr["time"]
    rel = tr["body_q"][:, 0, :, :3] - tr["hand"][:, 0]
    i2, i25 = np.argmin(abs(t - 2.0)), np.argmin(abs(t - 2.5))
    drop = (rel[i2, :, 2] - rel[i25, :, 2]) * 1e3
    print(f"{name} {fingers} MuJoCo {kw or 'reference'}: shake {np.asarray(mj.shake).reshape(-1).astype(int)} "
          f"drop by 2.5 s [mm] {' '.join(f'{x:.0f}' for x in drop)}")
