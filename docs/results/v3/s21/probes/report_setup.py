"""Ad-hoc (session 21): the shared set-up of this folder's probes: one object's trials of a cross-check report."""
import json
import sys
from pathlib import Path

sys.path.insert(0, "scripts")
from replay_labels import report_inputs  # noqa: E402

from wgripper.sim.scenario import make_scenario  # noqa: E402
from wgripper.util import quiet_warp  # noqa: E402


def report_trials(report: str, names, fingers: str, overrides: dict | None = None):
    """(report, objects named ``names`` in the report's order, preset, trials per object, design vector, design
    space, scenario) for ``fingers`` 'flat' or 'designed', with ``overrides`` on the report's preset (2 ms)."""
    quiet_warp()
    rep = json.loads(Path(report).read_text())
    names = [names] if isinstance(names, str) else list(names)
    objs, preset, trials, _, u, space = report_inputs(rep, fingers, {"dt": 0.002, **(overrides or {})})
    objs = [o for o in objs if o.name in names]
    if not objs:
        raise SystemExit(f"none of {names} is in {report}")
    sc = make_scenario(objs, trials, preset.trial, float(rep["difficulty"]), int(rep["seed"]))
    return rep, objs, preset, trials, u, space, sc


def heldout_probe_args(doc: str | None = None):
    """The command line of the probes over one report's held-out trials: REPORT flat|designed [--max-objects N]
    [--out FILE]. Returns (args, report, objects, preset, trials per object, design vector, design space,
    scenario, MuJoCo's shake labels from the report [objects, trials])."""
    import argparse

    import numpy as np

    ap = argparse.ArgumentParser(description=doc)
    ap.add_argument("report")
    ap.add_argument("fingers", choices=("flat", "designed"))
    ap.add_argument("--max-objects", type=int, default=0)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    rep = json.loads(Path(a.report).read_text())
    names = [o["name"] for o in rep["objects"]][: a.max_objects or None]
    rep, objs, preset, trials, u, space, sc = report_trials(a.report, names, a.fingers)
    names = [o.name for o in objs]
    mj = np.zeros((len(names), trials), bool)
    for t in rep["trials"]:
        if t["object"] in names:
            mj[names.index(t["object"]), t["trial"]] = t[a.fingers]["mujoco"]["shake"]
    return a, rep, objs, preset, trials, u, space, sc, mj


def step_launches(sim, times):
    """Simulate ``sim``'s loaded batch (uncaptured) and yield, at each of ``times`` [s], (time, the kernel launches
    of the step taken there as (kernel, args, kwargs)), for replaying them on their real inputs."""
    import warp as wp

    orig = wp.launch
    i = 0
    for tt in times:
        target = int(round(tt / sim.sim.dt))
        while i < target:
            sim._step(i % 2)
            i += 1
        launches = []

        def record(kernel, *a, **k):
            launches.append((kernel, a, k))
            return orig(kernel, *a, **k)

        wp.launch = record
        try:
            sim._step(i % 2)
        finally:
            wp.launch = orig
        i += 1
        yield tt, launches
