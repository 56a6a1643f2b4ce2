"""Means of the sweeps/ files: all rows, flat, designed, and per (D, dataset[, fingers]).  python sweep_means.py ../sweeps/*.txt"""
import sys, collections
for fn in sys.argv[1:]:
    rows = [l.split() for l in open(fn) if l.strip() and not l.startswith("#")]
    g = collections.defaultdict(list)
    for r in rows:
        name, f = r[0], r[1]
        ws, ms, ag, asg = map(float, r[2:6])
        grp = ("d2" if ("d2" in name) else "d1") + "_" + ("adv" if "advers" in name else "bot" if "bottl" in name else "xbx" if "xbox" in name else "box")
        for key in ("all", f, grp, grp + "_" + f):
            g[key].append((ag, asg, ws - ms))
    print(fn, len(rows), "rows;", "(grasp agr, shake agr, wg-mj shake)")
    for k in sorted(g):
        v = list(zip(*g[k]))
        print(f"   {k:18s} n={len(g[k]):2d} grasp {sum(v[0])/len(v[0]):.3f} shake {sum(v[1])/len(v[1]):.3f} bias {sum(v[2])/len(v[2]):+.3f}")
