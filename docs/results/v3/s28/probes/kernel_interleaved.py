"""Ad-hoc (session 28): interleaved timing of eval_finger_samples / eval_object_samples variants at real states of
the bench batch (64 worlds; session 21's ``kernel_split.py`` setup, 1.0, 1.9 and 2.5 s). Each variant's graph of
REPS launches is replayed ROUNDS times in turn, so that a shared machine's load falls on all of them alike; it
prints min and median ms per launch, the min's ratio to the original, and whether the outputs are bit-identical.

    python docs/results/v3/s28/probes/flag_variants.py /tmp/fc
    python docs/results/v3/s28/probes/kernel_interleaved.py /tmp/fc/fc_copy.py /tmp/fc/fc_a.py
"""
import sys, time, json, statistics
import numpy as np, warp as wp
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2] / "s21" / "probes"))
from report_setup import bench_batch, kernel_variants, step_launches
from wgripper.util import quiet_warp
quiet_warp()

ROUNDS = 30; REPS = 50
mods = kernel_variants(sys.argv[1:])
sim, p = bench_batch()
orig = wp.launch
out = {}
for tt, launches in step_launches(sim, (1.0, 1.9, 2.5)):
    row = {}
    for kernel, a, k in launches:
        name = kernel.key
        if name not in ("eval_finger_samples", "eval_object_samples"):
            continue
        outs = k["outputs"]
        variants = [("orig", kernel)] + [(f"v{j}", getattr(m, name)) for j, m in enumerate(mods)]
        ref = None; graphs = []
        for vname, kern in variants:
            for x in outs:
                if isinstance(x, wp.array): x.zero_()
            orig(kern, *a, **k)
            res = [x.numpy().copy() for x in outs if isinstance(x, wp.array)]
            if ref is None:
                ref = res; tag = ""
            else:
                exact = all(np.array_equal(r1, r2) for r1, r2 in zip(ref, res))
                close = all(np.allclose(r1, r2, rtol=1e-4, atol=1e-6) for r1, r2 in zip(ref, res))
                tag = "exact" if exact else ("close" if close else "DIFF")
            with wp.ScopedCapture(device=sim.device, force_module_load=False) as cap:
                for _ in range(REPS):
                    orig(kern, *a, **k)
            graphs.append((vname, tag, cap.graph))
        times = {v: [] for v, _, _ in graphs}
        for _ in range(ROUNDS):
            for vname, tag, g in graphs:
                t0 = time.perf_counter(); wp.capture_launch(g); times[vname].append((time.perf_counter() - t0) / REPS * 1e3)
        base = min(times["orig"])
        row[name] = {v: {"min_ms": round(min(times[v]), 4), "med_ms": round(statistics.median(times[v]), 4),
                         "min_ratio": round(min(times[v]) / base, 3), "tag": tag} for v, tag, _ in graphs}
    out[f"{tt:.2f}"] = row
print(json.dumps(out, indent=1))
