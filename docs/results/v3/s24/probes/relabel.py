"""Ad-hoc (session 24): a contact candidate's wgripper labels on three-engine cross-check reports (made with
--bullet) against the labels the reports store (the contact revision they were made under), scored against
MuJoCo and against the references' consensus (the trials where MuJoCo and Bullet give the same shake label),
with a 95% interval over objects for the paired difference (an object is one cluster across its flat and
designed rows).

    python docs/results/v3/s24/probes/relabel.py REPORT [...] --override KEY=VALUE [...] --out FILE.jsonl

One JSON line per (report, fingers) in FILE (rows already there are not rerun); the summary goes to stdout.
"""
import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, "scripts")
from replay_labels import report_inputs  # noqa: E402

from wgripper.config import parse_overrides  # noqa: E402
from wgripper.sim.trials import run_trials  # noqa: E402
from wgripper.util import quiet_warp  # noqa: E402


def stored(rep, fingers, engine, what="shake"):
    names = [o["name"] for o in rep["objects"]]
    out = np.zeros((len(names), rep["trials_per_object"]), bool)
    for t in rep["trials"]:
        out[names.index(t["object"]), t["trial"]] = t[fingers][engine][what]
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("reports", nargs="+", type=Path)
    p.add_argument("--override", action="append", default=[])
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args()
    over = parse_overrides(a.override)
    done = {}
    if a.out.exists():
        done = {(r["report"], r["fingers"]): r for r in map(json.loads, a.out.read_text().splitlines()) if r}
    quiet_warp()
    for path in a.reports:
        rep = json.loads(path.read_text())
        for fingers in ("flat", "designed"):
            if (str(path), fingers) in done:
                continue
            objs, preset, trials, sc, u, space = report_inputs(rep, fingers, {"dt": 0.002, **over})
            r = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space)
            row = {"report": str(path), "dataset": rep["dataset"], "fingers": fingers, "overrides": over,
                   "objects": [o.name for o in objs],
                   "variant": np.asarray(r.shake[0], bool).astype(int).tolist(),
                   "variant_grasp": np.asarray(r.grasp[0], bool).astype(int).tolist(),
                   "nonfinite": int(np.asarray(r.nonfinite).sum())}
            with a.out.open("a") as f:
                f.write(json.dumps(row) + "\n")
            done[(str(path), fingers)] = row
            print(f"{path.name} {fingers} done", file=sys.stderr, flush=True)
    clusters = defaultdict(lambda: np.zeros(6, int))  # trials, base=mj, var=mj, consensus, base=cons, var=cons
    cells = {}
    for (rp, fingers), row in sorted(done.items()):
        if Path(rp) not in a.reports and rp not in map(str, a.reports):
            continue
        rep = json.loads(Path(rp).read_text())
        base, var = stored(rep, fingers, "wgripper"), np.array(row["variant"], bool)
        mj, bt = stored(rep, fingers, "mujoco"), stored(rep, fingers, "bullet")
        cons = mj == bt
        cells[f"{rep['dataset']} {fingers} ({Path(rp).name})"] = {
            "vs_mujoco": [round(float((base == mj).mean()), 4), round(float((var == mj).mean()), 4)],
            "vs_consensus": [round(float((base == mj)[cons].mean()), 4), round(float((var == mj)[cons].mean()), 4)],
            "grasp_vs_mujoco": [round(float((stored(rep, fingers, "wgripper", "grasp") == stored(rep, fingers, "mujoco", "grasp")).mean()), 4),
                                round(float((np.array(row["variant_grasp"], bool) == stored(rep, fingers, "mujoco", "grasp")).mean()), 4)],
            "nonfinite": row["nonfinite"]}
        for o, name in enumerate(row["objects"]):
            c = cons[o]
            clusters[(rep["dataset"], name)] += [len(mj[o]), (base[o] == mj[o]).sum(), (var[o] == mj[o]).sum(), c.sum(),
                                                 (base[o] == mj[o])[c].sum(), (var[o] == mj[o])[c].sum()]
    arr = np.array(list(clusters.values()))
    tot = arr.sum(0)
    rng = np.random.default_rng(0)
    s = arr[rng.integers(0, len(arr), size=(10000, len(arr)))].sum(1)
    out = {"overrides": over, "cells (stored, variant)": cells, "objects": len(arr), "trials": int(tot[0]),
           "vs_mujoco": [round(tot[1] / tot[0], 4), round(tot[2] / tot[0], 4)],
           "vs_mujoco_difference_ci95": [round(float(x), 4) for x in np.percentile((s[:, 2] - s[:, 1]) / s[:, 0], [2.5, 97.5])],
           "consensus_trials": int(tot[3]), "vs_consensus": [round(tot[4] / tot[3], 4), round(tot[5] / tot[3], 4)],
           "vs_consensus_difference_ci95": [round(float(x), 4) for x in np.percentile((s[:, 5] - s[:, 4]) / s[:, 3], [2.5, 97.5])]}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
