"""Ad-hoc probe (session 18): is wgripper converged in its step? A report's trials replayed in wgripper at
dt 2, 1 and 0.5 ms: per-trial agreement of each with the 2 ms labels, with the 0.5 ms labels, and with MuJoCo's.

    python docs/results/v3/s18/probes/wg_step.py REPORT FINGERS
"""
import json
import sys

import numpy as np

sys.path.insert(0, "scripts")
from replay_labels import report_inputs  # noqa: E402

from wgripper.sim.trials import run_trials  # noqa: E402
from wgripper.util import quiet_warp  # noqa: E402
from wgripper.validate.crosscheck import report_labels  # noqa: E402

quiet_warp()
rep, fingers = json.load(open(sys.argv[1])), sys.argv[2]
mg, ms = report_labels(rep, fingers, "mujoco")
labels = {}
for dt in (0.002, 0.001, 0.0005):
    objs, preset, trials, sc, u, space = report_inputs(rep, fingers, {"dt": dt})
    r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space)
    labels[dt] = (r.grasp[0], r.shake[0])
out = {"report": sys.argv[1], "fingers": fingers, "trials": int(ms.size)}
for dt, (g, s) in labels.items():
    out[f"dt={dt:g}"] = {"shake": round(float(s.mean()), 3),
                         "vs_2ms": round(float((s == labels[0.002][1]).mean()), 3),
                         "vs_0.5ms": round(float((s == labels[0.0005][1]).mean()), 3),
                         "vs_mujoco": round(float((s == ms).mean()), 3)}
print(json.dumps(out))
