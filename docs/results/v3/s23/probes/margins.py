"""Ad-hoc (session 23): how close to the shake test's 4 cm the trials that wgripper and MuJoCo label apart lie.
For every trial of cross-check reports (flat and designed fingers), both engines are replayed with their
trajectories, and each engine's move in the hand over the shake is measured as the protocol's shake test measures
it: |(c(3.0) - p(3.0)) - (c(2.0) - p(2.0))| [mm], c the centre of mass and p the palm (the pinch centre is the
palm less a constant). Over the trials both engines grasp, it prints how the two moves compare, and for the
trials whose shake labels differ how far each engine's move lies from 40 mm.

    python docs/results/v3/s23/probes/margins.py REPORT.json [...] [--out FILE.jsonl]
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, "scripts")
from replay_labels import report_inputs  # noqa: E402

from wgripper.sim.trials import run_trials  # noqa: E402
from wgripper.util import quiet_warp  # noqa: E402
from wgripper.validate.mujoco_ref import run_mujoco_trials  # noqa: E402

LIMIT = 40.0


def moves(traj, body, hand) -> np.ndarray:
    """Each trial's move in the hand from t = 2.0 to 3.0 s [mm]; body / hand: [n, O, T, >=3]."""
    t = traj["time"]
    i2, i3 = int(np.argmin(abs(t - 2.0))), int(np.argmin(abs(t - 3.0)))
    rel = body[..., :3] - hand[..., :3]
    return np.linalg.norm(rel[i3] - rel[i2], axis=-1) * 1e3


ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("reports", nargs="+", type=Path)
ap.add_argument("--out", type=Path, help="also write every trial's labels and moves as JSON lines")
a = ap.parse_args()
quiet_warp()
rows = []
for path in a.reports:
    rep = json.loads(Path(path).read_text())
    for fingers in ("flat", "designed"):
        objs, preset, trials, sc, u, space = report_inputs(rep, fingers)
        wg = run_trials(u, objs, trials, float(rep["difficulty"]), preset, scenario=sc, design_space=space,
                        record_every=10)
        tw = wg.info["trajectory"]
        m_wg = moves(tw, tw["body_q"][:, 0], tw["hand"][:, 0])
        mj = run_mujoco_trials(objs, sc, space.to_control(np.atleast_2d(u))[0], preset, record_every=80)
        tm = mj.info["trajectory"]
        m_mj = moves(tm, tm["body_q"], tm["hand"])
        for o, ob in enumerate(objs):
            for k in range(trials):
                rows.append({"dataset": rep["dataset"], "fingers": fingers, "object": ob.name, "trial": k,
                             "grasp": [bool(wg.grasp[0, o, k]), bool(np.asarray(mj.grasp)[o, k])],
                             "shake": [bool(wg.shake[0, o, k]), bool(np.asarray(mj.shake)[o, k])],
                             "move_mm": [round(float(m_wg[o, k]), 2), round(float(m_mj[o, k]), 2)]})
        print(f"{path} {fingers} done", file=sys.stderr)
if a.out:
    a.out.write_text("".join(json.dumps(r) + "\n" for r in rows))
both = [r for r in rows if all(r["grasp"])]
apart = [r for r in both if r["shake"][0] != r["shake"][1]]
mv = np.array([r["move_mm"] for r in both])
print(f"trials {len(rows)}, grasped in both {len(both)}, shake labels apart {len(apart)}")
print(f"  both engines' moves within 10 mm of each other: {np.mean(abs(mv[:, 0] - mv[:, 1]) < 10):.3f}; "
      f"median |difference| {np.median(abs(mv[:, 0] - mv[:, 1])):.1f} mm")
for lim in (5, 10, 20):
    near = [r for r in apart if all(abs(x - LIMIT) < lim for x in r["move_mm"])]
    print(f"  labels apart with both moves within {lim} mm of 40 mm: {len(near)} of {len(apart)}")
for key in sorted({(r["dataset"], r["fingers"]) for r in rows}):
    sub = [r for r in apart if (r["dataset"], r["fingers"]) == key]
    near = [r for r in sub if all(abs(x - LIMIT) < 10 for x in r["move_mm"])]
    print(f"  {key[0]:12s} {key[1]:9s} apart {len(sub):3d}, both within 10 mm of 40: {len(near):3d}; moves (wg, mj): "
          + " ".join(f"{r['move_mm'][0]:.0f}/{r['move_mm'][1]:.0f}" for r in sub[:12]))
