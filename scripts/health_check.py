#!/usr/bin/env python3
"""Non-finite worlds and hold penetration over many trials: every built-in dataset plus a folder of meshes.

    python scripts/health_check.py --trials 4 --designs 4 --workers 2 --folder runs/random_urdfs --json

Each dataset is simulated with flat fingers and ``--designs - 1`` random designs around them (sigma 0.15
in the normalised design space, seeded), at d = D = 1.0 m/s, on the design preset (the protocol the code implements). It
prints, per dataset and in total: trials, non-finite worlds, grasp and shake rates, and the deepest
finger or palm contact during the hold (1.85-2.0 s) over the grasped trials (95th percentile and
maximum), which docs/protocol.md ("Contact") bounds at 1 mm in 95% of them.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--datasets", default="all", help="comma list of built-in datasets, or 'all'")
    ap.add_argument("--folder", action="append", default=[], help="a folder of meshes to add (repeatable)")
    ap.add_argument("--count", type=int, default=100, help="objects per dataset (first N)")
    ap.add_argument("--trials", type=int, default=4, help="trials per (design, object)")
    ap.add_argument("--designs", type=int, default=4, help="designs: flat plus DESIGNS - 1 random ones")
    ap.add_argument("--seed", type=int, default=11, help="seed of the designs and the trials")
    ap.add_argument("--workers", type=int, default=2, help="worker processes (one core each)")
    ap.add_argument("--out", default=None, help="write the JSON here too")
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    a = ap.parse_args(argv)

    from wgripper.config import get_preset
    from wgripper.gripper.design import DesignSpace
    from wgripper.objects.datasets import BUILTIN, load_dataset
    from wgripper.sim.executor import BatchRequest, make_executor
    from wgripper.util import quiet_warp

    quiet_warp()
    names = list(BUILTIN) if a.datasets == "all" else [d for d in a.datasets.split(",") if d]
    sets = [(n, load_dataset(n, count=min(a.count, 100) if n in BUILTIN else None)) for n in names]
    sets += [(Path(f).name, load_dataset(f)) for f in a.folder]
    space = DesignSpace()
    rng = np.random.default_rng(a.seed)
    designs = np.vstack([space.neutral, np.clip(space.neutral + rng.normal(0, 0.15, (a.designs - 1, space.size)), 0, 1)])
    preset = get_preset("design")
    out: dict = {"command": "python " + " ".join([sys.argv[0], *(argv or sys.argv[1:])]),
                 "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "designs": a.designs, "trials": a.trials,
                 "difficulty": 1.0, "datasets": {}}
    total = {"trials": 0, "nonfinite": 0}
    depths: list[np.ndarray] = []
    t0 = time.perf_counter()
    for name, objset in sets:
        objects = objset.objects[: a.count]
        with make_executor(objects, preset, workers=a.workers) as ex:
            res = ex.evaluate(BatchRequest(designs, tuple(range(len(objects))), a.trials, 1.0, a.seed, space))
        grasped = res.grasp & ~res.nonfinite
        hold = res.hold_penetration[grasped] * 1000.0
        depths.append(hold)
        n, bad = int(res.grasp.size), int(res.nonfinite.sum())
        total["trials"] += n
        total["nonfinite"] += bad
        out["datasets"][name] = {
            "objects": len(objects), "trials": n, "nonfinite": bad,
            "grasp": float(res.grasp.mean()), "shake": float(res.shake.mean()),
            "hold_penetration_mm": {"p95_grasped": float(np.percentile(hold, 95)) if hold.size else None,
                                    "max": float(hold.max()) if hold.size else None},
        }
        if not a.json:
            print(name, json.dumps(out["datasets"][name]), file=sys.stderr)
    hold = np.concatenate(depths)
    total["hold_penetration_mm"] = {"p95_grasped": float(np.percentile(hold, 95)), "max": float(hold.max()),
                                    "share_within_1mm": float((hold <= 1.0).mean())}
    total["wall_s"] = time.perf_counter() - t0
    out["total"] = total
    text = json.dumps(out, indent=1)
    if a.out:
        Path(a.out).write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
