"""Flat and designed fingers on the same trials in wgripper and in MuJoCo (docs/protocol.md, "Validation").

Both engines replay one ``Scenario``; the report holds per-trial labels, per-trial agreement, the success of
each design in each engine and the paired designed-minus-flat gain per engine with a bootstrap interval
over objects. A gain that does not appear in the reference engine is not a gain. With ``nudge`` MuJoCo also
replays slightly moved poses, which measures how far MuJoCo agrees with itself: labels of trials on the
edge of success flip under any perturbation, so engine-vs-engine agreement is bounded by it (wgripper
replays them too, for its own self-agreement).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ..config import CONTACT_REVISION, PROTOCOL_VERSION, Preset, get_preset
from ..gripper.design import DesignSpace
from ..objects.mesh import PreparedObject
from ..sim.scenario import Scenario, make_scenario
from ..stats import paired_gains, success_table
from .mujoco_ref import DT as MUJOCO_DT, MujocoTrials, nudge_scenario, object_geometry, run_mujoco_trials

log = logging.getLogger(__name__)

DESIGNS = ("flat", "designed")


def _agreement(g_a: np.ndarray, s_a: np.ndarray, g_b: np.ndarray, s_b: np.ndarray,
               names: tuple[str, str] = ("wgripper", "mujoco")) -> dict:
    """Per-trial agreement of two runs' labels (arrays [O, T], bool): the fraction of equal labels, and how
    many trials only run a (``names[0]``) or only run b succeeded in."""
    a, b = names
    return {
        "grasp": float((g_a == g_b).mean()),
        "shake": float((s_a == s_b).mean()),
        "both": float(((g_a == g_b) & (s_a == s_b)).mean()),
        f"grasp_only_{a}": int((g_a & ~g_b).sum()),
        f"grasp_only_{b}": int((~g_a & g_b).sum()),
        f"shake_only_{a}": int((s_a & ~s_b).sum()),
        f"shake_only_{b}": int((~s_a & s_b).sum()),
    }


def consensus_agreement(ours: dict, ref_a: dict, ref_b: dict) -> dict:
    """Our labels against the two references where they agree with each other.

    Each argument maps 'grasp' and 'shake' to bool label arrays of the same trials (any shape, or lists of
    such arrays, one per row: they are pooled). Per label: 'trials', how many were compared; 'consensus',
    the share of them on which the two references give the same label; 'agreement', the fraction of those
    on which ours gives it too (None where the references agree on none). Where the references part,
    neither is the truth and a label of ours cannot be judged; where they agree, a label of ours against
    both is our simulator's error (docs/protocol.md, "Validation")."""
    out = {}
    for k in ("grasp", "shake"):
        def flat(x):
            parts = x[k] if isinstance(x[k], (list, tuple)) else [x[k]]
            return np.concatenate([np.asarray(a, dtype=bool).ravel() for a in parts]) if parts else np.zeros(0, bool)
        o, a, b = flat(ours), flat(ref_a), flat(ref_b)
        if not o.shape == a.shape == b.shape:
            raise ValueError(f"consensus_agreement: {k} labels of {o.size}, {a.size} and {b.size} trials; expected "
                             "the same trials in all three")
        both = a == b
        out[k] = {"trials": int(o.size), "consensus": float(both.mean()) if o.size else None,
                  "agreement": float((o == a)[both].mean()) if both.any() else None}
    return out


def trial_labels(grasp: np.ndarray, shake: np.ndarray) -> dict:
    """Per-trial labels of one design, [objects, trials]: grasp, shake and their score (grasp + shake) / 2."""
    return {"grasp": grasp, "shake": shake, "score": (grasp.astype(float) + shake.astype(float)) / 2.0}


def report_labels(report: dict, fingers: str, engine: str) -> tuple[np.ndarray, np.ndarray]:
    """(grasp, shake), bool arrays [objects, trials] in the report's object order, of one engine's labels
    ('wgripper', 'mujoco') of ``fingers`` ('flat', 'designed') in a cross-check report's 'trials' rows.
    A ValueError names a report whose rows leave trials out."""
    names = [o["name"] for o in report["objects"]]
    index = {n: i for i, n in enumerate(names)}
    shape = (len(names), int(report["trials_per_object"]))
    grasp, shake, seen = np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
    for t in report["trials"]:
        o, k = index[t["object"]], int(t["trial"])
        lab = t[fingers][engine]
        grasp[o, k], shake[o, k], seen[o, k] = bool(lab["grasp"]), bool(lab["shake"]), True
    if not seen.all():
        raise ValueError(f"{report.get('run', 'a cross-check report')}: trials missing from the cross-check")
    return grasp, shake


def object_geometries(objects: Sequence[PreparedObject], progress_fn: Callable[[str, int, int], None] | None = None
                      ) -> list:
    """MuJoCo's representation of each object (``mujoco_ref.object_geometry``), with progress as stage
    'object geometry' counted in objects."""
    geometries = []
    if progress_fn is not None:
        progress_fn("object geometry", 0, len(objects))
    for i, o in enumerate(objects):  # a coacd decomposition takes seconds per object (cached on disk)
        geometries.append(object_geometry(o))
        if progress_fn is not None:
            progress_fn("object geometry", i + 1, len(objects))
    return geometries


def crosscheck(
    objects: Sequence[PreparedObject],
    design: np.ndarray,
    trials: int,
    preset: str | Preset = "design",
    difficulty: float = 1.0,
    seed: int = 0,
    *,
    space: DesignSpace | None = None,
    scenario: Scenario | None = None,
    nudge: float = 0.0,
    nudge_angle: float = 0.1,
    resamples: int = 2000,
    envs_per_model: int = 16,
    device: str | None = None,
    progress_fn: Callable[[str, int, int], None] | None = None,
    mujoco_dt: float = MUJOCO_DT,
    bullet: bool = False,
) -> dict:
    """Run flat and designed fingers on the same trials in wgripper and MuJoCo and compare them.

    Args:
        objects: prepared objects.
        design: the designed fingers' normalised design vector, shape [space.size].
        trials: trials per object.
        preset: preset name or ``Preset``.
        difficulty: shake speed d [m/s] (presets with per-trial d, like `bench`, ignore it).
        seed: seed of the scenario (when ``scenario`` is not given) and of the nudge and the bootstrap.
        space: the design space of ``design`` (default: two independent fingers).
        scenario: the initial conditions to replay, arrays [len(objects), trials, ...] (default drawn from seed).
        nudge: if > 0, MuJoCo also replays every pose moved by this distance [m] and turned by ``nudge_angle``
            [deg] in random directions, and the report gains MuJoCo-vs-MuJoCo agreement ('self_agreement')
            and wgripper-vs-wgripper agreement on the same nudged poses ('wgripper_self_agreement').
        resamples: bootstrap resamples of the gain intervals (>= 2000 recommended).
        envs_per_model: MuJoCo trials side by side in one model.
        device: Warp device of the wgripper run.
        progress_fn: called as progress_fn(stage, done, total) with stage 'object geometry' (objects),
            'mujoco:flat' etc. (trials).
        mujoco_dt: MuJoCo's time step [s] (``mujoco_ref.DT`` by default).
        bullet: also replay the trials in Bullet, the second reference (``bullet_ref``; pybullet): its labels
            go in every row, and 'agreement_bullet', 'success' and 'gain' gain a 'bullet' entry; 'consensus'
            gives, per fingers, wgripper's agreement on the trials where MuJoCo and Bullet agree
            (``consensus_agreement``).

    Returns:
        A JSON-ready dict: 'trials' (per-trial labels of every engine and design), 'agreement',
        'success', 'gain', 'self_agreement' and 'wgripper_self_agreement' (with nudge), 'finger_pieces',
        'objects', 'timing'.
    """
    from ..sim.trials import run_trials

    space = space or DesignSpace()
    u = space.validate(design, "design")
    if u.ndim != 1:
        raise ValueError(f"design must be one design vector of length {space.size}, got shape {u.shape}")
    if not isinstance(trials, (int, np.integer)) or trials < 1:
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    if not (isinstance(resamples, (int, np.integer)) and resamples >= 1):
        raise ValueError(f"resamples must be a positive integer, got {resamples!r}")
    p = get_preset(preset)
    objects = list(objects)
    if scenario is None:
        scenario = make_scenario(objects, int(trials), p.trial, difficulty, seed)
    vectors = {"flat": space.neutral, "designed": u}

    t0 = time.perf_counter()
    ours = run_trials(np.stack([vectors[k] for k in DESIGNS]), objects, int(trials), difficulty, p, seed=seed,
                      design_space=space, device=device, scenario=scenario)
    wg_wall = time.perf_counter() - t0
    wg = {k: trial_labels(ours.grasp[i], ours.shake[i]) for i, k in enumerate(DESIGNS)}

    t0 = time.perf_counter()
    geometries = object_geometries(objects, progress_fn)
    geometry_s = time.perf_counter() - t0

    def replay(sc: Scenario, tag: str) -> dict[str, MujocoTrials]:
        out = {}
        for k in DESIGNS:
            cb = None if progress_fn is None else (lambda done, total, s=f"{tag}:{k}": progress_fn(s, done, total))
            if cb is not None:
                cb(0, int(sc.position.shape[0] * sc.position.shape[1]))
            out[k] = run_mujoco_trials(objects, sc, space.to_control(vectors[k]), p, envs_per_model=envs_per_model,
                                       geometries=geometries, progress_fn=cb, dt=mujoco_dt,
                                       warp=space.to_warp(vectors[k]) if space.warped else None)
        return out

    mj_runs = replay(scenario, "mujoco")
    mj = {k: trial_labels(r.grasp, r.shake) for k, r in mj_runs.items()}
    nudged = wg_nudged = None
    if nudge > 0:
        nudged_scenario = nudge_scenario(scenario, nudge, nudge_angle, seed)
        nudged_runs = replay(nudged_scenario, "mujoco_nudged")
        nudged = {k: trial_labels(r.grasp, r.shake) for k, r in nudged_runs.items()}
        # wgripper against itself on the same nudged poses: how far apart two runs of one engine are.
        ours_nudged = run_trials(np.stack([vectors[k] for k in DESIGNS]), objects, int(trials), difficulty, p,
                                 seed=seed, design_space=space, device=device, scenario=nudged_scenario)
        wg_nudged = {k: trial_labels(ours_nudged.grasp[i], ours_nudged.shake[i]) for i, k in enumerate(DESIGNS)}

    bt = bt_runs = None
    if bullet:
        from .bullet_ref import run_bullet_trials

        bt_runs = {}
        for k in DESIGNS:
            cb = None if progress_fn is None else (lambda done, total, s=f"bullet:{k}": progress_fn(s, done, total))
            bt_runs[k] = run_bullet_trials(objects, scenario, space.to_control(vectors[k]), p, geometries=geometries,
                                           fingers=mj_runs[k].fingers, progress_fn=cb)
        bt = {k: trial_labels(r.grasp, r.shake) for k, r in bt_runs.items()}

    rows = []
    for o, obj in enumerate(objects):
        for t in range(int(trials)):
            row = {"object": obj.name, "trial": t, "difficulty": float(scenario.difficulty[o, t])}
            for k in DESIGNS:
                row[k] = {"wgripper": {"grasp": bool(wg[k]["grasp"][o, t]), "shake": bool(wg[k]["shake"][o, t])},
                          "mujoco": {"grasp": bool(mj[k]["grasp"][o, t]), "shake": bool(mj[k]["shake"][o, t])}}
                if bt is not None:
                    row[k]["bullet"] = {"grasp": bool(bt[k]["grasp"][o, t]), "shake": bool(bt[k]["shake"][o, t])}
                if nudged is not None:
                    row[k]["mujoco_nudged"] = {"grasp": bool(nudged[k]["grasp"][o, t]),
                                               "shake": bool(nudged[k]["shake"][o, t])}
            rows.append(row)

    def table(labels: dict) -> dict:
        return success_table(labels["score"], labels["grasp"], labels["shake"])

    report = {
        "objects": [g.summary() for g in geometries],
        "object_count": len(objects), "trials_per_object": int(trials), "seed": seed,
        "difficulty": difficulty, "preset": p.name, "shake_turn_limit": p.trial.shake_turn_limit,
        "protocol_version": PROTOCOL_VERSION, "contact_revision": CONTACT_REVISION, "design_space": space.describe(),
        "trials": rows,
        "agreement": {k: _agreement(wg[k]["grasp"], wg[k]["shake"], mj[k]["grasp"], mj[k]["shake"]) for k in DESIGNS},
        "success": {"wgripper": {k: table(wg[k]) for k in DESIGNS}, "mujoco": {k: table(mj[k]) for k in DESIGNS}},
        "gain": {
            "wgripper": paired_gains(wg["designed"], wg["flat"], resamples=resamples, seed=seed),
            "mujoco": paired_gains(mj["designed"], mj["flat"], resamples=resamples, seed=seed),
            "resamples": int(resamples), "interval": "95% bootstrap over objects, trials nested",
        },
        "finger_pieces": {
            k: {"pieces": [f.count for f in r.fingers],
                "max_deviation_mm": max(f.max_deviation for f in r.fingers) * 1e3}
            for k, r in mj_runs.items()
        },
        "mujoco_hold_penetration_mm": {
            k: {"p95_grasped": (float(np.quantile(r.hold_penetration[r.grasp], 0.95)) * 1e3 if r.grasp.any() else None),
                "max": float(r.hold_penetration.max()) * 1e3}
            for k, r in mj_runs.items()
        },
        "mujoco_unstable_trials": {k: int(r.unstable.sum()) for k, r in mj_runs.items()},
        "mujoco": mj_runs["flat"].info,
    }
    if bt is not None:
        report["agreement_bullet"] = {
            k: {"wgripper": _agreement(wg[k]["grasp"], wg[k]["shake"], bt[k]["grasp"], bt[k]["shake"],
                                       ("wgripper", "bullet")),
                "mujoco": _agreement(mj[k]["grasp"], mj[k]["shake"], bt[k]["grasp"], bt[k]["shake"],
                                     ("mujoco", "bullet"))}
            for k in DESIGNS}
        report["consensus"] = {k: consensus_agreement(wg[k], mj[k], bt[k]) for k in DESIGNS}
        report["success"]["bullet"] = {k: table(bt[k]) for k in DESIGNS}
        report["gain"]["bullet"] = paired_gains(bt["designed"], bt["flat"], resamples=resamples, seed=seed)
        report["bullet"] = {**bt_runs["flat"].info,
                            "sim_s": sum(r.wall_time for r in bt_runs.values()),
                            "hold_penetration_p95_grasped_mm": {
                                k: (float(np.quantile(r.hold_penetration[r.grasp], 0.95)) * 1e3 if r.grasp.any()
                                    else None) for k, r in bt_runs.items()}}
    if nudged is not None:
        report["nudge"] = {"distance_m": nudge, "angle_deg": nudge_angle}
        report["self_agreement"] = {
            k: _agreement(mj[k]["grasp"], mj[k]["shake"], nudged[k]["grasp"], nudged[k]["shake"],
                          ("original", "nudged"))
            for k in DESIGNS
        }
        report["wgripper_self_agreement"] = {
            k: _agreement(wg[k]["grasp"], wg[k]["shake"], wg_nudged[k]["grasp"], wg_nudged[k]["shake"],
                          ("original", "nudged"))
            for k in DESIGNS
        }
        report["success"]["mujoco_nudged"] = {k: table(nudged[k]) for k in DESIGNS}
        report["gain"]["mujoco_nudged"] = paired_gains(nudged["designed"], nudged["flat"], resamples=resamples,
                                                       seed=seed)
    n = int(ours.grasp[0].size)
    mj_wall = sum(r.wall_time for r in mj_runs.values())
    mj_setup = sum(r.setup_time for r in mj_runs.values())
    report["timing"] = {
        "wgripper_s": wg_wall, "wgripper_sim_s": ours.wall_time,
        "wgripper_trials_per_s": 2 * n / ours.wall_time if ours.wall_time > 0 else None,
        "object_geometry_s": geometry_s,
        "mujoco_setup_s": mj_setup, "mujoco_sim_s": mj_wall,
        "mujoco_trials_per_s": 2 * n / mj_wall if mj_wall > 0 else None,
        "mujoco_trials_per_s_by_design": {k: r.trials_per_s for k, r in mj_runs.items()},
    }
    return report


def split_objects(cfg, split: str, max_objects: int | None = None, sampling=None) -> list[PreparedObject]:
    """The objects of design run config ``cfg`` in ``split``: 'test' and 'train' as the run split them
    (``design_run.run_objects``), 'all' the whole dataset; at most ``max_objects`` of them; sampled for
    contact as the run's physics says, or as ``sampling`` (``objects.mesh.ContactSampling``) asks."""
    from ..objects.datasets import load_dataset
    from ..search.design_run import run_objects

    if split not in ("test", "train", "all"):
        raise ValueError(f"split must be 'test', 'train' or 'all', got {split!r}")
    if split == "all":
        objs = load_dataset(cfg.dataset, seed=0, count=cfg.dataset_count or None,
                            sampling=sampling or cfg.protocol().sim.object_sampling()).objects
    else:
        train, test = run_objects(cfg, sampling)
        objs = (test if split == "test" else train).objects
    return objs[:max_objects] if max_objects else objs


def crosscheck_run(run, trials: int, *, split: str = "test", seed: int | None = None,
                   difficulty: float | None = None, max_objects: int | None = None,
                   protocol_overrides: dict | None = None, design: str | Path | None = None, **kwargs) -> dict:
    """``crosscheck`` of a finished design run's best design on the trials ``design_run.reevaluate`` would
    draw: the run's config, best design, objects of ``split`` ('test', 'train' or 'all'), target difficulty
    and held-out seed (``design_run.heldout_seed``, unless ``seed`` is given). A run made under another
    protocol version is refused. ``protocol_overrides`` (TrialConfig fields, e.g. ``shake_turn_limit``)
    replace the run's in both engines. ``design``: another design file of the run's design space to judge
    on those trials in place of its best design (e.g. ``RUN/reference_design.json``). ``kwargs`` go to
    ``crosscheck``. The report also names the run, its dataset, the split, the design and the overrides."""
    from ..config import get_preset
    from ..gripper.io import load_design

    cfg, u, space, objs, seed, difficulty = run_replay(run, trials, split=split, seed=seed, difficulty=difficulty,
                                                       max_objects=max_objects)
    if design is not None:
        u, other = load_design(design)
        if other != space:
            raise ValueError(f"design {design}: its design space ({other.describe()}) is not the run's "
                             f"({space.describe()})")
    overrides = dict(protocol_overrides or {})
    preset = get_preset(cfg.protocol(), **overrides)
    report = crosscheck(objs, u, trials, preset, difficulty, seed, space=space, **kwargs)
    return {"run": str(run), "dataset": cfg.dataset, "split": split,
            "design": str(design) if design is not None else "best_design.json",
            "protocol_overrides": overrides, **report}


def run_replay(run, trials: int, *, split: str = "test", seed: int | None = None, difficulty: float | None = None,
               max_objects: int | None = None) -> tuple:
    """(config, best design u, design space, objects, seed, difficulty) of the trials ``crosscheck_run``
    replays for a finished run (its arguments, the same defaults); a run made under another protocol
    version is refused."""
    from ..gripper.io import load_design
    from ..search.design_run import heldout_seed, load_run_config

    cfg = load_run_config(run, "its labels would be this version's; replay a run of this version")
    u, space = load_design(run)
    objs = split_objects(cfg, split, max_objects)
    if not objs:
        raise ValueError(f"{run}: no objects in split {split!r}")
    seed = seed if seed is not None else heldout_seed(cfg, trials)
    difficulty = difficulty if difficulty is not None else cfg.curriculum.target
    return cfg, u, space, objs, seed, difficulty


def turn_in_hand(times: np.ndarray, quat: np.ndarray,
                 start: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """How far an object turned from its orientation at ``start`` (the grasp test): (at the last time [deg],
    the most at any time from ``start`` on [deg], the world axis of that largest turn [unit]). The hand
    does not rotate, so this is its turn in the hand; ``TrialConfig.shake_turn_limit`` bounds the most.

    times: [n] s, recorded trajectory times (``run_trials`` / ``run_mujoco_trials`` with record_every);
    quat: [n, ..., 4] orientations (x, y, z, w) at those times. Returns arrays of shape quat.shape[1:-1]
    (the axis with a last dimension of 3; zero where the object did not turn).
    """
    times = np.asarray(times, dtype=float)
    quat = np.asarray(quat, dtype=float)
    if quat.ndim < 2 or quat.shape[0] != times.shape[0] or quat.shape[-1] != 4:
        raise ValueError(f"quat must have shape [{times.shape[0]}, ..., 4], got {quat.shape}")
    i0 = int(np.argmin(np.abs(times - start)))
    if abs(times[i0] - start) > 1e-6:
        raise ValueError(f"the trajectory has no sample at t = {start} s (nearest {times[i0]:.4f} s)")
    q = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    # The angle between two unit quaternions q0, q is 2 acos |q0 . q|.
    dot = np.abs(np.sum(q[i0:] * q[i0], axis=-1)).clip(0.0, 1.0)
    turn = np.degrees(2.0 * np.arccos(dot))
    j = turn.argmax(axis=0)
    q_most = np.take_along_axis(q[i0:], j[None, ..., None], axis=0)[0]
    # The relative rotation q_most * conj(q0), its vector part along the world axis of the turn.
    x0, x1 = -q[i0][..., :3], q_most[..., :3]
    w0, w1 = q[i0][..., 3:], q_most[..., 3:]
    vec = w1 * x0 + w0 * x1 + np.cross(x1, x0)
    norm = np.linalg.norm(vec, axis=-1, keepdims=True)
    axis = np.where(norm > 1e-12, vec / np.maximum(norm, 1e-12), 0.0)
    return turn[-1], turn.max(axis=0), axis
