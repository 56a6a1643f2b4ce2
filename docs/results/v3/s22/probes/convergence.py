"""Ad-hoc (session 22): how far wgripper's labels move when its sampling resolution changes, beside a 0.1 mm
nudge, and what each resolution does to its agreement with the references' consensus.

Each VARIANT is a ``s19/probes/wg_consensus.py`` output (2 ms) over the same three-engine rows; the first is the
defaults'. For each variant the table gives: the share of shake and grasp labels equal to those of the variant
named in its ``~`` (the resolution it refines; default: the first), its agreement with the consensus (the trials
MuJoCo and Bullet label alike) and its difference from the first's, with a 95% bootstrap interval over objects
(an object is one cluster across rows), its shake success per (dataset, D, fingers) beside MuJoCo's and Bullet's,
and per set the share of its shake labels that differ from its ``~`` variant's.

    python docs/results/v3/s22/probes/convergence.py NAME=FILE.jsonl[~OTHER] [NAME=FILE.jsonl[~OTHER] ...] [--json OUT]
"""
import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np


def load(path):
    return {r["row"]: r for r in map(json.loads, Path(path).read_text().splitlines()) if r}


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("variants", nargs="+")
    p.add_argument("--json", type=Path)
    p.add_argument("--draws", type=int, default=10000)
    a = p.parse_args()
    specs = []
    for v in a.variants:
        name, rest = v.split("=", 1)
        path, _, other = rest.partition("~")
        specs.append((name, path, other))
    runs = {name: load(path) for name, path, _ in specs}
    base_name = specs[0][0]
    rows = sorted(set.intersection(*(set(r) for r in runs.values())))
    ref = {}
    clusters = defaultdict(lambda: defaultdict(lambda: np.zeros(2)))  # variant -> object -> [consensus, right]
    rates = defaultdict(lambda: defaultdict(lambda: np.zeros(2)))     # set -> engine/variant -> [held, trials]
    moved = defaultdict(lambda: defaultdict(lambda: np.zeros(2)))     # set -> variant -> [labels moved, trials]
    against = {name: other or specs[0][0] for name, _, other in specs}
    for k in rows:
        row = json.loads(Path(k).read_text())
        rep = json.loads(Path(row["report"]).read_text())
        n = len(row["objects"])
        mj = np.array(row["labels"]["mujoco"]["shake"], bool).reshape(n, -1)
        bt = np.array(row["labels"]["bullet"]["shake"], bool).reshape(n, -1)
        cons = mj == bt
        key = f"{rep['dataset']} D={row['difficulty']:g} {row['fingers']}"
        rates[key]["mujoco"] += [mj.sum(), mj.size]
        rates[key]["bullet"] += [bt.sum(), bt.size]
        for name, r in runs.items():
            lab = np.array(r[k]["dt"]["0.002"]["labels"], bool).reshape(n, -1)
            rates[key][name] += [lab.sum(), lab.size]
            other = np.array(runs[against[name]][k]["dt"]["0.002"]["labels"], bool).reshape(n, -1)
            moved[key][name] += [(lab != other).sum(), lab.size]
            for o, obj in enumerate(row["objects"]):
                clusters[name][(rep["dataset"], obj)] += [cons[o].sum(), ((lab[o] == mj[o]) & cons[o]).sum()]
    out = {"rows": len(rows), "variants": {}}
    objects = sorted(clusters[base_name])
    idx = np.random.default_rng(0).integers(0, len(objects), size=(a.draws, len(objects)))
    base_arr = np.array([clusters[base_name][o] for o in objects])
    for name, path, other in specs:
        other = other or base_name
        same = np.zeros(2)
        total = 0
        for k in rows:
            for j, field in enumerate(("labels", "grasp_labels")):
                x = np.array(runs[name][k]["dt"]["0.002"][field])
                y = np.array(runs[other][k]["dt"]["0.002"][field])
                same[j] += (x == y).sum()
            total += len(runs[name][k]["dt"]["0.002"]["labels"])
        arr = np.array([clusters[name][o] for o in objects])
        s_b, s_v = base_arr[idx].sum(1), arr[idx].sum(1)
        diff = (s_v[:, 1] - s_b[:, 1]) / s_b[:, 0]
        out["variants"][name] = {
            "file": path, "against": other, "shake_same": round(same[0] / total, 3), "grasp_same": round(same[1] / total, 3),
            "consensus_agreement": round(arr[:, 1].sum() / arr[:, 0].sum(), 4),
            "difference": round((arr[:, 1].sum() - base_arr[:, 1].sum()) / base_arr[:, 0].sum(), 4),
            "ci95_over_objects": [round(float(x), 4) for x in np.percentile(diff, [2.5, 97.5])]}
    out["shake_success"] = {key: {e: round(v[0] / v[1], 3) for e, v in d.items()} for key, d in sorted(rates.items())}
    out["shake_labels_moved"] = {key: {e: round(v[0] / v[1], 3) for e, v in d.items()} for key, d in sorted(moved.items())}
    names = [s[0] for s in specs]
    print(f"{out['rows']} rows, {len(objects)} objects, {int(base_arr[:, 0].sum())} consensus trials\n")
    print("| variant | against | shake labels same | grasp labels same | agreement with consensus | difference [95% over objects] |")
    print("|---|---|---|---|---|---|")
    for name in names:
        v = out["variants"][name]
        lo, hi = v["ci95_over_objects"]
        print(f"| {name} | {v['against']} | {v['shake_same']:.3f} | {v['grasp_same']:.3f} | {v['consensus_agreement']:.3f} | "
              f"{v['difference']:+.3f} [{lo:+.3f}, {hi:+.3f}] |")
    print("\nshake success per set: MuJoCo, Bullet, " + ", ".join(names))
    for key, d in out["shake_success"].items():
        print(f"  {key:28s} {d['mujoco']:.2f} {d['bullet']:.2f} | " + " ".join(f"{d[n]:.2f}" for n in names))
    print("\nshare of shake labels that move against each variant's 'against', per set: " + ", ".join(names))
    for key, d in out["shake_labels_moved"].items():
        print(f"  {key:28s} " + " ".join(f"{d[n]:.3f}" for n in names))
    if a.json:
        a.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
