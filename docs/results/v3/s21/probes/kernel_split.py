"""Ad-hoc (session 21): eval_finger_samples and eval_object_samples against variants of them, at real states of the
bench batch (64 worlds: flat fingers and one random design, d = 1.0; 0.4, 1.0, 1.9 and 2.5 s), each launch
replayed 100 times in a graph (best of 5, ms per launch), outputs compared with the original's. With --count the
first variant is fc_count.py and its lookup counts are printed instead (kernel_variants.py writes both).

    python docs/results/v3/s21/probes/kernel_variants.py /tmp/fc
    python docs/results/v3/s21/probes/kernel_split.py /tmp/fc/fc_loop1only.py
    python docs/results/v3/s21/probes/kernel_split.py --count /tmp/fc/fc_count.py

Each variant is a copy of kernels/finger_contact.py imported as its own module ("DIFF": its outputs differ, as a
variant that skips the forces' loop must)."""
import sys, time, json
import numpy as np, warp as wp
sys.path.insert(0, str(__import__('pathlib').Path(__file__).parent))
from report_setup import bench_batch, kernel_variants, step_launches  # noqa: E402
from wgripper.util import quiet_warp
quiet_warp()

COUNT = "--count" in sys.argv
mods = kernel_variants([a for a in sys.argv[1:] if a != "--count"])
sim, p = bench_batch()
orig = wp.launch
out = {}
for tt, launches in step_launches(sim, (0.4, 1.0, 1.9, 2.5)):
    cp = int(round(tt / p.sim.dt))
    row = {}
    for kernel, a, k in launches:
        name = kernel.key
        if name not in ("eval_finger_samples", "eval_object_samples"):
            continue
        outs = k["outputs"]
        if COUNT:
            if name == "eval_finger_samples":
                orig(mods[0].eval_finger_samples, *a, **k)
                tw = k["outputs"][1].numpy()[:, :, :4].reshape(-1, 4)
                row["lookups per (world, finger): groups, tiles, samples, touching"] = {
                    "mean": tw.mean(0).round(1).tolist(), "max": tw.max(0).tolist()}
            continue
        variants = [(name, kernel)] + [(f"{name}@v{j}", getattr(m, name)) for j, m in enumerate(mods)]
        ref = None
        for vname, kern in variants:
            for x in outs:
                if isinstance(x, wp.array): x.zero_()
            orig(kern, *a, **k)
            res = [x.numpy().copy() for x in outs if isinstance(x, wp.array)]
            if ref is None:
                ref = res; same = True
            else:
                same = all(np.array_equal(r1, r2) or np.allclose(r1, r2, rtol=1e-4, atol=1e-6) for r1, r2 in zip(ref, res))
                exact = all(np.array_equal(r1, r2) for r1, r2 in zip(ref, res))
            reps = 100
            with wp.ScopedCapture(device=sim.device, force_module_load=False) as cap:
                for _ in range(reps):
                    orig(kern, *a, **k)
            best = 1e9
            for _ in range(5):
                t0 = time.perf_counter(); wp.capture_launch(cap.graph); best = min(best, time.perf_counter() - t0)
            row[vname] = round(1e3 * best / reps, 4) if vname == name else (round(1e3 * best / reps, 4), "exact" if exact else ("close" if same else "DIFF"))
    out[f"{cp * p.sim.dt:.2f}"] = row
print(json.dumps(out, indent=1))
