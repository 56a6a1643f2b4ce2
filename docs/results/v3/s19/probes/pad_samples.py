"""Ad-hoc (session 19): which finger samples carry a pad's contact, at given times of one flat-finger trial, at
several steps: per pad the samples inside the object (finger frame (a, v, w) [mm]: a out of the inner face, v along
the shake, w up the pad), their depth [mm] and push direction, summarised as the deepest samples and the
depth-weighted mean normal by height band.

    python docs/results/v3/s19/probes/pad_samples.py REPORT OBJECT TRIAL T [T ...] --dt DT [DT ...]
"""
import json
import sys

import numpy as np

sys.path.insert(0, "scripts")
from replay_labels import report_inputs  # noqa: E402

from wgripper.sim.layout import WorldLayout  # noqa: E402
from wgripper.sim.scenario import make_scenario  # noqa: E402
from wgripper.sim.trials import get_simulator  # noqa: E402
from wgripper.util import quiet_warp  # noqa: E402

quiet_warp()
args = sys.argv[1:]
k = args.index("--dt")
rep, name, trial = json.load(open(args[0])), args[1], int(args[2])
times = [float(x) for x in args[3:k]]
for dt in [float(x) for x in args[k + 1:]]:
    objs, preset, trials, _, u, space = report_inputs(rep, "flat", {"dt": dt})
    objs = [o for o in objs if o.name == name]
    sc = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
    layout = WorldLayout(1, 1, trials)
    d_idx, o_idx, t_idx = layout.decode()
    sim = get_simulator(layout.world_count, preset.sim, "cpu")
    sim.load(d_idx, o_idx, t_idx, objs, space.to_control(u[None]), sc, preset.trial)
    targets = {int(round(t / dt)) for t in times}
    print(f"dt {dt:g}")
    for i in range(max(targets)):
        sim._step(i % 2)
        if i + 1 not in targets:
            continue
        a = (i + 1) % 2
        step_written = sim.buffers[1 - a].step.numpy()[trial]  # the step index the contact kernels ran at
        stamp = sim.buffers[a].finger_stamp.numpy()[trial]      # [2, S]
        idx = sim.finger_contact_index.numpy()[trial]
        depth = sim.finger_contact_depth.numpy()[trial]
        normal = sim.finger_contact_normal.numpy()[trial]
        pos = sim.finger_sample.numpy()[0]
        for f in (0, 1):
            seen, rows = set(), []
            for c in range(idx.shape[1]):
                s = int(idx[f, c])
                if s in seen or stamp[f, s] != step_written:
                    continue
                seen.add(s)
                if depth[f, c] > 0:
                    rows.append((pos[f, s] * 1e3, depth[f, c] * 1e3, normal[f, c]))
            if not rows:
                print(f"  t {(i + 1) * dt:.3f} pad {f}: no samples inside")
                continue
            w = np.array([r[1] for r in rows])
            hz = np.array([r[0][2] for r in rows])
            n = np.array([r[2] for r in rows])
            mean = (w[:, None] * n).sum(0) / w.sum()
            bands = []
            for lo in np.unique(np.floor(hz / 10) * 10):
                sel = (hz >= lo) & (hz < lo + 10)
                bands.append(f"w {lo:+.0f}..{lo + 10:+.0f} mm: {sel.sum()} samples, depth sum {w[sel].sum():.2f} mm, "
                             f"normal z {((w[sel, None] * n[sel]).sum(0) / w[sel].sum())[2]:+.2f}")
            print(f"  t {(i + 1) * dt:.3f} pad {f}: {len(rows)} samples inside, deepest {w.max():.2f} mm, mean normal "
                  f"({mean[0]:+.2f},{mean[1]:+.2f},{mean[2]:+.2f})\n      " + "\n      ".join(bands))
