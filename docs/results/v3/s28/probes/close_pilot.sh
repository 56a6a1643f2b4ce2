#!/bin/bash
# Session 28's close-pair pilot as run (seed 0 only; seeds 1 and 2 were not trained: about 50 min each beside
# other jobs, and seed 0 showed no change).
cd "$(dirname "$0")/../../../../.."
. .venv/bin/activate
wgripper gen add-logs --data runs/gen35/data_lf0 --runs runs/s23/bottles-es-s0 runs/s23/boxes-es-s0 --scenarios 150 --seed 0 --out runs/gen35/data_lf0_close
wgripper gen train --data runs/gen35/data_lf0_close --out runs/gen35/lf0_gen_close --hidden 32 --seed 0 --pair-weight 1
python docs/results/v3/s28/probes/paired_by_distance.py --data runs/gen35/data_lf0 --models runs/gen35/lf0_gen_close --out docs/results/v3/s28/paired_by_distance_lf0_close.json
python docs/results/v3/s28/probes/screen_quality.py runs/s23/adversarial-es-s0 --models close0=runs/gen35/lf0_gen_close --out docs/results/v3/s28/screen_adversarial_close0.json
