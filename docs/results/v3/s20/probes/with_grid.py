"""Ad-hoc (session 20): run a probe with each object's distance grid set by the environment:

    SDF_CELLS=80 SDF_SPACING=0.00075,0.0015 SDF_EXACT_BAND=2 python docs/results/v3/s20/probes/with_grid.py PROBE.py ARGS...

(``geometry.SDF_CELLS``, ``SDF_SPACING``, ``SDF_EXACT_BAND``; session 19's ``with_spacing.py`` set the first two and
built every node from the mesh.)
"""
import os
import runpy
import sys

import wgripper.sim.geometry as geometry

if "SDF_CELLS" in os.environ:
    geometry.SDF_CELLS = int(os.environ["SDF_CELLS"])
if "SDF_SPACING" in os.environ:
    geometry.SDF_SPACING = tuple(float(x) for x in os.environ["SDF_SPACING"].split(","))
if "SDF_EXACT_BAND" in os.environ:
    geometry.SDF_EXACT_BAND = int(os.environ["SDF_EXACT_BAND"])
sys.argv = sys.argv[1:]
runpy.run_path(sys.argv[0], run_name="__main__")
