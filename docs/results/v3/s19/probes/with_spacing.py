"""Ad-hoc (session 19): run a probe with the finger-surface samples FINGER_SPACING [m] apart instead of
``geometry.FINGER_SAMPLE_SPACING`` (4 mm), or each object's distance grid finer (``geometry.SDF_CELLS`` 40,
``SDF_SPACING`` 1.5-3 mm):

    FINGER_SPACING=0.002 python docs/results/v3/s19/probes/with_spacing.py PROBE.py ARGS...
    SDF_CELLS=80 SDF_SPACING=0.00075,0.0015 python docs/results/v3/s19/probes/with_spacing.py PROBE.py ARGS...
"""
import os
import runpy
import sys

import wgripper.sim.geometry as geometry

if "FINGER_SPACING" in os.environ:
    geometry.FINGER_SAMPLE_SPACING = float(os.environ["FINGER_SPACING"])
if "SDF_CELLS" in os.environ:  # the object's distance grid: cells along its largest extent, and the spacing's bounds
    geometry.SDF_CELLS = int(os.environ["SDF_CELLS"])
    geometry.SDF_SPACING = tuple(float(x) for x in os.environ["SDF_SPACING"].split(","))
sys.argv = sys.argv[1:]
runpy.run_path(sys.argv[0], run_name="__main__")
