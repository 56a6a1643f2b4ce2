"""Ad-hoc (session 20): build time (one process, nothing cached) and size of every object's distance grid of
the given datasets, contact v3.3's settings (40 cells, 1.5-3 mm, every node queried) against v3.5's (80 cells,
0.75-1.5 mm, banded).

    python docs/results/v3/s20/probes/sdf_cost.py boxes,bottles,adversarial
"""
import json, sys, time
import numpy as np
from wgripper.util import quiet_warp
quiet_warp()
import wgripper.sim.geometry as g
from wgripper.objects.datasets import load_dataset
out = {}
for ds in sys.argv[1].split(","):
    objs = load_dataset(ds).objects
    for cells, spacing, band in ((40, (0.0015, 0.003), 0), (80, (0.00075, 0.0015), 2)):
        g.SDF_CELLS, g.SDF_SPACING, g.SDF_EXACT_BAND = cells, spacing, band
        g._build_sdf(objs[0])  # compile (object_sdf might read the grid from the disk cache and compile nothing)
        t = time.perf_counter(); sizes = [g._build_sdf(o)[3].size for o in objs]; wall = time.perf_counter() - t
        out[f"{ds}/{cells}"] = {"objects": len(objs), "build_s": round(wall, 2), "mb_total": round(4 * sum(sizes) / 2**20, 1),
                                "mb_max": round(4 * max(sizes) / 2**20, 2)}
        print(ds, cells, out[f"{ds}/{cells}"], flush=True)
print(json.dumps(out))
