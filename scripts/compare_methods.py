"""Method A against method B on the same held-out trials, in both engines, with intervals over objects.

    python scripts/compare_methods.py runs/fig2h adversarial es-gen es-6 --seeds 0,1,2

Reads OUT/<dataset>-<method>-s<seed>/crosscheck.json of both methods (written by
``reproduce_fig2.py --mujoco``): for one seed both runs' designs were replayed on the same trials (the
same test objects, poses and shakes: the held-out seed depends on the run seed only), so the per-trial
difference of their designed scores, (grasp + shake) / 2, is paired. Prints JSON: per seed, A's designed
score minus B's in wgripper and in MuJoCo, each with a 95% bootstrap interval over test objects (trials
nested); and all seeds together, each object's trials of every seed pooled, resampled by object.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ENGINES = ("wgripper", "mujoco")


def designed_scores(report: dict) -> tuple[list[str], dict[str, np.ndarray]]:
    """(object names, {engine: designed score [objects, trials]}) of a cross-check report."""
    names = [o["name"] for o in report["objects"]]
    T = int(report["trials_per_object"])
    out = {e: np.full((len(names), T), np.nan) for e in ENGINES}
    index = {n: i for i, n in enumerate(names)}
    for t in report["trials"]:
        for e in ENGINES:
            lab = t["designed"][e]
            out[e][index[t["object"]], t["trial"]] = (float(lab["grasp"]) + float(lab["shake"])) / 2
    if any(np.isnan(v).any() for v in out.values()):
        raise ValueError(f"{report.get('run', 'report')}: trials missing from the cross-check")
    return names, out


def paired(a: np.ndarray, b: np.ndarray, seed: int = 0) -> dict:
    from wgripper.stats import bootstrap_over_objects

    m, lo, hi = bootstrap_over_objects((a - b)[None], seed=seed)
    return {"difference": float(m[0]), "ci": [float(lo[0]), float(hi[0])]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", type=Path, help="the reproduce_fig2.py output folder")
    p.add_argument("dataset", help="dataset name as in the run folders (a folder of meshes by its last component)")
    p.add_argument("a", help="method A (es, cl, gen, es-gen, es-6)")
    p.add_argument("b", help="method B")
    p.add_argument("--seeds", default="0,1,2")
    args = p.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    per_seed, pooled = {}, {e: ([], []) for e in ENGINES}
    names0 = None
    for seed in seeds:
        runs = [args.out / f"{Path(args.dataset).name}-{m}-s{seed}" for m in (args.a, args.b)]
        reps = []
        for run in runs:
            path = run / "crosscheck.json"
            if not path.is_file():
                p.error(f"{path} does not exist (run reproduce_fig2.py --mujoco for it first)")
            reps.append(json.loads(path.read_text()))
        if reps[0]["seed"] != reps[1]["seed"] or reps[0]["trials_per_object"] != reps[1]["trials_per_object"]:
            p.error(f"seed {seed}: the two runs were replayed on different trials ({runs[0]}, {runs[1]})")
        (na, sa), (nb, sb) = designed_scores(reps[0]), designed_scores(reps[1])
        if na != nb or (names0 is not None and na != names0):
            p.error(f"seed {seed}: the runs' test objects differ")
        names0 = na
        per_seed[seed] = {e: {"a": float(sa[e].mean()), "b": float(sb[e].mean()), **paired(sa[e], sb[e], seed)}
                          for e in ENGINES}
        for e in ENGINES:
            pooled[e][0].append(sa[e])
            pooled[e][1].append(sb[e])
    report = {
        "a": args.a, "b": args.b, "dataset": args.dataset, "seeds": seeds, "objects": len(names0),
        "per_seed": per_seed,
        "all_seeds": {e: paired(np.concatenate(pooled[e][0], 1), np.concatenate(pooled[e][1], 1)) for e in ENGINES},
        "interval": "95% bootstrap over test objects, trials (and, pooled, seeds) nested",
    }
    json.dump(report, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
