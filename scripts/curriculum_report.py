"""Where a design run's curriculum spent its generations, and at what shake its incumbent was crowned.

    python scripts/curriculum_report.py runs/s26/adversarial-cl-s0 runs/s26/adversarial-clp-s0

Reads each run's ``config.toml``, ``generations.jsonl`` and, where present, ``trials/gen_NNNN.npz`` and
``summary.json``. Prints one JSON object a run:

- ``first_at_D``: the first generation run at d = D; ``at_D`` / ``below_D``: generations at and below D, and
  ``below_D_after_first``: those below D after d first reached it (the curriculum's excursions);
- ``d_below``: quartiles of d over the generations below D; ``p_max`` / ``p_final``: the target success;
  ``p_lowered``: generations whose target fell;
- ``incumbent_at``: how many generations judged the incumbent's challenge at d and how many at D (runs
  before 2026-12-24 judged it at d, and their lines lack the field);
- ``incumbent_changes`` / ``incumbent_changes_below_D``: generations whose incumbent differs from the
  previous generation's (from the trial logs: each batch's last design is the incumbent it started with);
- ``selected``: what the final selection at D on every training object kept; ``heldout``: the held-out score
  and gain over flat fingers (``summary.json``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main(argv=None) -> int:
    from wgripper.search.reports import curriculum_summary

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path, help="design run directories")
    args = p.parse_args(argv)
    try:
        print(json.dumps([curriculum_summary(r) for r in args.runs], indent=1))
    except (FileNotFoundError, ValueError, KeyError) as e:
        print(f"curriculum_report: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
