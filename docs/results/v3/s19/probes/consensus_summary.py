"""Ad-hoc (session 19): pool wg_consensus.py lines: wgripper's shake agreement at each step with MuJoCo, Bullet and
the references' consensus, overall, by fingers and by (dataset, D, fingers).

    python docs/results/v3/s19/probes/consensus_summary.py FILE.jsonl [--base FILE.jsonl]

With --base, FILE's rows are compared with the same rows of --base (a knob against the defaults)."""
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np


def load(path):
    return {r["row"]: r for r in map(json.loads, Path(path).read_text().splitlines()) if r}


def group_name(r):
    row = json.loads(Path(r["row"]).read_text())
    return f"{row['objects'][0].split('/')[0]} D={r['difficulty']:g} {r['fingers']}"


def pool(rows, dt):
    n = c = agree_mj = agree_b = agree_c = 0
    for r in rows:
        row = json.loads(Path(r["row"]).read_text())
        mj = np.array(row["labels"]["mujoco"]["shake"], bool).ravel()
        bt = np.array(row["labels"]["bullet"]["shake"], bool).ravel()
        s = np.array(r["dt"][dt]["labels"], bool)
        cons = mj == bt
        n += mj.size
        c += cons.sum()
        agree_mj += (s == mj).sum()
        agree_b += (s == bt).sum()
        agree_c += (s == mj)[cons].sum()
    return {"trials": int(n), "consensus_trials": int(c), "vs_mujoco": round(agree_mj / n, 3),
            "vs_bullet": round(agree_b / n, 3), "vs_consensus": round(agree_c / c, 3)}


def main():
    rows = load(sys.argv[1])
    if "--base" in sys.argv:
        base = load(sys.argv[sys.argv.index("--base") + 1])
        for k, r in rows.items():
            for dt in r["dt"]:
                print(Path(k).name[:62], dt, "knob", pool([r], dt)["vs_consensus"], "base", pool([base[k]], dt)["vs_consensus"])
        return
    dts = list(next(iter(rows.values()))["dt"])
    groups = defaultdict(list)
    for r in rows.values():
        groups[group_name(r)].append(r)
        groups[f"all {r['fingers']}"].append(r)
        groups["all"].append(r)
    out = {g: {dt: pool(rs, dt) for dt in dts} for g, rs in sorted(groups.items())}
    print(json.dumps(out, indent=1))
    for g, d in out.items():
        print(f"{g:28s}", "  ".join(f"{dt}: cons {v['vs_consensus']:.3f} mj {v['vs_mujoco']:.3f} b {v['vs_bullet']:.3f}"
                                    for dt, v in d.items()), file=sys.stderr)


if __name__ == "__main__":
    main()
