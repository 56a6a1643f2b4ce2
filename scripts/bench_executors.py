"""Throughput of one generation-sized batch on each executor; prints JSON.

    python scripts/bench_executors.py --dataset boxes --repeat 3

Batch: DESIGNS x OBJECTS x TRIALS (a default-budget generation is 18 x 16 x 2). Executors: local worker
processes (1 and 2) and Ray actors (1 and 2, on a local cluster started here). All executors are
warmed up first (kernels compiled, simulators built), as in a design run. Ray's overhead per
generation is its wall time minus the process executor's at the same worker count.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from datetime import datetime, timezone


def main(argv=None) -> int:
    import numpy as np

    from wgripper.config import get_preset
    from wgripper.gripper.design import DesignSpace
    from wgripper.objects.datasets import load_dataset
    from wgripper.sim.executor import BatchRequest, make_executor
    from wgripper.util import quiet_warp

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--dataset", default="boxes")
    p.add_argument("--designs", type=int, default=18)
    p.add_argument("--objects", type=int, default=16)
    p.add_argument("--trials", type=int, default=2)
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args(argv)
    quiet_warp()
    objs = load_dataset(args.dataset).subset("train").objects[: args.objects]
    rng = np.random.default_rng(0)
    designs = np.clip(DesignSpace().neutral + rng.normal(0, 0.1, (args.designs, 50)), 0, 1)
    preset = get_preset("design")
    rows = {}
    for kind in ("process", "ray"):
        for workers in (1, 2):
            ex = make_executor(objs, preset, workers, kind="inprocess" if (kind == "process" and workers == 1) else kind)
            ex.evaluate(BatchRequest(designs, tuple(range(len(objs))), args.trials, 1.0, 999))  # warm-up
            walls = []
            for r in range(args.repeat):
                t0 = time.perf_counter()
                res = ex.evaluate(BatchRequest(designs, tuple(range(len(objs))), args.trials, 1.0, r))
                walls.append(time.perf_counter() - t0)
            ex.close()
            n = res.layout.world_count
            rows[f"{kind}_{workers}"] = {"wall_s": statistics.median(walls), "walls": [round(w, 3) for w in walls],
                                        "trials": n, "trials_per_s": n / statistics.median(walls)}
    out = {
        "command": " ".join(["python", "scripts/bench_executors.py"] + (argv if argv is not None else sys.argv[1:])),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": f"{platform.machine()} {__import__('os').cpu_count()} cores", "executors": rows,
        "scaling_efficiency_process": rows["process_2"]["trials_per_s"] / (2 * rows["process_1"]["trials_per_s"]),
        "scaling_efficiency_ray": rows["ray_2"]["trials_per_s"] / (2 * rows["ray_1"]["trials_per_s"]),
        "ray_overhead_per_generation_s": {w: rows[f"ray_{w}"]["wall_s"] - rows[f"process_{w}"]["wall_s"] for w in (1, 2)},
    }
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
