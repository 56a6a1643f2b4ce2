#!/bin/bash
cd /work/main
. .venv/bin/activate
for s in 0 1 2; do
  wgripper gen resplit --data runs/gen35/data --out runs/gen35/data_lf$s --seed $s > runs/gen35/resplit_$s.log 2>&1
  wgripper gen train --data runs/gen35/data_lf$s --out runs/gen35/lf${s}_gen --hidden 32 --seed $s > runs/gen35/lf${s}_gen.log 2>&1
  wgripper gen train --data runs/gen35/data_lf$s --out runs/gen35/lf${s}_gen_pair --hidden 32 --seed $s --pair-weight 1 > runs/gen35/lf${s}_gen_pair.log 2>&1
done
echo "train done at $(date)"
