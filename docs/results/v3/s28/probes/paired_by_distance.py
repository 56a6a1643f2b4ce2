"""Ad-hoc (session 28): the paired AUC (within-scenario ordering of designs, ``wgripper.learn.train.paired_auc``) as a
function of how far apart the two designs of a pair lie, beside how far apart CMA-ES's candidates lie.

    python docs/results/v3/s28/probes/paired_by_distance.py --data runs/gen35/data_lf0 \
        --models runs/gen35/lf0_gen runs/gen35/lf0_gen_pair --es-run runs/s23/adversarial-es-s0 --out FILE.json

Distances are L2 in the dataset's design column (both fingers, normalised units). For each model and label, every
pair of rows of one scenario whose labels differ is scored 1 / 0.5 / 0 (right / tie / wrong) and binned by the
pair's distance; each bin's share, its pair count and a 95% interval that resamples objects; LABEL_near pools the
pairs closer than ``train.NEAR_PAIR`` (1.0). --es-run: the
distances between the population's candidates within each generation of that run's trial logs (median, quartiles).
"""
import argparse
import json
from pathlib import Path

import numpy as np

from wgripper.gripper.io import load_design
from wgripper.learn.data import load_columns
from wgripper.learn.train import NEAR_PAIR, Batches, load_model, predict, scenario_groups, split_indices

EDGES = [0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 100.0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", required=True)
    ap.add_argument("--models", nargs="+", required=True)
    ap.add_argument("--split", default="new_object")
    ap.add_argument("--es-run", default=None)
    ap.add_argument("--popsize", type=int, default=16)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    data = load_columns(args.data)
    batches = Batches(data)
    design = np.asarray(data["design"], dtype=np.float64)
    out = {"data": args.data, "split": args.split, "edges": EDGES, "models": {}}
    rng = np.random.default_rng(0)
    for folder in args.models:
        model, cfg = load_model(folder)
        idx = split_indices(data, cfg.val_fraction, cfg.seed)[args.split]
        p = predict(model, batches, idx)
        keys, objects = batches.scenario[idx], np.asarray(data["object_id"])[idx]
        res = {}
        for j, label in enumerate(("grasp", "shake")):
            y = batches.y[idx, j].numpy() > 0.5
            # per (object, bin): score sum, pair count
            score, count = {}, {}
            for g in scenario_groups(keys, np.arange(len(keys))):
                pos, neg = g[y[g]], g[~y[g]]
                if not (len(pos) and len(neg)):
                    continue
                diff = p[pos, j][:, None] - p[neg, j][None, :]
                s = (diff > 0) + 0.5 * (diff == 0)
                dist = np.linalg.norm(design[idx[pos]][:, None, :] - design[idx[neg]][None, :, :], axis=-1)
                b = np.clip(np.digitize(dist, EDGES) - 1, 0, len(EDGES) - 2)
                o = int(objects[g[0]])
                for k in range(len(EDGES) - 1):
                    m = b == k
                    if m.any():
                        score[(o, k)] = score.get((o, k), 0.0) + float(s[m].sum())
                        count[(o, k)] = count.get((o, k), 0) + int(m.sum())
            objs = sorted({o for o, _ in count})
            bins = []
            for k in range(len(EDGES) - 1):
                S = np.array([score.get((o, k), 0.0) for o in objs])
                C = np.array([count.get((o, k), 0) for o in objs])
                if C.sum() == 0:
                    bins.append({"bin": [EDGES[k], EDGES[k + 1]], "pairs": 0})
                    continue
                draws = rng.integers(0, len(objs), (2000, len(objs)))
                boot = S[draws].sum(1) / np.maximum(C[draws].sum(1), 1)
                bins.append({"bin": [EDGES[k], EDGES[k + 1]], "pairs": int(C.sum()), "objects": int((C > 0).sum()),
                             "paired_auc": float(S.sum() / C.sum()),
                             "ci": [float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))]})
            # and the pairs closer than train.NEAR_PAIR (the first bins), pooled
            near = [k for k in range(len(EDGES) - 1) if EDGES[k + 1] <= NEAR_PAIR]
            S = np.array([sum(score.get((o, k), 0.0) for k in near) for o in objs])
            C = np.array([sum(count.get((o, k), 0) for k in near) for o in objs])
            draws = rng.integers(0, len(objs), (2000, len(objs)))
            boot = S[draws].sum(1) / np.maximum(C[draws].sum(1), 1)
            res[label] = bins
            res[label + "_near"] = {"below": NEAR_PAIR, "pairs": int(C.sum()), "objects": int((C > 0).sum()),
                                    "paired_auc": float(S.sum() / max(C.sum(), 1)),
                                    "ci": [float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))]}
        out["models"][folder] = res
        print(folder, json.dumps({lab: res[lab + "_near"] for lab in ("grasp", "shake")}), flush=True)
    if args.es_run:
        run = Path(args.es_run)
        space = load_design(run)[1]
        dists = []
        for f in sorted((run / "trials").glob("gen_*.npz")):
            with np.load(f, allow_pickle=False) as z:
                di, des = z["design_index"], z["design"]
            u = np.stack([space.expand(des[np.nonzero(di == j)[0][0]]) for j in range(args.popsize)]).astype(np.float64)
            d = np.linalg.norm(u[:, None] - u[None], axis=-1)[np.triu_indices(args.popsize, 1)]
            dists.append(d)
        d = np.concatenate(dists)
        out["es_population_distance"] = {"run": str(run), "median": float(np.median(d)),
                                         "quartiles": [float(np.percentile(d, 25)), float(np.percentile(d, 75))],
                                         "max": float(d.max())}
        # the pool's own pair distances within a scenario, for comparison
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(json.dumps(out.get("es_population_distance")))


if __name__ == "__main__":
    main()
