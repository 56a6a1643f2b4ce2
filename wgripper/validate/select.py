"""Choose a finished design run's fingers in the reference engine, on training objects.

A design search optimises wgripper's success, and an optimiser finds every flaw of its simulator. This
stage takes the designs the search passed through (its final design and its incumbent every ``every``
generations, from the run's trial logs), replays them and the flat fingers in stock MuJoCo on the same
fresh trials of the run's *training* objects, and keeps the one with the largest paired gain over flat
fingers there, if that gain's 95% interval over objects lies above zero; else it keeps the flat fingers.
wgripper's gains on the same trials are reported beside. The held-out objects are not touched, so the
choice can then be judged on them in both engines (``crosscheck_run(..., design=...)``) like any design.

    report = reference_select("runs/adversarial", trials=8, max_objects=20)
    report["chosen"]           # 'final', 'generation 40', ... or 'flat'
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from ..gripper.design import DesignSpace
from ..stats import paired_gains

SELECTION = "reference_selection.json"
"""The report of ``reference_select`` in the run directory."""
REFERENCE_DESIGN = "reference_design.json"
"""The design ``reference_select`` kept (the flat fingers' vector when none beat them), a design file."""
REFERENCE_FINGERS = "reference_fingers"
"""The kept design's printable fingers (``wgripper export``'s files) in the run directory."""
SELECT_SEED_OFFSET = 7717
"""Added to the run's held-out seed for the selection trials: fresh poses, never the search's or the
held-out judgement's."""


def run_candidates(run: str | Path, space: DesignSpace, best: np.ndarray, every: int = 10) -> list[tuple[str, np.ndarray]]:
    """The designs a finished run passed through, as (label, design vector): its final design ('final'),
    then the incumbent of every ``every``-th generation's trial log ('generation N', ``trials/gen_NNNN.npz``,
    the batch's last design), skipping repeats and the flat fingers. A run without trial logs (``--method
    gen``) gives its final design alone."""
    if not (isinstance(every, (int, np.integer)) and every >= 1):
        raise ValueError(f"every must be a positive integer, got {every!r}")
    from ..search.design_run import logged_incumbent

    found = [("final", np.asarray(best, dtype=float))]
    logs = sorted(Path(run, "trials").glob("gen_*.npz"))
    for path in logs:
        generation = int(path.stem.split("_")[1])
        if generation % every and path != logs[-1]:
            continue
        u = logged_incumbent(path).astype(float)
        if u.shape != (space.size,):
            raise ValueError(f"{path}: design of length {u.shape[-1]}, expected {space.size} for this run's space")
        found.append((f"generation {generation}", u))
    out: list[tuple[str, np.ndarray]] = []
    for label, u in found:
        # Logs hold float32: a design equal to one already listed to that precision is a repeat.
        if np.allclose(u, space.neutral, atol=1e-6) or any(np.allclose(u, v, atol=1e-6) for _, v in out):
            continue
        out.append((label, np.clip(u, 0.0, 1.0)))
    return out


def choose(gains: dict[str, dict]) -> str:
    """The rule of ``reference_select``: of candidates' paired gains over flat fingers ({label: {'score',
    'score_ci'}}), the label with the largest gain whose interval lies above zero; 'flat' if none does
    (ties go to the first listed)."""
    clear = [label for label, g in gains.items() if g["score_ci"][0] > 0.0]
    return max(clear, key=lambda label: gains[label]["score"]) if clear else "flat"


def reference_select(
    run: str | Path,
    *,
    trials: int = 8,
    max_objects: int | None = 20,
    every: int = 10,
    seed: int | None = None,
    resamples: int = 2000,
    envs_per_model: int = 16,
    device: str | None = None,
    progress_fn: Callable[[str, int, int], None] | None = None,
) -> dict:
    """Replay a run's candidate designs (``run_candidates``) and flat fingers on the same trials of its
    training objects in MuJoCo and in wgripper, and choose in MuJoCo.

    Args:
        run: a finished design-run directory.
        trials: trials per training object.
        max_objects: use the first N training objects (None: all; a coacd decomposition of a concave
            object takes seconds, cached on disk).
        every: candidates are the incumbents of every ``every``-th generation, and the final design.
        seed: scenario seed (default: the run's held-out seed plus ``SELECT_SEED_OFFSET``).
        resamples: bootstrap resamples of the intervals over objects.
        envs_per_model: MuJoCo trials side by side in one model.
        device: Warp device of the wgripper replay.
        progress_fn: called as progress_fn(stage, done, total).

    Returns:
        A JSON-ready report: 'chosen' (a candidate's label or 'flat'), 'design' (its vector), 'rule',
        'candidates' (per label: the generation, MuJoCo and wgripper success and paired gain over flat
        with intervals), 'flat' (success in each engine), the objects, trials, seed and timing.
    """
    from ..config import get_preset
    from ..sim.scenario import make_scenario
    from ..sim.trials import run_trials
    from ..stats import success_table
    from .crosscheck import object_geometries, run_replay, trial_labels
    from .mujoco_ref import run_mujoco_trials

    if not (isinstance(trials, (int, np.integer)) and trials >= 1):
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    if max_objects is not None and not (isinstance(max_objects, (int, np.integer)) and max_objects >= 2):
        raise ValueError(f"max_objects must be at least 2 (the interval resamples objects), got {max_objects!r}")
    t0 = time.perf_counter()
    cfg, best, space, objs, held_seed, difficulty = run_replay(run, trials, split="train", max_objects=max_objects)
    if len(objs) < 2:
        raise ValueError(f"{run}: {len(objs)} training object(s); the choice needs at least 2 to resample")
    seed = held_seed + SELECT_SEED_OFFSET if seed is None else int(seed)
    preset = get_preset(cfg.protocol())
    scenario = make_scenario(objs, int(trials), preset.trial, difficulty, seed)
    candidates = run_candidates(run, space, best, every)
    vectors = [space.neutral] + [u for _, u in candidates]

    ours = run_trials(np.stack(vectors), objs, int(trials), difficulty, preset, seed=seed, design_space=space,
                      device=device, scenario=scenario)
    geometries = object_geometries(objs, progress_fn)
    mj = []
    for k, u in enumerate(vectors):
        stage = "mujoco:flat" if k == 0 else f"mujoco:{candidates[k - 1][0]}"
        cb = None if progress_fn is None else (lambda done, total, s=stage: progress_fn(s, done, total))
        mj.append(run_mujoco_trials(objs, scenario, space.to_control(u), preset, envs_per_model=envs_per_model,
                                    geometries=geometries, progress_fn=cb,
                                    warp=space.to_warp(u) if space.warped else None))

    wg = [trial_labels(ours.grasp[k], ours.shake[k]) for k in range(len(vectors))]
    ref = [trial_labels(r.grasp, r.shake) for r in mj]
    rows = {}
    for k, (label, u) in enumerate(candidates, start=1):
        rows[label] = {
            "generation": None if label == "final" else int(label.split()[1]),
            "design": u.tolist(),
            "mujoco": {"success": success_table(ref[k]["score"], ref[k]["grasp"], ref[k]["shake"]),
                       "gain": paired_gains(ref[k], ref[0], resamples=resamples, seed=seed)},
            "wgripper": {"success": success_table(wg[k]["score"], wg[k]["grasp"], wg[k]["shake"]),
                         "gain": paired_gains(wg[k], wg[0], resamples=resamples, seed=seed)},
        }
    chosen = choose({label: r["mujoco"]["gain"] for label, r in rows.items()})
    design = space.neutral if chosen == "flat" else np.asarray(rows[chosen]["design"])
    return {
        "run": str(run), "dataset": cfg.dataset, "split": "train", "object_count": len(objs),
        "objects": [o.name for o in objs], "trials_per_object": int(trials), "seed": seed,
        "difficulty": float(difficulty), "preset": preset.name,
        "rule": ("the candidate with the largest paired MuJoCo gain over flat fingers on these training trials "
                 "whose 95% interval over objects lies above zero; flat fingers if none"),
        "chosen": chosen, "design": np.asarray(design, dtype=float).tolist(),
        "flat": {"mujoco": success_table(ref[0]["score"], ref[0]["grasp"], ref[0]["shake"]),
                 "wgripper": success_table(wg[0]["score"], wg[0]["grasp"], wg[0]["shake"])},
        "candidates": rows,
        "interval": "95% bootstrap over objects, trials nested",
        "timing": {"total_s": time.perf_counter() - t0, "wgripper_sim_s": ours.wall_time,
                   "mujoco_sim_s": sum(r.wall_time for r in mj), "mujoco_setup_s": sum(r.setup_time for r in mj)},
    }


HELDOUT = "reference_heldout.json"
"""The held-out judgement of the kept design in both engines (a ``crosscheck_run`` report)."""


def reference_stage(run: str | Path, *, trials: int = 8, max_objects: int | None = 20, every: int = 10,
                    heldout_trials: int = 8, resamples: int = 2000, envs_per_model: int = 16,
                    device: str | None = None, progress_fn: Callable[[str, int, int], None] | None = None
                    ) -> tuple[dict, dict | None]:
    """``reference_select`` on a run, written into it (``SELECTION``, ``REFERENCE_DESIGN``, the kept fingers
    exported into ``REFERENCE_FINGERS``); then, unless ``heldout_trials`` is 0, the kept design judged
    against flat fingers on the run's held-out trials in both engines (``crosscheck_run``: the trials
    ``RUN/crosscheck.json`` replays at that many trials per object), written as ``HELDOUT``. Returns
    (selection report, held-out report or None)."""
    from ..gripper.io import load_design, save_design
    from ..gripper.presets import get_gripper
    from ..search.design_run import export_run_fingers, load_run_config
    from ..util import write_json
    from .crosscheck import crosscheck_run

    run = Path(run)
    _, space = load_design(run)
    report = reference_select(run, trials=trials, max_objects=max_objects, every=every, resamples=resamples,
                              envs_per_model=envs_per_model, device=device, progress_fn=progress_fn)
    kept = report["candidates"].get(report["chosen"], {})
    save_design(run / REFERENCE_DESIGN, report["design"], space, selected_by="mujoco, training objects",
                chosen=report["chosen"], generation=kept.get("generation"),
                mujoco_training_gain=kept.get("mujoco", {}).get("gain"))
    # The kept fingers, printable, with the run's gripper's mount (as the run exports its best design).
    cfg = load_run_config(run, "its designs were searched under another version; choose among this version's")
    report["fingers"] = export_run_fingers(np.asarray(report["design"]), space, run / REFERENCE_FINGERS,
                                           mount=get_gripper(cfg.gripper).mount)
    write_json(run / SELECTION, report)
    if not heldout_trials:
        return report, None
    held = crosscheck_run(run, heldout_trials, design=run / REFERENCE_DESIGN, resamples=resamples,
                          envs_per_model=envs_per_model, device=device, progress_fn=progress_fn)
    held["reference_choice"] = report["chosen"]
    write_json(run / HELDOUT, held)
    return report, held
