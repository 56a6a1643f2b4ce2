"""Ad-hoc (session 23): the shared set-up of this folder's stepping probes: one object's trials of a cross-check
report loaded into an uncaptured ``TrialSimulator``, with ``field=value`` overrides on the report's preset."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "s21" / "probes"))
from report_setup import report_trials  # noqa: E402

from wgripper.sim import trials as T  # noqa: E402
from wgripper.sim.layout import WorldLayout  # noqa: E402


def number(v: str):
    """'3' -> 3, '0.5' -> 0.5: an override's value as SimConfig / TrialConfig type it."""
    try:
        return int(v)
    except ValueError:
        return float(v)


def loaded_sim(report: str, name: str, fingers: str, args):
    """(report, objects, preset, trials, design vector, design space, scenario, overrides, simulator) for the
    report's trials of object ``name`` with ``fingers``; ``args``: 'field=value' strings."""
    over = {k: number(v) for k, v in (a.split("=") for a in args)}
    rep, objs, preset, trials, u, space, sc = report_trials(report, name, fingers, over)
    d, o, t = WorldLayout(1, 1, trials).decode()
    sim = T.TrialSimulator(trials, preset.sim)
    sim.load(d, o, t, objs, space.to_control(np.atleast_2d(u)), sc, preset.trial)
    return rep, objs, preset, trials, u, space, sc, over, sim
