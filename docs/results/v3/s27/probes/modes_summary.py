"""Failure modes of each engine from trace_crosscheck reports: marginal shares per engine, as a markdown table.

    python docs/results/v3/s27/probes/modes_summary.py docs/results/v3/s27/trace_*.json
"""
import json
import sys
from collections import Counter
from pathlib import Path

MODES = ["success", "missed", "lift", "shake: swing", "shake: roll", "shake: slip along the pad", "shake: slip down",
         "shake: release"]


def bucket(mode: str) -> str:
    return "lift" if mode.startswith("lift") else mode


print("| set | fingers | engine | trials | " + " | ".join(MODES) + " |")
print("|---|---|---|---|" + "---|" * len(MODES))
for path in sys.argv[1:]:
    rep = json.loads(Path(path).read_text())
    name = Path(rep["run"]).name.split("-")[0]
    for engine in ("wgripper", "mujoco"):
        c = Counter(bucket(t[engine]) for t in rep["per_trial"])
        n = sum(c.values())
        print(f"| {name} | {rep['fingers']} | {engine} | {n} | " + " | ".join(f"{c[m] / n:.3f}" for m in MODES) + " |")
