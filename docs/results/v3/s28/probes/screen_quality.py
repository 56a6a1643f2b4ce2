"""Ad-hoc (session 28): how well a model would screen CMA-ES candidates, offline, on a plain ES run's own trial logs.

For every generation of RUN (a design run with trials/gen_*.npz), the population's candidates (design_index below
the population size; the mean and incumbent are left out) are scored by each model as `--method es-gen` scores them
(``Surrogate.score``: the mean predicted (grasp + shake) / 2 over the clouds of 16 training objects in 2 protocol
poses at D, ``training_clouds`` with es-gen's seed), and also on the generation's own rows (the clouds of the objects
and poses the candidates were simulated on: the paired setting of ``paired_auc``), and "adapted": on the training
clouds after es-gen's online fit, emulated on this run's log (after every 10th generation the model is fitted to the
last 2,048 logged trials, ``Surrogate.adapt`` with es-gen's steps and rate; a fresh copy of the model per run). Against each candidate's simulated
score (its 32 trials), per generation:
- spearman: rank correlation of predicted and simulated scores over the population;
- top_overlap: how many of the model's KEEP best are among the simulator's KEEP best (random screening: KEEP^2/16);
- kept_best_gap: the best simulated score among the model's KEEP minus the population's best (0 = nothing lost).
Means over generations, with 95% bootstrap intervals over generations, and the random screen's expectation.

    python docs/results/v3/s28/probes/screen_quality.py RUN --models NAME=DIR ... --out FILE.json
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from wgripper.config import get_preset
from wgripper.gripper.io import load_design
from wgripper.learn.data import resolve_objects
from wgripper.learn.points import posed_cloud
from wgripper.search.design_run import ADAPT_ROWS, DesignRunConfig, run_objects
from wgripper.search.surrogate import Surrogate, load_ensemble, merge_rows, training_clouds

KEEP = 6


def spearman(a, b):
    from scipy.stats import rankdata  # average ranks: simulated scores tie
    ra, rb = rankdata(a), rankdata(b)
    if ra.std() == 0 or rb.std() == 0:
        return np.nan
    return float(np.corrcoef(ra, rb)[0, 1])


def boot(x, n=2000, seed=0):
    x = np.asarray([v for v in x if np.isfinite(v)])
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), (n, len(x)))].mean(1)
    return [float(x.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--models", nargs="*", default=[], help="NAME=MODEL_DIR (none: the random screen's figures only)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--merge-log", default=None, help="take models' results from the NAME {json} lines of an earlier run's log")
    ap.add_argument("--popsize", type=int, default=16)
    args = ap.parse_args()
    run = Path(args.run)
    cfg = DesignRunConfig.from_toml(run / "config.toml")
    space = load_design(run)[1]
    preset = get_preset(cfg.preset)
    D = float(cfg.curriculum.target)
    seed = int(cfg.seed)
    train, _ = run_objects(cfg)
    sur_cfg = cfg.surrogate
    clouds, _ = training_clouds(train, sur_cfg, preset, D, seed + 41)
    files = sorted((run / "trials").glob("gen_*.npz"))
    gens, logged = [], []
    cache = {}
    for f in files:
        with np.load(f, allow_pickle=False) as z:
            cols = {k: z[k] for k in z.files}
        idx = cols["design_index"]
        sim, designs, own = [], [], None
        for j in range(args.popsize):
            rows = np.nonzero(idx == j)[0]
            sim.append(float(((cols["grasp"][rows].astype(float) + cols["shake"][rows].astype(float)) / 2).mean()))
            designs.append(cols["design"][rows[0]].astype(np.float64))
            if own is None:
                objs = resolve_objects(cols["object_name"][rows], cache)
                own = np.stack([posed_cloud(o, cols["position"][i], cols["quat"][i], cols["grasp_z"][i], 128, seed=int(i))
                                for i, o in zip(rows, objs)])
        gens.append((np.array(sim), np.stack(designs), own))
        # es-gen's online rows: every simulated trial of the generation (all its designs)
        cl = {}
        rows = {k: [] for k in ("design", "object_points", "difficulty", "grasp", "shake")}
        names = resolve_objects(cols["object_name"], cache)
        for i in range(len(idx)):
            key = (str(cols["object_name"][i]), int(cols["trial"][i]))
            if key not in cl:
                cl[key] = posed_cloud(names[i], cols["position"][i], cols["quat"][i], cols["grasp_z"][i], 128, seed=i)
            rows["design"].append(space.expand(cols["design"][i]).astype(np.float32))
            rows["object_points"].append(cl[key])
            rows["difficulty"].append(float(cols["difficulty"][i]))
            rows["grasp"].append(bool(cols["grasp"][i]))
            rows["shake"].append(bool(cols["shake"][i]))
        logged.append({k: np.asarray(v) for k, v in rows.items()})
    out = {"run": str(run), "generations": len(gens), "keep": KEEP, "popsize": args.popsize,
           "random_top_overlap": KEEP * KEEP / args.popsize, "models": {}}
    rng = np.random.default_rng(0)
    rand_gap = []
    for sim, _, _ in gens:
        picks = [sim[rng.permutation(len(sim))[:KEEP]].max() - sim.max() for _ in range(200)]
        rand_gap.append(float(np.mean(picks)))
    out["random_kept_best_gap"] = boot(rand_gap)
    for spec in args.models:
        name, path = spec.split("=", 1)
        models, _ = load_ensemble(path)
        res = {}
        for setting in ("training_clouds", "own_rows", "adapted"):
            sp, ov, gap = [], [], []
            sur = None
            if setting == "adapted":
                models, _ = load_ensemble(path)  # a fresh copy to fit
            for g, (sim, designs, own) in enumerate(gens):
                c = own if setting == "own_rows" else clouds
                if sur is None or setting == "own_rows":
                    sur = Surrogate(models, c, D, space, penalty=sur_cfg.penalty)
                if setting == "adapted" and g > 0 and g % sur_cfg.adapt_every == 0:
                    recent = merge_rows(None, logged[max(0, g - 8)], None)
                    for lg in logged[max(0, g - 8) + 1:g]:
                        recent = merge_rows(recent, lg, ADAPT_ROWS)
                    sur.adapt(recent, sur_cfg.adapt_steps, sur_cfg.adapt_lr, seed=g)
                pred, _ = sur.score(designs)
                sp.append(spearman(pred, sim))
                top_m = set(np.argsort(-pred, kind="stable")[:KEEP].tolist())
                top_s = set(np.argsort(-sim, kind="stable")[:KEEP].tolist())
                ov.append(len(top_m & top_s))
                gap.append(float(sim[list(top_m)].max() - sim.max()))
            res[setting] = {"spearman": boot(sp), "top_overlap": boot(ov), "kept_best_gap": boot(gap)}
        out["models"][name] = res
        print(name, json.dumps(res), file=sys.stderr, flush=True)
    if args.merge_log:
        for line in Path(args.merge_log).read_text().splitlines():
            name, _, rest = line.partition(" ")
            if rest.startswith("{") and name not in out["models"]:
                out["models"][name] = json.loads(rest)
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    torch.set_num_threads(1)
    main()
