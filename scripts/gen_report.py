"""GEN against its baselines on one dataset: trains GEN and DeepSets, adds the base rate; prints JSON.

    python scripts/gen_report.py --data runs/gen/data2 --out runs/gen/report3 --epochs 12

Writes OUT/report.json and OUT/report.md with accuracy, balanced accuracy, ROC AUC and calibration
error (ECE) for grasp and shake on the new-gripper and new-object splits, and the training time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from datetime import datetime, timezone
from pathlib import Path


def main(argv=None) -> int:
    from wgripper.learn.data import load_columns, read_meta
    from wgripper.learn.train import Batches, TrainConfig, base_rate_report, split_indices, train
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--epochs", type=int, default=12)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-mirror", dest="mirror", action="store_false", help="no x-mirror augmentation (both models)")
    p.add_argument("--no-point-pool", dest="point_pool", action="store_false",
                   help="GEN without the pooled point encodings in its read-out")
    args = p.parse_args(argv)
    quiet_warp()
    out = Path(args.out)
    rows = {}
    times = {}
    for model in ("gen", "deepsets"):
        t0 = time.time()
        rep = train(TrainConfig(model=model, epochs=args.epochs, seed=args.seed, mirror=args.mirror,
                                point_pool=args.point_pool), args.data,
                    out / model)
        rows[model] = rep["metrics"]
        times[model] = {"wall_s": time.time() - t0, "train_rows": rep["train_rows"]}
    data = load_columns(args.data)
    splits = split_indices(data, TrainConfig().val_fraction, args.seed)
    rows["base_rate"] = base_rate_report(Batches(data), splits)
    meta = read_meta(args.data)
    result = {"command": " ".join(["python", "scripts/gen_report.py"] + (argv if argv is not None else sys.argv[1:])),
              "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "dataset_rows": meta["rows"],
              "designs": len(meta["designs"]), "objects": len(meta["objects"]), "times": times, "metrics": rows}
    write_json(out / "report.json", result)
    lines = ["| split | label | model | accuracy | balanced acc. | AUC | ECE |", "|---|---|---|---|---|---|---|"]
    for split in ("new_gripper", "new_object"):
        for label in ("grasp", "shake"):
            for model in ("gen", "deepsets", "base_rate"):
                m = rows[model][split][label]
                lines.append(f"| {split} | {label} | {model} | {m['accuracy']:.3f} | {m['balanced_accuracy']:.3f} | "
                             f"{m['auc']:.3f} | {m['ece']:.3f} |")
    (out / "report.md").write_text("\n".join(lines) + "\n")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
