"""How predictable are the GEN's labels? Re-simulate a GEN dataset's trials with nudged poses; prints JSON.

    python scripts/label_noise.py --data runs/gen/data2 --split new_object --out docs/results/label_noise.json

The dataset's trials are rebuilt exactly (same designs, objects, difficulties and seeds); the exact
re-run must reproduce the stored labels. Then every trial is run again with its object's initial pose
nudged: the centre of mass moved by up to DELTA_P in x and y, and the object turned about the vertical
by up to DELTA_YAW (both uniform, fresh per trial), for each scale in --scales. The object still rests in
the same stable pose on the floor; the difference is below what a 128-point cloud resolves.

Agreement a between a trial's label and its nudged twin's is the accuracy of an oracle that knows the
outcome of a trial a fraction of a millimetre away. If the label is a draw with probability q(x) in a
neighbourhood of the pose, a = E[q^2 + (1-q)^2], and the best accuracy of any predictor that cannot
resolve the neighbourhood lies in [a, (1 + sqrt(2a - 1)) / 2] (Jensen). With --model, the model's
accuracy on the same rows is printed beside it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from datetime import datetime, timezone

_OBJECTS: dict = {}


def _init(families: list[str], count: int) -> None:
    from wgripper.objects.datasets import load_dataset
    from wgripper.util import quiet_warp

    quiet_warp()
    for fam in families:
        for obj in load_dataset(fam, count=count).objects:
            _OBJECTS[obj.name] = obj


def _run(task: dict) -> dict:
    """One dataset chunk (designs x objects x 1 trial), exactly and with nudged poses at every scale."""
    import copy

    import numpy as np
    from scipy.spatial.transform import Rotation

    from wgripper.config import get_preset
    from wgripper.sim.scenario import make_scenario
    from wgripper.sim.trials import run_trials

    objects = [_OBJECTS[n] for n in task["objects"]]
    preset = get_preset(task["preset"], **task["overrides"])
    designs = np.asarray(task["designs"])
    base = make_scenario(objects, 1, preset.trial, task["difficulty"], task["seed"])
    out = {}
    for name, dp, dyaw in [("exact", 0.0, 0.0)] + [(f"{p}mm/{y}deg", p, y) for p, y in task["scales"]]:
        sc = copy.deepcopy(base)
        if name != "exact":
            for o, obj in enumerate(objects):
                digest = hashlib.sha256(f"nudge/{task['seed']}/{obj.name}/{name}".encode()).digest()
                rng = np.random.default_rng(int.from_bytes(digest[:8], "little"))
                sc.position[o, 0, :2] += rng.uniform(-dp, dp, 2) * 1e-3
                turn = Rotation.from_euler("z", np.deg2rad(rng.uniform(-dyaw, dyaw)))
                sc.quat[o, 0] = (turn * Rotation.from_quat(sc.quat[o, 0])).as_quat()
        res = run_trials(designs, objects, 1, task["difficulty"], preset, seed=task["seed"], scenario=sc)
        out[name] = {"grasp": res.grasp[:, :, 0], "shake": res.shake[:, :, 0]}
    return out


def _rates(a, b):
    import numpy as np

    agree = float(np.mean(a == b))
    return {"agreement": agree, "bayes_accuracy_bounds": [agree, (1 + np.sqrt(max(0.0, 2 * agree - 1))) / 2]}


def main(argv=None) -> int:
    import numpy as np

    from wgripper.learn.data import load_columns, read_meta
    from wgripper.util import write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="a `wgripper gen dataset` directory")
    p.add_argument("--split", default="new_object", choices=["train", "new_gripper", "new_object", "new_both"])
    p.add_argument("--scales", default="0.1:0.1,0.5:0.5,2:2", help="DELTA_P[mm]:DELTA_YAW[deg],...")
    p.add_argument("--max-designs", type=int, default=0, help="designs per chunk (0 = all of the split's)")
    p.add_argument("--model", default=None, help="a trained model: its accuracy on the same rows")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    try:
        scales = [tuple(float(v) for v in s.split(":")) for s in args.scales.split(",") if s]
        if any(len(s) != 2 or min(s) < 0 for s in scales):
            raise ValueError
    except ValueError:
        p.error(f"--scales: expected DELTA_P:DELTA_YAW pairs of non-negative numbers, got {args.scales!r}")
    meta = read_meta(args.data)
    cfg = meta["config"]
    data = load_columns(args.data)
    new = set(meta["new_designs"])
    designs = np.asarray(meta["designs"])
    L = len(cfg["difficulties"])
    want_known = args.split in ("train", "new_object")
    want_train_obj = args.split in ("train", "new_gripper")
    chosen = list(cfg["design_list"]) or list(range(len(designs)))
    tasks = []
    for c in range(L):
        ids = [d for d in chosen[c::L] if (d not in new) == want_known]
        if args.max_designs:
            ids = ids[: args.max_designs]
        for level, d in enumerate(cfg["difficulties"]):
            objs = [o for o in range(len(meta["objects"])) if (o + c + level) % L == 0
                    and (meta["object_split"][o] == "train") == want_train_obj]
            if not ids or not objs:
                continue
            seed = int.from_bytes(hashlib.sha256(f"gen/{cfg['seed']}/{c}/{level}".encode()).digest()[:4], "little")
            tasks.append({"design_ids": ids, "object_ids": objs, "designs": designs[ids].tolist(),
                          "objects": [meta["objects"][o] for o in objs], "difficulty": float(d), "seed": seed,
                          "preset": cfg["preset"], "overrides": dict(meta["physics"]), "scales": scales})
    # The dataset's own rows for these trials (generated rows are unique per design and object).
    row_of = {(int(dsg), int(o)): i for i, (dsg, o) in enumerate(zip(data["design_id"], data["object_id"]))
              if i < meta["rows"] - meta["logged_rows"]}
    with ProcessPoolExecutor(args.workers, initializer=_init,
                             initargs=(cfg["families"], cfg.get("objects_per_family", 100))) as pool:
        results = list(pool.map(_run, tasks))
    rows, labels = [], {}
    for task, res in zip(tasks, results):
        for j, dsg in enumerate(task["design_ids"]):
            for k, o in enumerate(task["object_ids"]):
                rows.append(row_of[(dsg, o)])
                for name, r in res.items():
                    for lab in ("grasp", "shake"):
                        labels.setdefault(name, {}).setdefault(lab, []).append(bool(r[lab][j, k]))
    rows = np.asarray(rows)
    family = np.asarray(meta["object_family"])[data["object_id"][rows]]
    report = {"data": args.data, "split": args.split, "rows": int(len(rows)), "scales_mm_deg": scales,
              "date": datetime.now(timezone.utc).strftime("%Y-%m-%d"), "labels": {}}
    for lab in ("grasp", "shake"):
        stored = data[lab][rows].astype(bool)
        exact = np.asarray(labels["exact"][lab])
        entry = {"base_rate": float(stored.mean()), "exact_rerun_matches_dataset": float(np.mean(exact == stored))}
        for name in labels:
            if name == "exact":
                continue
            nudged = np.asarray(labels[name][lab])
            entry[name] = {**_rates(stored, nudged),
                           "by_family": {f: _rates(stored[family == f], nudged[family == f])["agreement"]
                                         for f in sorted(set(family))}}
        report["labels"][lab] = entry
    if args.model:
        from wgripper.learn.train import Batches, load_model, metrics, predict

        model, _ = load_model(args.model)
        pr = predict(model, Batches(data), rows)
        report["model"] = {"path": args.model, **{lab: metrics(data[lab][rows].astype(float), pr[:, j])
                                                  for j, lab in enumerate(("grasp", "shake"))}}
    if args.out:
        write_json(args.out, report)
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
