"""Ad-hoc (session 21): where wgripper's shake labels part from the references' consensus, by set and by object:
over-holds (wgripper holds what both drop) and under-holds (it drops what both hold), and how many of those
are decided at the grasp (lifted by wgripper and by neither reference, or the other way round).

    python docs/results/v3/s21/probes/errors.py FILE.jsonl [...]   (s19/probes/wg_consensus.py outputs)
"""
"""Error directions of wgripper on the consensus, by set and object: over-holds vs under-holds."""
import json, sys
from collections import defaultdict
from pathlib import Path
import numpy as np
files = sys.argv[1:]
sets = defaultdict(lambda: np.zeros(8, int)); objs = defaultdict(lambda: np.zeros(3, int))
seen = set()
for f in files:
    for r in map(json.loads, Path(f).read_text().splitlines()):
        if r["row"] in seen: continue
        seen.add(r["row"])
        row = json.loads(Path(r["row"]).read_text()); rep = json.loads(Path(row["report"]).read_text())
        n = len(row["objects"])
        mj = np.array(row["labels"]["mujoco"]["shake"], bool).reshape(n, -1)
        bt = np.array(row["labels"]["bullet"]["shake"], bool).reshape(n, -1)
        w = np.array(r["dt"]["0.002"]["labels"], bool).reshape(n, -1)
        c = mj == bt
        key = (rep["dataset"], row["difficulty"], row["fingers"])
        over = (w & ~mj & c); under = (~w & mj & c)
        # The grasp labels: an over-hold is grasp-level where both references failed to lift what wgripper lifted.
        mjg, btg = (np.array(row["labels"][e]["grasp"], bool).reshape(n, -1) for e in ("mujoco", "bullet"))
        wg = np.array(r["dt"]["0.002"]["grasp_labels"], bool).reshape(n, -1)
        gc = mjg == btg
        sets[key] += [c.sum(), (w == mj)[c].sum(), over.sum(), under.sum(), (over & ~mjg & ~btg & wg).sum(),
                      (under & ~wg & mjg & btg).sum(), (gc & (wg != mjg)).sum(), gc.sum()]
        for o, name in enumerate(row["objects"]):
            objs[(rep["dataset"], name, row["fingers"], row["difficulty"])] += [c[o].sum(), over[o].sum(), under[o].sum()]
tot = np.array(list(sets.values())).sum(0)
print("rows", len(seen), "consensus", tot[0], "agree", round(tot[1] / tot[0], 4), "over-holds", tot[2], "under-holds", tot[3],
      "| grasp-level: over", tot[4], "under", tot[5], "| grasp labels unlike the references' where they agree:", tot[6], "of", tot[7])
for k, t in sorted(sets.items()):
    print(f"{k[0]:12s} D={k[1]:g} {k[2]:9s} cons {t[0]:4d} agree {t[1]/t[0]:.3f} over {t[2]:3d} (grasp-level {t[4]:2d}) "
          f"under {t[3]:3d} (grasp-level {t[5]:2d}) grasp {t[6]:2d} of {t[7]}")
print("worst objects:")
for k, t in sorted(objs.items(), key=lambda kv: -(kv[1][1] + kv[1][2]))[:25]:
    print(" ", k, "cons", t[0], "over", t[1], "under", t[2])
