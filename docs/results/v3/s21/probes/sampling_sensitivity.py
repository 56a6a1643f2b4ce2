"""Ad-hoc (session 21): how much wgripper's shake labels move when only its object surface samples are drawn
again (the same mesh, distance grid, mass and poses; the samples carry the floor, the palm and the sharp
features against the fingers), and with denser samples. For one report's held-out trials: labels with the
prepared samples, with 128 samples of other seeds, and with 256 and 512 samples; agreement of each with the
others and with MuJoCo's labels from the report. Prints JSON.

    python docs/results/v3/s21/probes/sampling_sensitivity.py REPORT flat|designed [--max-objects N] [--out FILE]
"""
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from report_setup import heldout_probe_args  # noqa: E402

from wgripper.objects.mesh import ContactSampling, surface_samples  # noqa: E402
from wgripper.sim.trials import run_trials  # noqa: E402

VARIANTS = {"seed 1": (128, 1), "seed 2": (128, 2), "256": (256, 0), "512": (512, 0)}


def resampled(obj, count: int, seed: int):
    import trimesh

    mesh = trimesh.Trimesh(obj.vertices, obj.faces, process=False)
    points, normals, weight = surface_samples(mesh, ContactSampling(surface_points=count), seed)
    return dataclasses.replace(obj, points=points.astype(np.float32), point_normal=normals.astype(np.float32),
                               point_weight=weight.astype(np.float32))


def main() -> None:
    a, rep, objs, preset, trials, u, space, sc, mj = heldout_probe_args(__doc__)
    names = [o.name for o in objs]
    labels = {"prepared": run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc,
                                     design_space=space).shake[0]}
    for k, (count, seed) in VARIANTS.items():
        use = [resampled(o, count, seed) for o in objs]
        labels[k] = run_trials(u, use, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space).shake[0]
    keys = list(labels)
    out = {"report": a.report, "fingers": a.fingers, "objects": names, "trials": int(mj.size),
           "same_label": {f"{x} vs {y}": round(float((labels[x] == labels[y]).mean()), 4)
                          for i, x in enumerate(keys) for y in keys[i + 1:]},
           "vs_mujoco": {k: round(float((v == mj).mean()), 4) for k, v in labels.items()},
           "shake": {**{k: round(float(v.mean()), 4) for k, v in labels.items()}, "mujoco": round(float(mj.mean()), 4)},
           "labels": {**{k: v.astype(int).tolist() for k, v in labels.items()}, "mujoco": mj.astype(int).tolist()}}
    if a.out:
        a.out.write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: out[k] for k in ("fingers", "trials", "same_label", "vs_mujoco", "shake")}, indent=1))


if __name__ == "__main__":
    main()
