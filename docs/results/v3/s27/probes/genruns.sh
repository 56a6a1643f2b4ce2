#!/bin/bash
cd /work/main
. .venv/bin/activate
for s in 0 1 2; do
  for v in gen_pair gen; do
    python scripts/reproduce_fig2.py --datasets adversarial --methods gen --model runs/gen35/lf${s}_$v --seeds $s --out runs/s27g_$v > runs/s27g_${v}_s$s.log 2>&1
    echo "$v s$s done $(date)"
  done
done
