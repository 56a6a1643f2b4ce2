"""wgripper SimConfig variants on the trials of the v3.3 xboxes design: shake and sink in the hand.
    python wgvar.py 024,049 designed "contact_stiffness=1e5;friction_ratio=1.0" [RUN]"""
import sys, dataclasses
import numpy as np
from pathlib import Path
from wgripper.validate.crosscheck import run_replay
from wgripper.sim.scenario import make_scenario
from wgripper.sim.trials import run_trials
from wgripper.util import quiet_warp
quiet_warp()
run = Path(sys.argv[4] if len(sys.argv) > 4 else str(Path(__file__).resolve().parents[5] / "docs/results/v3/refstep/runs/xboxes-es-s0"))
cfg, u, space, objs, seed, D = run_replay(run, 8)
names = sys.argv[1].split(",")
if names != ["all"]:
    objs = [o for o in objs if o.name.split("/")[-1] in names]
preset = cfg.protocol()
if sys.argv[2] == "flat":
    u = space.neutral
scen = make_scenario(objs, 8, preset.trial, D, seed)
for v in sys.argv[3].split(";"):
    kw = {}
    for kv in filter(None, v.split(",")):
        k, val = kv.split("=")
        kw[k] = float(val)
    p = dataclasses.replace(preset, sim=dataclasses.replace(preset.sim, **kw))
    wg = run_trials(u[None], objs, 8, D, p, seed=seed, design_space=space, scenario=scen, record_every=10)
    tr = wg.info["trajectory"]; t = tr["time"]
    rel = tr["body_q"][:, 0, ..., :3] - tr["hand"][:, 0]
    i0 = int(np.argmin(np.abs(t - 2.0)))
    dz = (rel[-1, ..., 2] - rel[i0, ..., 2]) * 1e3
    print(f"{v or 'base':40s} grasp {wg.grasp.mean():.3f} shake {wg.shake.mean():.3f} dz median {np.median(dz):.1f} nonfinite {int(wg.nonfinite.sum())}")
    for i, o in enumerate(objs[:6]):
        print("     ", o.name, wg.shake[0, i].astype(int).tolist(), np.round(dz[i]).astype(int).tolist())
