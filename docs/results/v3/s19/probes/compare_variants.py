"""Ad-hoc (session 19): wg_consensus.py lines of a variant (a knob, a patch) against the defaults' lines of the same
rows (``wg_consensus.jsonl``): per row, agreement with the consensus at the variant's step and the defaults'
at 2 ms, and how much of the variant's labels match the defaults' at 2 ms and at 0.5 ms.

    python docs/results/v3/s19/probes/compare_variants.py BASE.jsonl VARIANT.jsonl [VARIANT.jsonl ...]
"""
import json
import sys
from pathlib import Path

import numpy as np


def load(path):
    return {r["row"]: r for r in map(json.loads, Path(path).read_text().splitlines()) if r}


base = load(sys.argv[1])
for path in sys.argv[2:]:
    print(Path(path).stem)
    tot = {}
    for k, r in load(path).items():
        b = base[k]
        row = json.loads(Path(k).read_text())
        mj = np.array(row["labels"]["mujoco"]["shake"], bool).ravel()
        cons = mj == np.array(row["labels"]["bullet"]["shake"], bool).ravel()
        b2, b5 = (np.array(b["dt"][d]["labels"], bool) for d in ("0.002", "0.0005"))
        for dt, v in r["dt"].items():
            s = np.array(v["labels"], bool)
            vals = ((s == mj)[cons].mean(), (b2 == mj)[cons].mean(), (s == b2).mean(), (s == b5).mean())
            t = tot.setdefault(dt, [0, 0, 0, 0, 0, 0])
            t[0] += (s == mj)[cons].sum(); t[1] += (b2 == mj)[cons].sum(); t[2] += cons.sum()
            t[3] += (s == b2).sum(); t[4] += (s == b5).sum(); t[5] += s.size
            print(f"  {Path(k).name[11:50]:40s} {r['fingers']:8s} dt {dt}: consensus {vals[0]:.3f} (defaults at 2 ms "
                  f"{vals[1]:.3f}); labels as defaults' 2 ms {vals[2]:.3f}, 0.5 ms {vals[3]:.3f}")
    for dt, t in tot.items():
        print(f"  pooled dt {dt}: consensus {t[0] / t[2]:.3f} (defaults at 2 ms {t[1] / t[2]:.3f}); labels as defaults' "
              f"2 ms {t[3] / t[5]:.3f}, 0.5 ms {t[4] / t[5]:.3f}")
