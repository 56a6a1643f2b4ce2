"""Ad-hoc (session 19): where two nudged copies of a trial part. One object's flat-finger trials of a report, in
wgripper at a given step, as given and with every pose moved 0.1 mm and turned 0.1 degrees: per trial the
distance between the two copies' object centres and their relative turn over time, and the shake labels.

    python docs/results/v3/s19/probes/divergence.py REPORT OBJECT DT [TRIAL ...]
"""
import json
import sys

import numpy as np

sys.path.insert(0, "scripts")
from replay_labels import report_inputs  # noqa: E402

from wgripper.sim.scenario import make_scenario  # noqa: E402
from wgripper.sim.trials import run_trials  # noqa: E402
from wgripper.util import quiet_warp  # noqa: E402
from wgripper.validate.mujoco_ref import nudge_scenario  # noqa: E402

quiet_warp()
rep, name, dt = json.load(open(sys.argv[1])), sys.argv[2], float(sys.argv[3])
objs, preset, trials, _, u, space = report_inputs(rep, "flat", {"dt": dt})
objs = [o for o in objs if o.name == name]
sc = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
every = max(1, int(round(0.01 / dt)))
runs = [run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=s, design_space=space,
                   record_every=every) for s in (sc, nudge_scenario(sc, 1e-4, 0.1))]
t = runs[0].info["trajectory"]["time"]
q = [r.info["trajectory"]["body_q"][:, 0, 0] for r in runs]  # [n, trials, 7]
picks = [int(x) for x in sys.argv[4:]] or range(trials)
marks = [1.0, 1.5, 1.9, 2.0, 2.02, 2.05, 2.1, 2.2, 2.3, 2.5, 2.7, 3.0]
print(name, "dt", dt, "shake", runs[0].shake[0, 0].astype(int).tolist(), "nudged", runs[1].shake[0, 0].astype(int).tolist())
for k in picks:
    d = np.linalg.norm(q[0][:, k, :3] - q[1][:, k, :3], axis=-1) * 1e3
    dots = np.clip(np.abs(np.sum(q[0][:, k, 3:] * q[1][:, k, 3:], -1)), 0, 1)
    ang = 2 * np.degrees(np.arccos(dots))
    cells = []
    for m in marks:
        i = int(np.argmin(abs(t - m)))
        cells.append(f"{m:.2f}: {d[i]:.2g} mm {ang[i]:.2g} deg")
    print(f" trial {k}: " + "; ".join(cells))
