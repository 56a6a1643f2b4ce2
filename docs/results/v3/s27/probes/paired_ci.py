"""Paired AUC of two models on the same rows, and their difference, with 95% intervals that resample objects.

    python docs/results/v3/s27/probes/paired_ci.py --data runs/gen35/data_lf0 --a runs/gen35/lf0_gen \
        --b runs/gen35/lf0_gen_pair --split new_object --out paired_lf0_new_object.json

For each label, every pair of rows of one scenario (``wgripper.learn.train.scenario_keys``) whose labels differ
is scored 1 / 0.5 / 0 by whether a model orders it right / ties / wrong; the paired AUC is the share. Pairs are
summed per object and the objects resampled (2,000 draws) for the intervals of each model's paired AUC and of
B minus A on the same pairs.
"""
import argparse
import json
from pathlib import Path

import numpy as np

from wgripper.learn.data import load_columns
from wgripper.learn.train import Batches, load_model, predict, scenario_groups, split_indices


def pair_scores(keys, objects, y, p):
    """Per object: (sum of pair scores, pairs) over the pairs of its scenarios whose labels differ."""
    score, count = {}, {}
    y = y.astype(bool)
    for g in scenario_groups(keys, np.arange(len(keys))):
        pos, neg = g[y[g]], g[~y[g]]
        if len(pos) and len(neg):
            diff = p[pos][:, None] - p[neg][None, :]
            o = int(objects[g[0]])
            score[o] = score.get(o, 0.0) + float((diff > 0).sum() + 0.5 * (diff == 0).sum())
            count[o] = count.get(o, 0) + diff.size
    return score, count


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True)
    ap.add_argument("--a", required=True)
    ap.add_argument("--b", required=True)
    ap.add_argument("--split", default="new_object")
    ap.add_argument("--draws", type=int, default=2000)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    data = load_columns(args.data)
    batches = Batches(data)
    out = {"data": args.data, "a": args.a, "b": args.b, "split": args.split}
    preds = {}
    for name, folder in (("a", args.a), ("b", args.b)):
        model, cfg = load_model(folder)
        idx = split_indices(data, cfg.val_fraction, cfg.seed)[args.split]
        preds[name] = (idx, predict(model, batches, idx))
    assert np.array_equal(preds["a"][0], preds["b"][0])
    idx = preds["a"][0]
    keys, objects = batches.scenario[idx], data["object_id"][idx]
    rng = np.random.default_rng(0)
    for j, label in enumerate(("grasp", "shake")):
        y = batches.y[idx, j].numpy()
        sa, ca = pair_scores(keys, objects, y, preds["a"][1][:, j])
        sb, _ = pair_scores(keys, objects, y, preds["b"][1][:, j])
        objs = sorted(ca)
        A = np.array([sa[o] for o in objs])
        B = np.array([sb[o] for o in objs])
        N = np.array([ca[o] for o in objs], dtype=float)
        draws = rng.integers(0, len(objs), size=(args.draws, len(objs)))
        ra, rb = A[draws].sum(1) / N[draws].sum(1), B[draws].sum(1) / N[draws].sum(1)
        ci = lambda v: [float(np.percentile(v, 2.5)), float(np.percentile(v, 97.5))]  # noqa: E731
        out[label] = {"pairs": int(N.sum()), "objects": len(objs),
                      "a": float(A.sum() / N.sum()), "a_ci": ci(ra),
                      "b": float(B.sum() / N.sum()), "b_ci": ci(rb),
                      "b_minus_a": float((B.sum() - A.sum()) / N.sum()), "b_minus_a_ci": ci(rb - ra)}
    text = json.dumps(out, indent=1)
    if args.out:
        Path(args.out).write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
