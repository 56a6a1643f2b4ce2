"""``wgripper gen``: datasets, training, evaluation and adaptation of the grasp-success models."""

from __future__ import annotations

import json
from pathlib import Path


def add_gen_parser(sub) -> None:
    from ..cli_common import HelpFormatter, add_device_argument

    fmt = HelpFormatter
    g = sub.add_parser("gen", help="Graph Element Network: dataset, train, eval, adapt", formatter_class=fmt)
    gsub = g.add_subparsers(dest="gen_command", required=True)

    d = gsub.add_parser("dataset", help="simulate (gripper, object) trials into a GEN dataset", formatter_class=fmt)
    d.add_argument("--out", required=True, help="dataset folder")
    d.add_argument("--families", default="bottles,mugs,chairs", help="object datasets pooled (comma-separated)")
    d.add_argument("--objects-per-family", type=int, default=100, help="objects taken from each family (the first ones)")
    d.add_argument("--designs", type=int, default=64, help="gripper designs in the pool")
    d.add_argument("--runs", nargs="*", default=[], help="design-run folders whose best designs seed the pool "
                   "(default: none)")
    d.add_argument("--logs-per-run", type=int, default=0, help="rows taken from each run's trial logs too")
    d.add_argument("--physics", default="", help="shifted physics, e.g. 'grip_force=6,mu=0.3' (default: none, "
                   "the design preset)")
    d.add_argument("--seed", type=int, default=0, help="seed of the design pool, the held-out designs and the trials")
    d.add_argument("--workers", type=int, default=2, help="worker processes (one core each)")
    _split_arguments(d)
    add_device_argument(d)
    d.set_defaults(func=cmd_dataset)

    rs = gsub.add_parser("resplit", formatter_class=fmt,
                         help="a dataset's rows again with the leak-free new-gripper split (nothing simulated)")
    rs.add_argument("--data", required=True, help="dataset folder (from 'wgripper gen dataset')")
    rs.add_argument("--out", required=True, help="new dataset folder")
    rs.add_argument("--fraction", type=float, default=0.2, help="share of distinct designs held out")
    rs.add_argument("--seed", type=int, default=0, help="seed of which design clusters are held out")
    _split_arguments(rs)
    rs.set_defaults(func=cmd_resplit)

    al = gsub.add_parser("add-logs", formatter_class=fmt,
                         help="a dataset's rows plus whole scenarios of design runs' trial logs (nothing simulated)")
    al.add_argument("--data", required=True, help="dataset folder (from 'wgripper gen dataset')")
    al.add_argument("--runs", nargs="+", required=True, help="design-run folders with trial logs (RUN/trials)")
    al.add_argument("--scenarios", type=int, default=200,
                    help="scenarios taken from each run: one generation's object, pose and shake, with every design "
                         "it simulated there, for the ranking loss (--pair-weight) and the paired AUC")
    al.add_argument("--seed", type=int, default=0, help="seed of which scenarios are taken")
    al.add_argument("--out", required=True, help="new dataset folder")
    al.set_defaults(func=cmd_add_logs)

    t = gsub.add_parser("train", help="train a GEN (or the DeepSets baseline)", formatter_class=fmt)
    t.add_argument("--data", required=True, help="dataset folder (from 'wgripper gen dataset')")
    t.add_argument("--out", required=True, help="model folder")
    t.add_argument("--model", default="gen", choices=["gen", "deepsets"], help="which model")
    t.add_argument("--epochs", type=int, default=12, help="passes over the training rows")
    t.add_argument("--hidden", type=int, default=64, help="width of every hidden layer and of the node states")
    t.add_argument("--seed", type=int, default=0, help="seed of the weights, validation split and batch order")
    t.add_argument("--pair-weight", type=float, default=0.0,
                   help="weight of the ranking loss within scenarios: which fingers do better on the same object, "
                   "pose and shake (0: off)")
    t.add_argument("--resume", action="store_true", help="continue from OUT/train_state.pt")
    t.add_argument("--no-mirror", dest="mirror", action="store_false",
                   help="train without the x-mirror augmentation (default: with it)")
    t.add_argument("--no-point-pool", dest="point_pool", action="store_false",
                   help="GEN: read out the mesh only, without the pooled point encodings (default: with them)")
    add_device_argument(t)
    t.set_defaults(func=cmd_train)

    e = gsub.add_parser("eval", help="metrics of a model on a dataset's splits, beside the base rate", formatter_class=fmt)
    e.add_argument("--model", required=True, help="model folder (from 'wgripper gen train' or 'gen adapt')")
    e.add_argument("--data", required=True, help="dataset folder")
    e.add_argument("--out", default=None, help="JSON path (default: MODEL/eval.json)")
    add_device_argument(e)
    e.set_defaults(func=cmd_eval)

    a = gsub.add_parser("adapt", help="adapt a GEN to real trials: node positions, then optionally the decoder",
                        formatter_class=fmt)
    a.add_argument("--model", required=True, help="trained model folder")
    a.add_argument("--real", required=True, help="real trial log (CSV, docs/refine.md)")
    a.add_argument("--out", required=True, help="adapted model folder")
    a.add_argument("--steps", type=int, default=100, help="node-position steps (weights frozen)")
    a.add_argument("--lr", type=float, default=1e-3, help="node-position learning rate")
    a.add_argument("--decoder-steps", type=int, default=0, help="then decoder-only steps (0 = nodes only)")
    a.add_argument("--holdout", type=float, default=0.25, help="share of log rows kept to report before/after")
    a.add_argument("--seed", type=int, default=0, help="seed of the hold-out split and the batches")
    add_device_argument(a)
    a.set_defaults(func=cmd_adapt)


def parse_physics(text: str) -> tuple[tuple[str, float], ...]:
    out = []
    for part in [p for p in text.split(",") if p.strip()]:
        if "=" not in part:
            raise ValueError(f"--physics expects NAME=VALUE pairs, got {part!r}")
        k, v = part.split("=", 1)
        try:
            out.append((k.strip(), float(v)))
        except ValueError:
            raise ValueError(f"--physics {k.strip()} must be a number, got {v!r}") from None
    return tuple(out)


def _split_arguments(parser) -> None:
    parser.add_argument("--new-gripper-distance", type=float, default=1.0,
                        help="no new-gripper design within this L2 distance (normalised design units) of a training "
                        "design; 0: the old random split, which let near-twins of training designs in")
    parser.add_argument("--new-gripper-region", type=float, default=3.0,
                        help="designs are held out in whole clusters of at most this diameter")


def cmd_resplit(args) -> int:
    from .data import resplit_dataset

    if args.new_gripper_distance <= 0:
        raise ValueError(f"--new-gripper-distance must be > 0 for a resplit, got {args.new_gripper_distance}")
    meta = resplit_dataset(args.data, args.out, fraction=args.fraction, distance=args.new_gripper_distance,
                           region=args.new_gripper_region, seed=args.seed)
    print(json.dumps({"split_rule": meta["split_rule"], "label_rates": meta["label_rates"]}, indent=2))
    print(f"wrote {meta['rows']} trials to {args.out}")
    return 0


def cmd_add_logs(args) -> int:
    from .data import add_log_scenarios

    meta = add_log_scenarios(args.data, args.out, args.runs, args.scenarios, seed=args.seed)
    print(json.dumps({"logged_scenarios": meta["logged_scenarios"], "split_rule": meta["split_rule"],
                      "label_rates": meta["label_rates"]}, indent=2))
    print(f"wrote {meta['rows']} trials to {args.out}")
    return 0


def cmd_dataset(args) -> int:
    from tqdm import tqdm

    from ..config import get_preset
    from .data import DatasetConfig, generate_dataset

    physics = parse_physics(args.physics)
    get_preset("design", **dict(physics))  # validate before simulating
    cfg = DatasetConfig(families=tuple(f for f in args.families.split(",") if f), designs=args.designs,
                        objects_per_family=args.objects_per_family, seed=args.seed, overrides=physics,
                        logs_per_run=args.logs_per_run, workers=args.workers, device=args.device,
                        new_gripper_distance=args.new_gripper_distance, new_gripper_region=args.new_gripper_region)
    bar = tqdm(total=1, desc="simulating", unit="trial")

    def progress(done, total):
        bar.total = total
        bar.n = done
        bar.refresh()

    meta = generate_dataset(cfg, args.out, runs=args.runs, progress=progress)
    bar.close()
    print(json.dumps(meta["label_rates"], indent=2))
    print(f"wrote {meta['rows']} trials to {args.out}")
    return 0


def cmd_train(args) -> int:
    from .train import TrainConfig, train

    cfg = TrainConfig(model=args.model, epochs=args.epochs, hidden=args.hidden, seed=args.seed, mirror=args.mirror,
                      point_pool=args.point_pool, pair_weight=args.pair_weight)
    rep = train(cfg, args.data, args.out, resume=args.resume, device=args.device)
    _print_metrics(rep["metrics"])
    print(f"trained on {rep['train_rows']} trials in {rep['wall_s']:.0f} s; model in {args.out}")
    return 0


def cmd_eval(args) -> int:
    from ..util import check_device, write_json
    from .data import load_columns
    from .train import Batches, base_rate_report, evaluate, load_model, split_indices

    check_device("--device", args.device)
    model, cfg = load_model(args.model, args.device)
    data = load_columns(args.data)
    batches = Batches(data).to(args.device)
    splits = split_indices(data, cfg.val_fraction, cfg.seed)
    rep = {"model": evaluate(model, batches, splits), "base_rate": base_rate_report(batches, splits)}
    _print_metrics(rep["model"])
    out = Path(args.out or Path(args.model) / "eval.json")
    write_json(out, rep)
    print(f"wrote {out}")
    return 0


def cmd_adapt(args) -> int:
    from .real import adapt

    rep = adapt(args.model, args.real, args.out, steps=args.steps, lr=args.lr, decoder_steps=args.decoder_steps,
                holdout=args.holdout, seed=args.seed, device=args.device)
    for when in ("before", "after"):
        print(when)
        _print_metrics(rep[when])
    print(f"adapted on {rep['adapt_rows']} real trials (mean node shift {1000 * rep['node_shift_m']:.1f} mm); "
          f"model in {args.out}")
    return 0


def _print_metrics(m: dict) -> None:
    for split, r in m.items():
        for label in ("grasp", "shake"):
            x = r[label]
            print(f"{split:12s} {label:5s} acc {x['accuracy']:.3f}  bal.acc {x['balanced_accuracy']:.3f}  "
                  f"AUC {x['auc']:.3f}  ECE {x['ece']:.3f}  (pos. rate {x['positive_rate']:.2f}, n={x['n']})"
                  + (f"  pair AUC {x['paired_auc']:.3f} ({x['pairs']} pairs)" if x.get("pairs") else "")
                  + (f", near {x['paired_auc_near']:.3f} ({x['pairs_near']})" if x.get("pairs_near") else ""))
