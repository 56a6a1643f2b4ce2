"""How well the learned model's predictions of designs held up in `--method gen` runs: JSON on stdout.

    python scripts/gen_calibration.py runs/fig2i/*-gen-s*

For each run (``gen_search.json``, written by every `wgripper design --method gen` run) and each round of
proposals, the model's predicted gain of its checked proposals over flat fingers (the ensemble members'
mean prediction, minus the same for neutral that round) beside their simulated gain on the same training
trials (simulated score minus neutral's): the optimism is predicted minus simulated. Round 1 is the
shipped model as it comes; in later rounds it has been fitted to the earlier rounds' checks. The rank
correlation of predicted and simulated scores over a round's checked proposals says whether the model can
at least order them. Per dataset (the run's config), the same pooled over its runs, and the run's held-out
gain (summary.json) and MuJoCo gain (crosscheck.json) where present (``wgripper.search.reports``).
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path


def main(argv=None) -> int:
    from wgripper.search.reports import gen_calibration, pooled_calibration

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path, help="run directories of --method gen runs")
    args = p.parse_args(argv)
    by_dataset: dict[str, list[dict]] = {}
    for run in args.runs:
        if not (run / "gen_search.json").is_file():
            p.error(f"{run}: no gen_search.json (expected the directory of a --method gen run)")
        dataset = tomllib.loads((run / "config.toml").read_text())["dataset"]
        by_dataset.setdefault(Path(dataset).name, []).append(gen_calibration(run))
    report = {name: {"runs": runs, "pooled": pooled_calibration(runs)} for name, runs in by_dataset.items()}
    json.dump(report, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
