"""Session 26: plain ES, the curriculum before 2026-12-24 and the curriculum after, each a default-budget run on
one dataset over seeds, each design replayed on its run's held-out trials in MuJoCo; prints a markdown table and
JSON.

    python docs/results/v3/s26/probes/methods.py runs/s26cmp adversarial --methods es,clold,cl --json OUT.json

Reads RUNS/<dataset>-<method>-s<seed>/crosscheck.json (``scripts/crosscheck_mujoco.py --run RUN --trials 8``) and
the run's ``summary.json`` / generations (``wgripper.search.reports.curriculum_summary``). Per run: the
designed-minus-flat gain in wgripper and MuJoCo on the replayed trials (95% bootstrap over objects, trials nested),
the training score at D that the final selection recorded, generations at D, and the run's wall time. Methods are
compared on the same trials by ``scripts/compare_methods.py RUNS DATASET A B``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from wgripper.search.reports import curriculum_summary


def row(run: Path) -> dict:
    report = json.loads((run / "crosscheck.json").read_text())
    g = report["gain"]
    cur = curriculum_summary(run)
    best = json.loads((run / "best_design.json").read_text())
    return {"gain_wgripper": g["wgripper"]["score"], "gain_wgripper_ci": g["wgripper"]["score_ci"],
            "gain_mujoco": g["mujoco"]["score"], "gain_mujoco_ci": g["mujoco"]["score_ci"],
            "flat_mujoco": report["success"]["mujoco"]["flat"]["score"],
            "designed_mujoco": report["success"]["mujoco"]["designed"]["score"],
            "train_score_at_D": best["score"], "at_D": cur["at_D"], "first_at_D": cur["first_at_D"],
            "d_below": cur["d_below"], "p_lowered": cur["p_lowered"], "incumbent_at": cur["incumbent_at"],
            "simulated_trials": cur["simulated_trials"], "wall_s": cur.get("heldout", {}).get("wall_s")}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", type=Path)
    p.add_argument("dataset")
    p.add_argument("--methods", default="es,clold,cl")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    out = {}
    lines = ["| method | seed | gain in wgripper | gain in MuJoCo | MuJoCo flat / designed | training score at D | "
             "generations at D | d below D (quartiles) | trials | search s |", "|---|---|---|---|---|---|---|---|---|---|"]
    for method in args.methods.split(","):
        for s in (int(x) for x in args.seeds.split(",")):
            run = args.runs / f"{args.dataset}-{method}-s{s}"
            if not (run / "crosscheck.json").exists():
                continue
            r = out[f"{method}-s{s}"] = row(run)
            ci = "[{:+.3f}, {:+.3f}]".format(*r["gain_mujoco_ci"])
            q = "-" if r["d_below"] is None else "{:.2f} / {:.2f} / {:.2f}".format(*r["d_below"])
            lines.append(f"| {method} | {s} | {r['gain_wgripper']:+.3f} | {r['gain_mujoco']:+.3f} {ci} | "
                         f"{r['flat_mujoco']:.3f} / {r['designed_mujoco']:.3f} | {r['train_score_at_D']:.3f} | "
                         f"{r['at_D']} | {q} | {r['simulated_trials']} | {r['wall_s']:.0f} |")
    print("\n".join(lines))
    if args.json:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
