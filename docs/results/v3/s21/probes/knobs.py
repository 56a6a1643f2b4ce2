"""Ad-hoc (session 21): wgripper on one report's trials of some objects under SimConfig/TrialConfig overrides:
shake successes and the median in-hand drop (mm) from t = 2.0 to 2.5 s.

    python docs/results/v3/s21/probes/knobs.py REPORT OBJ[,OBJ] flat|designed "" "friction_ratio=1.0" "a=1;b=2" ...
"""
import json, sys
import numpy as np
sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
from report_setup import report_trials  # noqa: E402
from wgripper.sim.trials import run_trials  # noqa: E402
names, fingers = sys.argv[2].split(","), sys.argv[3]
variants = [dict(kv.split("=") for kv in v.split(";")) if v else {} for v in sys.argv[4:]]
for var in variants:
    rep, objs, preset, trials, u, space, sc = report_trials(sys.argv[1], names, fingers, {k: float(x) for k, x in var.items()})
    r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space, record_every=25)
    tr = r.info["trajectory"]; t = tr["time"]; i2 = np.argmin(abs(t - 2.0)); i3 = np.argmin(abs(t - 2.5))
    rel = tr["body_q"][..., :3] - tr["hand"]   # [n, D, O, T, 3]
    dz25 = (rel[i3, 0, :, :, 2] - rel[i2, 0, :, :, 2]) * 1e3
    print(var or "default", {o.name: (int(r.shake[0, k].sum()), float(np.median(dz25[k]).round(1))) for k, o in enumerate(objs)})
