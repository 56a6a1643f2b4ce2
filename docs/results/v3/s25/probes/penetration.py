"""Hold penetration and health of runs' best designs on their held-out trials (PROTOCOL v2 "Contact": at most 1 mm
in 95% of the grasped trials during the hold); prints JSON lines.

    python docs/results/v3/s25/probes/penetration.py runs/s25/adversarial-warped-s* --trials 8
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    from wgripper.config import get_preset
    from wgripper.sim.trials import run_trials
    from wgripper.util import quiet_warp
    from wgripper.validate.crosscheck import run_replay

    quiet_warp()

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--trials", type=int, default=8)
    args = p.parse_args(argv)
    for run in args.runs:
        cfg, u, space, objs, seed, d = run_replay(run, args.trials)
        res = run_trials(np.stack([space.neutral, u]), objs, args.trials, d, get_preset(cfg.protocol()), seed=seed,
                         design_space=space)
        out = {"run": str(run), "design_space": space.describe()["kind"], "trials": int(res.grasp[0].size)}
        for k, name in enumerate(("flat", "designed")):
            held = res.grasp[k]
            pen = res.hold_penetration[k][held] * 1e3
            out[name] = {"grasped": int(held.sum()), "hold_penetration_p95_mm": float(np.quantile(pen, 0.95)),
                         "hold_penetration_max_mm": float(pen.max()), "nonfinite": int(res.nonfinite[k].sum())}
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
