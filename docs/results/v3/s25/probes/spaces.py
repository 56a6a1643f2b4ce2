"""Session 25: the relief and the warped design space, each searched by default-budget plain ES on one dataset
over seeds, each design replayed on its run's held-out trials in MuJoCo; prints JSON and a markdown table.

    python docs/results/v3/s25/probes/spaces.py runs/s25 adversarial --seeds 0,1,2 --json OUT.json

Reads RUNS/<dataset>-es-s<seed>/crosscheck.json (the relief space) and RUNS/<dataset>-warped-s<seed>/crosscheck.json
(written by ``scripts/crosscheck_mujoco.py --run RUN --trials 8 --out RUN/crosscheck.json``). Per run: the
designed-minus-flat gain in wgripper and in MuJoCo (95% bootstrap over objects, trials nested) and per-trial shake
agreement of the two engines, flat and designed; and the issue's test of a gain that holds (MuJoCo's gain at least
0.7 x wgripper's, its interval above zero). The two spaces' designed scores on the same trials are compared by
``scripts/compare_methods.py RUNS DATASET warped es``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def row(report: dict) -> dict:
    g = report["gain"]
    wg, mj = g["wgripper"], g["mujoco"]
    holds = mj["score_ci"][0] > 0 and mj["score"] >= 0.7 * wg["score"]
    return {"design_space": report.get("design_space", {}).get("kind", "bernstein-heightfield"),
            "gain_wgripper": wg["score"], "gain_wgripper_ci": wg["score_ci"],
            "gain_mujoco": mj["score"], "gain_mujoco_ci": mj["score_ci"],
            "flat_mujoco": report["success"]["mujoco"]["flat"]["score"],
            "designed_mujoco": report["success"]["mujoco"]["designed"]["score"],
            "agreement_shake_flat": report["agreement"]["flat"]["shake"],
            "agreement_shake_designed": report["agreement"]["designed"]["shake"],
            "agreement_grasp_designed": report["agreement"]["designed"]["grasp"],
            "trials": len(report["trials"]), "gain_holds": bool(holds)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", type=Path)
    p.add_argument("dataset")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    out = {}
    lines = ["| space | seed | gain in wgripper | gain in MuJoCo | MuJoCo flat / designed | shake agreement flat / designed | holds |",
             "|---|---|---|---|---|---|---|"]
    for space, method in (("relief", "es"), ("warped", "warped")):
        for s in (int(x) for x in args.seeds.split(",")):
            f = args.runs / f"{args.dataset}-{method}-s{s}" / "crosscheck.json"
            if not f.exists():
                continue
            r = row(json.loads(f.read_text()))
            out[f"{space}-s{s}"] = r
            ci = "[{:+.3f}, {:+.3f}]".format(*r["gain_mujoco_ci"])
            lines.append(f"| {space} | {s} | {r['gain_wgripper']:+.3f} | {r['gain_mujoco']:+.3f} {ci} | "
                         f"{r['flat_mujoco']:.3f} / {r['designed_mujoco']:.3f} | {r['agreement_shake_flat']:.3f} / "
                         f"{r['agreement_shake_designed']:.3f} | {'yes' if r['gain_holds'] else 'no'} |")
    print("\n".join(lines))
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
