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


def kernel_variants(paths):
    """Each path, a copy of ``kernels/finger_contact.py`` (a variant), imported as its own module."""
    import importlib.util

    mods = []
    for k, path in enumerate(paths):
        spec = importlib.util.spec_from_file_location(f"wgripper.kernels.fcvar{k}", path)
        m = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = m
        spec.loader.exec_module(m)
        mods.append(m)
    return mods


def bench_batch():
    """The loaded (uncaptured) simulator of the bench batch the kernel probes time, and its preset: 64 worlds, the
    bench objects with flat fingers and one random design (seeded), d = 1.0."""
    import numpy as np

    from wgripper.config import get_preset
    from wgripper.gripper.design import DesignSpace
    from wgripper.objects.datasets import load_dataset
    from wgripper.sim import trials as T
    from wgripper.sim.layout import WorldLayout

    p = get_preset("bench")
    objects = load_dataset("bench").objects
    space = DesignSpace()
    rng = np.random.default_rng(0)
    designs = np.stack([space.neutral] + [rng.uniform(0, 1, len(space.neutral)) for _ in range(1)])
    per = 64 // (len(objects) * len(designs))
    layout = WorldLayout(len(designs), len(objects), per)
    sc = make_scenario(objects, per, p.trial, 1.0, 0)
    d, o, t = layout.decode()
    sim = T.get_simulator(layout.world_count, p.sim)
    sim.load(d, o, t, objects, space.to_control(designs), sc, p.trial)
    return sim, p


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
