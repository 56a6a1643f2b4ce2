"""Method A against method B on the same held-out trials, in both engines, with intervals over objects.

    python scripts/compare_methods.py runs/fig2h adversarial es-gen es-6 --seeds 0,1,2

Reads OUT/<dataset>-<method>-s<seed>/crosscheck.json of both methods (written by
``reproduce_fig2.py --mujoco``): for one seed both runs' designs were replayed on the same trials (the
same test objects, poses and shakes: the held-out seed depends on the run seed only), so the per-trial
difference of their designed scores, (grasp + shake) / 2, is paired. Prints JSON: per seed, A's designed
score minus B's in wgripper and in MuJoCo, each with a 95% bootstrap interval over test objects (trials
nested); and all seeds together, each object's trials of every seed pooled, resampled by object
(``wgripper.search.reports.compare_designs``).

--a-report / --b-report read another report of the run folder instead, for instance the design that
``wgripper reference`` kept against the run's own best design, on the same held-out trials:

    python scripts/compare_methods.py runs/fig2c adversarial es es --a-report reference_heldout.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv=None) -> int:
    from wgripper.search.reports import compare_designs

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", type=Path, help="the reproduce_fig2.py output folder")
    p.add_argument("dataset", help="dataset name as in the run folders (a folder of meshes by its last component)")
    p.add_argument("a", help="method A (es, cl, gen, es-gen, es-6)")
    p.add_argument("b", help="method B")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--a-report", default="crosscheck.json", help="A's report in its run folder (default: %(default)s)")
    p.add_argument("--b-report", default="crosscheck.json", help="B's report in its run folder (default: %(default)s)")
    args = p.parse_args(argv)
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        p.error(f"--seeds must be comma-separated integers, got {args.seeds!r}")
    pairs = {}
    for seed in seeds:
        reps = []
        for m, name in ((args.a, args.a_report), (args.b, args.b_report)):
            path = args.out / f"{Path(args.dataset).name}-{m}-s{seed}" / name
            if not path.is_file():
                p.error(f"{path} does not exist (run reproduce_fig2.py --mujoco, or wgripper reference, for it first)")
            reps.append(json.loads(path.read_text()))
        pairs[seed] = tuple(reps)
    try:
        report = compare_designs(pairs)
    except ValueError as exc:
        p.error(str(exc))
    json.dump({"a": args.a, "b": args.b, "a_report": args.a_report, "b_report": args.b_report,
               "dataset": args.dataset, "seeds": seeds, **report}, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
