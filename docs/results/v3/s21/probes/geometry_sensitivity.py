"""Ad-hoc (session 21): how much each engine's shake labels move when the object's geometry moves by under a
millimetre. For one report's held-out trials (every object, flat or designed fingers), wgripper's labels on the
object's mesh, on the references' geometry (the union of their convex parts, ``mujoco_ref.as_simulated``) and on
a finer convex decomposition (coacd threshold 0.01: every point of the mesh's surface within 0.8 mm of the
parts' surface on the objects checked); MuJoCo's on the references' geometry (from the report) and on the finer
one. Prints JSON; the finer decompositions are cached like the default ones.

    python docs/results/v3/s21/probes/geometry_sensitivity.py REPORT flat|designed [--max-objects N] [--out FILE]
"""
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from report_setup import heldout_probe_args  # noqa: E402

from wgripper.sim.trials import run_trials  # noqa: E402
from wgripper.validate import mujoco_ref as M  # noqa: E402

FINE = dict(threshold=0.01, max_parts=256, convex_tolerance=0.0)


def main() -> None:
    a, rep, objs, preset, trials, u, space, sc, mj_report = heldout_probe_args(__doc__)
    names = [o.name for o in objs]
    coarse = [M.object_geometry(o) for o in objs]
    fine = [M.object_geometry(o, **FINE) for o in objs]
    labels = {}
    for label, use in (("mesh", objs), ("refs_geometry", [M.as_simulated(o, g) for o, g in zip(objs, coarse)]),
                       ("fine_geometry", [M.as_simulated(o, g) for o, g in zip(objs, fine)])):
        r = run_trials(u, use, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space)
        labels[f"wgripper_{label}"] = r.shake[0]
    ctrl = space.to_control(np.atleast_2d(u))[0]
    mj_fine = M.run_mujoco_trials(objs, sc, ctrl, preset, geometries=fine)
    labels["mujoco_refs_geometry"] = mj_report
    labels["mujoco_fine_geometry"] = np.asarray(mj_fine.shake, bool)
    same = lambda x, y: round(float((labels[x] == labels[y]).mean()), 4)  # noqa: E731
    out = {
        "report": a.report, "fingers": a.fingers, "objects": names, "trials": int(labels["wgripper_mesh"].size),
        "geometry": [{"name": n, "refs": f"{g.representation} {len(g.parts)}", "refs_buried_mm": round(float(M.surface_depths(g.parts, o.vertices, o.faces, 5000).max()) * 1e3, 2),
                      "fine": f"{h.representation} {len(h.parts)}", "fine_buried_mm": round(float(M.surface_depths(h.parts, o.vertices, o.faces, 5000).max()) * 1e3, 2)}
                     for n, o, g, h in zip(names, objs, coarse, fine)],
        "same_label": {
            "wgripper mesh vs refs' geometry": same("wgripper_mesh", "wgripper_refs_geometry"),
            "wgripper mesh vs fine geometry": same("wgripper_mesh", "wgripper_fine_geometry"),
            "wgripper refs' geometry vs fine": same("wgripper_refs_geometry", "wgripper_fine_geometry"),
            "mujoco refs' geometry vs fine": same("mujoco_refs_geometry", "mujoco_fine_geometry"),
            "wgripper mesh vs mujoco refs' geometry": same("wgripper_mesh", "mujoco_refs_geometry"),
            "wgripper mesh vs mujoco fine geometry": same("wgripper_mesh", "mujoco_fine_geometry"),
            "wgripper fine vs mujoco fine": same("wgripper_fine_geometry", "mujoco_fine_geometry"),
        },
        "shake": {k: round(float(v.mean()), 4) for k, v in labels.items()},
        "labels": {k: v.astype(int).tolist() for k, v in labels.items()},
    }
    text = json.dumps(out, indent=1)
    if a.out:
        a.out.write_text(text + "\n")
    print(json.dumps({k: out[k] for k in ("fingers", "trials", "same_label", "shake")}, indent=1))


if __name__ == "__main__":
    main()
