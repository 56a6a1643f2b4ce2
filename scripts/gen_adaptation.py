"""Adapting a trained GEN's node positions (weights frozen) to a shifted physics setting; prints JSON.

    python scripts/gen_adaptation.py --model runs/gen/report/gen --data runs/gen/data \
        --physics grip_force=6 --adapt-rows 300

Simulates the dataset's known grippers on its training objects under the shifted physics (new poses),
adapts on ADAPT_ROWS of those trials and reports accuracy, balanced accuracy and AUC on the rest
before and after.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime, timezone
from pathlib import Path


def main(argv=None) -> int:
    import numpy as np

    from wgripper.learn.cli import parse_physics
    from wgripper.learn.data import DatasetConfig, generate_dataset, load_columns, read_meta
    from wgripper.learn.real import fine_tune_decoder
    from wgripper.learn.train import Batches, adapt_nodes, load_model, metrics, predict
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True)
    p.add_argument("--data", required=True, help="the dataset the model was trained on (for its designs, objects)")
    p.add_argument("--physics", default="grip_force=6")
    p.add_argument("--designs", type=int, default=12, help="known grippers simulated in the shifted setting")
    p.add_argument("--adapt-rows", type=int, default=300)
    p.add_argument("--steps", type=int, default=100, help="node-position steps")
    p.add_argument("--lr", type=float, default=1e-3, help="node-position learning rate")
    p.add_argument("--decoder-steps", type=int, default=100, help="decoder-only steps after the nodes")
    p.add_argument("--out", default=None)
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args(argv)
    quiet_warp()
    meta = read_meta(args.data)
    known = [i for i in range(len(meta["designs"])) if i not in set(meta["new_designs"])][: args.designs]
    cfg = meta["config"]
    shifted_dir = Path(args.out or Path(args.model) / "shifted") / "data"
    dcfg = DatasetConfig(families=tuple(cfg["families"]), designs=len(meta["designs"]),
                         objects_per_family=cfg.get("objects_per_family", 100), seed=cfg["seed"],
                         overrides=parse_physics(args.physics), design_list=tuple(known))
    generate_dataset(dcfg, shifted_dir)
    data = load_columns(shifted_dir)
    batches = Batches(data)
    rng = np.random.default_rng(args.seed)
    rows = rng.permutation(len(data["grasp"]))
    adapt, held = rows[: args.adapt_rows], rows[args.adapt_rows:]
    model, _ = load_model(args.model)

    def score():
        pr = predict(model, batches, held)
        y = batches.y[held].numpy()
        return {k: metrics(y[:, j], pr[:, j]) for j, k in enumerate(("grasp", "shake"))}

    before = score()
    losses = adapt_nodes(model, batches, adapt, steps=args.steps, lr=args.lr)
    after = score()
    # Then a small part of the weights: the decoder only, on the same rows (nodes as adapted).
    fine_tune_decoder(model, batches, adapt, args.decoder_steps, 3e-4)
    after_decoder = score()
    # For comparison: the decoder alone, nodes untouched.
    model, _ = load_model(args.model)
    fine_tune_decoder(model, batches, adapt, args.decoder_steps, 3e-4)
    decoder_only = score()
    result = {"command": " ".join(["python", "scripts/gen_adaptation.py"] + (argv if argv is not None else sys.argv[1:])),
              "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "physics": args.physics,
              "adapt_rows": int(len(adapt)), "held_out_rows": int(len(held)), "steps": args.steps, "lr": args.lr,
              "decoder_steps": args.decoder_steps, "loss_first": losses[0], "loss_last": float(np.mean(losses[-10:])),
              "before": before, "after": after, "after_nodes_then_decoder": after_decoder,
              "decoder_only": decoder_only}
    write_json(shifted_dir.parent / "adaptation.json", result)
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
