"""Ad-hoc (session 21): how far the references' object (the union of its convex parts, ``mujoco_ref.object_geometry``)
reaches beyond the mesh wgripper simulates: for 5,000 points spread over the mesh's surface, how deep each lies
inside the union (a filled concavity puts the true surface that deep inside). One JSON line per object and
setting (coacd threshold : max parts : hull volume tolerance; none given: the references' defaults).

    python docs/results/v3/s21/probes/buried.py DATASET OBJ[,OBJ...] [THRESHOLD:MAX_PARTS:CONVEX_TOLERANCE ...]
"""
import sys, json, time
import numpy as np
from wgripper.objects.datasets import load_dataset
from wgripper.validate import mujoco_ref as M
from wgripper.util import quiet_warp
quiet_warp()
ds, names = sys.argv[1], sys.argv[2].split(",")
settings = [dict(threshold=float(a), max_parts=int(b), convex_tolerance=float(c)) for a, b, c in (x.split(":") for x in sys.argv[3:])] or [{}]
objs = {o.name: o for o in load_dataset(ds, count=100).objects}
for n in names:
    o = objs[n]
    for st in settings:
        t0 = time.perf_counter(); g = M.object_geometry(o, **st); dt = time.perf_counter() - t0
        e = M.surface_depths(g.parts, o.vertices, o.faces, 5000) * 1e3
        print(json.dumps({"object": n, **st, "kind": g.representation, "parts": len(g.parts), "seconds": round(dt, 1),
                          "surface_buried_mm": {"p50": round(float(np.median(e)), 2), "p90": round(float(np.percentile(e, 90)), 2),
                                                "p99": round(float(np.percentile(e, 99)), 2), "max": round(float(e.max()), 2)},
                          "buried_over_1mm": round(float((e > 1.0).mean()), 3)}), flush=True)
