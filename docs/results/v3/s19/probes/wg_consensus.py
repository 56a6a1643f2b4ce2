"""Ad-hoc probe (session 19; session 20 added --mujoco-geometry): wgripper at dt 2, 1 and 0.5 ms on the trials of
session 18's three-engine rows
(``docs/results/v3/s18/rows8``: each report's first 8 objects x 8 trials), scored against MuJoCo, Bullet and
the *consensus*: the trials on which both references give the same shake label.

    python docs/results/v3/s19/probes/wg_consensus.py ROW.json [ROW.json ...] --out FILE.jsonl

With --mujoco-geometry wgripper replays each object as the references simulate it (``mujoco_ref.as_simulated``:
the union of the convex hull or coacd parts MuJoCo and Bullet are both built from).

One JSON line per row (per-trial wgripper labels at each step included); rows already in FILE are skipped.
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, "scripts")
from replay_labels import report_inputs  # noqa: E402

from wgripper.sim.scenario import make_scenario  # noqa: E402
from wgripper.sim.trials import run_trials  # noqa: E402
from wgripper.util import quiet_warp  # noqa: E402
from wgripper.validate.mujoco_ref import nudge_scenario  # noqa: E402

DTS = (0.002, 0.001, 0.0005)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("rows", nargs="+", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--dts", default=",".join(str(d) for d in DTS))
    p.add_argument("--override", action="append", default=[], help="SimConfig/TrialConfig field=value (int or float)")
    p.add_argument("--nudge", type=float, default=0.0, help="move every pose by this much [m] and turn it 0.1 degrees")
    p.add_argument("--mujoco-geometry", action="store_true",
                   help="replay each object as the references simulate it (the union of its convex parts)")
    a = p.parse_args()
    dts = [float(x) for x in a.dts.split(",")]
    # An int where the value is one (session 22's sampling counts), a tuple of floats where it has commas
    # (sdf_spacing=0.000375,0.00075), else a float.
    def value(v: str):
        return int(v) if v.lstrip("-").isdigit() else tuple(map(float, v.split(","))) if "," in v else float(v)

    extra = {k: value(v) for k, v in (o.split("=") for o in a.override)}
    done = set()
    if a.out.exists():
        done = {json.loads(line)["row"] for line in a.out.read_text().splitlines() if line.strip()}
    quiet_warp()
    for path in a.rows:
        if str(path) in done:
            continue
        row = json.loads(path.read_text())
        rep = json.loads(Path(row["report"]).read_text())
        fingers = row["fingers"]
        mj = np.array(row["labels"]["mujoco"]["shake"], bool).ravel()
        bt = np.array(row["labels"]["bullet"]["shake"], bool).ravel()
        cons = mj == bt
        out = {"row": str(path), "fingers": fingers, "difficulty": row["difficulty"], "trials": int(mj.size),
               "consensus_trials": int(cons.sum()), "overrides": extra, "nudge_m": a.nudge, "mujoco_geometry": a.mujoco_geometry,
               "mujoco_shake": float(mj.mean()), "bullet_shake": float(bt.mean()), "dt": {}}
        for dt in dts:
            objs, preset, trials, _, u, space = report_inputs(rep, fingers, {"dt": dt, **extra}, a.mujoco_geometry)
            names = row["objects"]
            objs = [o for o in objs if o.name in names]
            assert [o.name for o in objs] == names, (names, [o.name for o in objs])
            sc = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
            if a.nudge > 0:
                sc = nudge_scenario(sc, a.nudge, 0.1)
            r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space)
            s = np.asarray(r.shake[0], bool).ravel()
            out["dt"][f"{dt:g}"] = {
                "shake": float(s.mean()), "vs_mujoco": float((s == mj).mean()), "vs_bullet": float((s == bt).mean()),
                "vs_consensus": float((s == mj)[cons].mean()) if cons.any() else None,
                "labels": s.astype(int).tolist(),
                "grasp_labels": np.asarray(r.grasp[0], bool).ravel().astype(int).tolist()}
        with a.out.open("a") as f:
            f.write(json.dumps(out) + "\n")
        d = out["dt"]
        print(path.name[:60], fingers, " ".join(f"{k}:{v['vs_consensus']:.3f}" for k, v in d.items()), flush=True)


if __name__ == "__main__":
    main()
