#!/usr/bin/env python3
"""A folder of objects from outside the built-in families: pybullet_data's ``random_urdfs`` meshes.

    pip install pybullet          # ships pybullet_data with 1,000 procedurally generated shapes
    python scripts/random_urdfs.py --out runs/random_urdfs --count 500
    wgripper design --dataset runs/random_urdfs

Copies ``random_urdfs/NNN/NNN.obj`` for the first COUNT indices (in order, from --start) into OUT as
NNN.obj, **leaving out the 59 in KEPT_OUT**: they are kept for an independent judgement and are never
trained, tuned or selected on here. The shapes are generated, not scanned. A design run on the folder
designs on four fifths of it and judges on every fifth object (``wgripper.objects.parts``).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

KEPT_OUT = frozenset(
    "012 024 075 090 094 114 143 153 159 164 169 194 221 266 271 272 286 299 325 330 337 345 351 362 424 434 436 "
    "442 443 448 460 475 499 516 584 592 604 610 614 625 638 653 662 671 688 701 728 752 790 801 802 819 821 837 "
    "863 886 930 970 981".split()
)
"""random_urdfs indices kept for an independent judgement (issues 13 and 15): never copied."""
assert len(KEPT_OUT) == 59


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", required=True, help="folder to create (must not hold .obj files yet)")
    p.add_argument("--count", type=int, default=500, help="meshes to copy (default: %(default)s)")
    p.add_argument("--start", type=int, default=0, help="first random_urdfs index to consider (default: 0)")
    args = p.parse_args(argv)
    if args.count < 1:
        p.error(f"--count must be >= 1, got {args.count}")
    try:
        import pybullet_data
    except ImportError:
        p.error("pybullet_data is not installed: pip install pybullet (it ships the random_urdfs meshes)")
    source = Path(pybullet_data.getDataPath()) / "random_urdfs"
    if not source.is_dir():
        p.error(f"{source} does not exist: this pybullet build does not ship random_urdfs")
    out = Path(args.out)
    if out.is_dir() and any(out.glob("*.obj")):
        p.error(f"--out {out} already holds .obj files; choose an empty or new folder")
    names = sorted(d.name for d in source.iterdir() if d.is_dir() and d.name.isdigit() and int(d.name) >= args.start)
    chosen = [n for n in names if n not in KEPT_OUT][: args.count]
    if len(chosen) < args.count:
        p.error(f"only {len(chosen)} random_urdfs meshes from index {args.start} outside the kept-out 59")
    out.mkdir(parents=True, exist_ok=True)
    for n in chosen:
        shutil.copyfile(source / n / f"{n}.obj", out / f"{n}.obj")
    print(f"{len(chosen)} meshes ({chosen[0]}..{chosen[-1]}, the 59 kept out skipped) in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
