"""Models trained over seeds, side by side: mean and spread of each metric of their reports; prints JSON.

    python scripts/gen_seeds.py gen=runs/gen3/lf0_gen,runs/gen3/lf1_gen,runs/gen3/lf2_gen \
        deepsets=runs/gen3/lf0_deepsets,runs/gen3/lf1_deepsets,runs/gen3/lf2_deepsets --out table.json

Each NAME=DIR,DIR,... names a model and the folders of its seeds (``wgripper gen train``, each with its
``report.json``; a seed may be trained on its own split of the data, e.g. ``wgripper gen resplit --seed S``).
For every split (new_gripper, new_object) and label (grasp, shake): accuracy, balanced accuracy, ROC AUC and
ECE as mean, min, max and per seed, the positive rate (the base rate's accuracy is max(rate, 1 - rate)),
and the training wall time; where the reports have it (models trained since 2026-12-24), the ranking
within scenarios (``paired_auc``: of the pairs of designs on one object, pose and shake whose labels
differ, the share the model orders right; 0.5 is nothing known of which fingers help), and since session 28 the
same over the pairs whose designs lie closer than ``train.NEAR_PAIR`` (about a CMA-ES population's spread:
``paired_auc_near``). With --markdown, also the table as Markdown.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

METRICS = ("accuracy", "balanced_accuracy", "auc", "ece")
SPLITS = ("new_gripper", "new_object")


def spread(values: list[float]) -> dict:
    return {"mean": sum(values) / len(values), "min": min(values), "max": max(values), "per_seed": values}


def table(models: dict[str, list[Path]]) -> dict:
    out = {}
    for name, dirs in models.items():
        reports = []
        for d in dirs:
            path = Path(d) / "report.json"
            if not path.is_file():
                raise FileNotFoundError(f"{name}: {path} does not exist (train the model with 'wgripper gen train')")
            reports.append(json.loads(path.read_text()))
        row = {"seeds": [r["config"]["seed"] for r in reports], "folders": [str(d) for d in dirs],
               "wall_s": spread([r["wall_s"] for r in reports])}
        for split in SPLITS:
            for label in ("grasp", "shake"):
                cell = {m: spread([r["metrics"][split][label][m] for r in reports]) for m in METRICS}
                if all("paired_auc" in r["metrics"][split][label] for r in reports):
                    cell["paired_auc"] = spread([r["metrics"][split][label]["paired_auc"] for r in reports])
                    cell["pairs"] = [r["metrics"][split][label]["pairs"] for r in reports]
                if all(r["metrics"][split][label].get("pairs_near") for r in reports):
                    cell["paired_auc_near"] = spread([r["metrics"][split][label]["paired_auc_near"] for r in reports])
                    cell["pairs_near"] = [r["metrics"][split][label]["pairs_near"] for r in reports]
                cell["positive_rate"] = spread([r["metrics"][split][label]["positive_rate"] for r in reports])
                cell["n"] = [r["metrics"][split][label]["n"] for r in reports]
                row[f"{split}/{label}"] = cell
        out[name] = row
    return out


def markdown(t: dict) -> str:
    lines = ["| split / label | model | accuracy | balanced accuracy | AUC | ECE | positive rate | paired AUC (pairs) "
             "| near pairs (pairs) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for split in SPLITS:
        for label in ("grasp", "shake"):
            for name, row in t.items():
                c = row[f"{split}/{label}"]
                f = [f"{c[m]['mean']:.3f} [{c[m]['min']:.3f}, {c[m]['max']:.3f}]" for m in METRICS]
                rate = c["positive_rate"]
                pa = c.get("paired_auc")
                pair = "" if pa is None else (f"{pa['mean']:.3f} [{pa['min']:.3f}, {pa['max']:.3f}] "
                                              f"({min(c['pairs'])}-{max(c['pairs'])})")
                pn = c.get("paired_auc_near")
                near = "" if pn is None else (f"{pn['mean']:.3f} [{pn['min']:.3f}, {pn['max']:.3f}] "
                                              f"({min(c['pairs_near'])}-{max(c['pairs_near'])})")
                lines.append(f"| {split} / {label} | {name} | {' | '.join(f)} | {rate['min']:.2f}-{rate['max']:.2f} "
                             f"| {pair} | {near} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("models", nargs="+", help="NAME=DIR,DIR,... (a model and the folders of its seeds)")
    p.add_argument("--out", default=None, help="also write the JSON here")
    p.add_argument("--markdown", action="store_true", help="also print the table as Markdown (on stderr)")
    args = p.parse_args(argv)
    models = {}
    for spec in args.models:
        name, _, dirs = spec.partition("=")
        if not name or not dirs:
            p.error(f"expected NAME=DIR,DIR,..., got {spec!r}")
        models[name] = [Path(d) for d in dirs.split(",") if d]
    try:
        t = table(models)
    except (FileNotFoundError, KeyError) as exc:
        p.error(str(exc))
    if args.out:
        from wgripper.util import write_json

        write_json(args.out, t)
    json.dump(t, sys.stdout, indent=1)
    print()
    if args.markdown:
        print(markdown(t), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
