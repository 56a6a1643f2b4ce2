"""Ad-hoc probe (session 18): wgripper's flat-finger shake labels on a report's first N objects under SimConfig
overrides, against MuJoCo's labels in the report.

    python docs/results/v3/s18/probes/wg_knobs.py REPORT N KEY=VALUE[,KEY=VALUE] ...
"""
import json, sys, numpy as np
sys.path.insert(0, "scripts")
from replay_labels import report_inputs
from wgripper.sim.scenario import make_scenario
from wgripper.sim.trials import run_trials
from wgripper.validate.crosscheck import report_labels
from wgripper.util import quiet_warp
quiet_warp()
rep = json.load(open(sys.argv[1]))
names = [o["name"] for o in rep["objects"]][:int(sys.argv[2])]
mg, ms = report_labels(rep, "flat", "mujoco")
for over in [{}] + [dict(kv.split("=") for kv in a.split(",")) for a in sys.argv[3:]]:
    over = {k: (int(v) if k == "surface_points" else float(v)) for k, v in over.items()}
    objs, preset, trials, sc, u, space = report_inputs(rep, "flat", over)
    objs = objs[:len(names)]
    sc = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
    r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space)
    s = r.shake[0]
    print(over, "wg shake", s.mean().round(3), "mj", ms[:len(names)].mean().round(3), "agree", (s == ms[:len(names)]).mean().round(3))
