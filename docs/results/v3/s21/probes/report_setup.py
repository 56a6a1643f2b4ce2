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
