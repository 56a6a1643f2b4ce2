"""Ad-hoc (session 21): write the two variants of ``kernels/finger_contact.py`` that ``kernel_split.py`` times and
counts with: ``fc_loop1only.py`` (eval_finger_samples returns after its first loop, the culling and distance
lookups) and ``fc_count.py`` (the same, writing per (world, finger) how many groups, tiles and samples it looked up
and how many touch into twist_out[..., 0:4]).

    python docs/results/v3/s21/probes/kernel_variants.py OUT_DIR
"""
import sys
from pathlib import Path

src = Path("kernels/finger_contact.py").read_text()
out = Path(sys.argv[1])
out.mkdir(parents=True, exist_ok=True)
ret = ("    if m == 0:\n        return\n\n    # Loop 2: the forces.", "    if m >= 0:\n        return\n\n    # Loop 2: the forces.")
assert ret[0] in src
(out / "fc_loop1only.py").write_text(src.replace(*ret))
i0 = src.index("def eval_finger_samples(")
body = src[i0:]
for old, new in (
    ("    for group in range(count / (TILE * GROUP)):\n        g_world",
     "    n_groups = int(0)\n    n_tiles = int(0)\n    n_samples = int(0)\n    for group in range(count / (TILE * GROUP)):\n        g_world"),
    ("            g_covered, d_g = object_distance_bound(", "            n_groups += 1\n            g_covered, d_g = object_distance_bound("),
    ("                            t_covered, d_t = object_distance_bound(",
     "                            n_tiles += 1\n                            t_covered, d_t = object_distance_bound("),
    ("                                        d, grad = finger_sample_depth(X_inv, q, sdf, start, origin, spacing, dims)\n",
     "                                        d, grad = finger_sample_depth(X_inv, q, sdf, start, origin, spacing, dims)\n"
     "                                        n_samples += 1\n"),
    (ret[0], "    twist_out[world, finger, 0] = float(n_groups)\n    twist_out[world, finger, 1] = float(n_tiles)\n"
             "    twist_out[world, finger, 2] = float(n_samples)\n    twist_out[world, finger, 3] = float(m)\n" + ret[1]),
):
    assert old in body, old
    body = body.replace(old, new, 1)
(out / "fc_count.py").write_text(src[:i0] + body)
print(f"wrote {out / 'fc_loop1only.py'} and {out / 'fc_count.py'}")
