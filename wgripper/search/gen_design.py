"""``wgripper design --method gen``: fingers from the learned model, checked in the simulator on a small budget.

1. Clouds of ``surrogate.objects`` training objects in ``surrogate.poses`` protocol poses each at d = D.
2. ``surrogate.starts`` designs (neutral and perturbations of it) climb the ensemble's score together
   (``Surrogate.ascend``), each within its trust region.
3. The ``surrogate.check`` best by the model (and, in the first round, neutral) are simulated on training
   objects at d = D; the model is fitted to those trials (GEN: node positions and decoder) and step 2
   runs again, ``surrogate.rounds`` times in all. Every round's check has the same objects, trials and
   seed, ``surrogate.check_trials`` trials at most all together; the candidate that scores best there is
   the design. If that is neutral, the run says so and keeps flat fingers.
4. The held-out judgement, robustness and export of every design run (``judge_and_export``).

Run directory: as a CMA-ES run's, with ``gen_search.json`` (every start's prediction, the checked designs'
predictions, both the score the ascent climbs and the members' mean, beside their simulated scores; each
round's prediction for neutral; timings) and ``gen_search.png`` instead of the generation log
and checkpoint. The search takes seconds to minutes, so it is not checkpointed: a resumed run that has no
summary searches again, with the same result.
"""

from __future__ import annotations

import json
import logging
import time
from functools import partial
from pathlib import Path
from typing import Callable

import numpy as np

from ..gripper.io import BEST_DESIGN, save_design
from ..sim.executor import BatchRequest, evaluate_with_progress
from ..util import atomic_write_text, write_json
from .surrogate import Surrogate, load_ensemble, merge_rows, starts_around, training_clouds, trial_rows

log = logging.getLogger(__name__)

SEARCH_FILE = "gen_search.json"


def check_layout(n_designs: int, n_objects: int, budget: int) -> tuple[int, int]:
    """(objects, trials per object) of the simulated check: every object if the budget allows one trial of
    each design on each, as many trials as fit (at most 8), else the first objects that fit."""
    per_object = budget // max(1, n_designs * n_objects)
    if per_object >= 1:
        return n_objects, min(per_object, 8)
    return max(1, budget // n_designs), 1


def run_gen_design(cfg, out: Path, train, test, preset, space, *, resume: bool = False,
                   finish_fn: Callable[[str, int, int], None] | None = None, evaluate: bool = True,
                   started: float | None = None) -> dict:
    """The gen method's run (module docstring). ``started``: when the run began (``time.perf_counter``),
    so that the recorded wall time includes preparing the objects."""
    from .design_run import CONFIG, SUMMARY, _executor, generation_seed, judge_and_export, stage_progress

    out = Path(out)
    if (out / SUMMARY).is_file():
        if resume:
            return json.loads((out / SUMMARY).read_text())
        raise ValueError(f"{out} already holds a finished run; choose another --out")
    if (out / CONFIG).is_file() and not resume:
        raise ValueError(f"{out} already holds a run; pass --resume to finish it or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / CONFIG, cfg.to_toml())

    stage = partial(stage_progress, finish_fn)
    sc = cfg.surrogate
    D = cfg.curriculum.target
    t0 = time.perf_counter()
    t_objects = t0 - started if started is not None else 0.0
    models, names = load_ensemble(sc.model, cfg.device)
    clouds, cloud_objects = training_clouds(train, sc, preset, D, cfg.seed + 41)
    surrogate = Surrogate(models, clouds, D, space, penalty=sc.penalty)
    timings = {"objects": t_objects, "model_and_clouds": time.perf_counter() - t0, "ascent": 0.0, "check": 0.0,
               "adapt": 0.0}
    starts = starts_around(space.neutral, sc.starts, sc.start_sigma, cfg.seed)
    # Every round's check runs on the same objects, trials and seed, so all candidates compare directly
    # and neutral (deterministic there) is simulated once.
    n_obj, per_obj = check_layout(1 + sc.rounds * sc.check, len(train), sc.check_trials)
    rng = np.random.default_rng(cfg.seed + 43)
    objs = tuple(sorted(int(i) for i in rng.choice(len(train), size=n_obj, replace=False)))
    check_seed = generation_seed(cfg.seed, 10**6 + 1)
    candidates, checked, rounds, rows, trials = [], [], [], None, 0
    with _executor(cfg, train, preset) as ex:
        for r in range(sc.rounds):
            t = time.perf_counter()
            start_score, _ = surrogate.score(starts)
            designs, curve = surrogate.ascend(starts, sc.steps, sc.lr, sc.radius,
                                              progress=stage(f"gen proposals, round {r + 1}"))
            score, mean_pred = surrogate.score(designs)
            neutral_score, neutral_mean = (float(v[0]) for v in surrogate.score(space.neutral[None]))
            top = np.argsort(-score, kind="stable")[: sc.check]
            batch = designs[top]
            names_r = [f"round {r + 1} start {int(k)}" for k in top]
            predicted = [float(score[k]) for k in top]
            predicted_mean = [float(mean_pred[k]) for k in top]
            if r == 0:
                batch = np.concatenate([space.neutral[None], batch])
                names_r = ["neutral"] + names_r
                predicted, predicted_mean = [neutral_score] + predicted, [neutral_mean] + predicted_mean
            timings["ascent"] += time.perf_counter() - t
            t = time.perf_counter()
            res = evaluate_with_progress(ex, BatchRequest(batch, objs, per_obj, D, check_seed, space),
                                         stage(f"simulated check, round {r + 1}"))
            timings["check"] += time.perf_counter() - t
            trials += int(res.layout.world_count)
            sim = res.score.mean(axis=(1, 2))
            candidates += list(batch)
            checked += [{"design": n, "round": r + 1, "predicted": pr, "predicted_mean": pm, "simulated": float(sv)}
                        for n, pr, pm, sv in zip(names_r, predicted, predicted_mean, sim)]
            # The model's view of flat fingers this round (after round 1 it has been fitted to the check).
            rounds.append({"ascent_curve": curve, "start_score": start_score.tolist(), "final_score": score.tolist(),
                           "final_mean_prediction": mean_pred.tolist(), "neutral_score": neutral_score,
                           "neutral_mean_prediction": neutral_mean})
            if r + 1 < sc.rounds:  # the check's trials teach the model about these objects
                t = time.perf_counter()
                rows = merge_rows(rows, trial_rows(batch, space, [train.objects[i] for i in objs], res))
                rounds[-1]["adapt"] = surrogate.adapt(rows, sc.adapt_steps, sc.adapt_lr, seed=cfg.seed + r)
                timings["adapt"] += time.perf_counter() - t
    sims = np.array([c["simulated"] for c in checked])
    best = int(np.argmax(sims))  # ties go to neutral, the first
    u = candidates[best]
    wall = time.perf_counter() - t0 + t_objects
    timings["total"] = wall
    record = {
        "models": names, "penalty": sc.penalty, "cloud_objects": [train.objects[i].name for i in cloud_objects],
        "clouds": int(len(clouds)), "starts": int(sc.starts), "steps": int(sc.steps), "rounds": rounds,
        "checked": checked, "chosen": checked[best]["design"],
        "check": {"objects": n_obj, "trials_per_object": per_obj, "trials": trials},
        "wall_s": timings,
    }
    write_json(out / SEARCH_FILE, record)
    _plot(out / "gen_search.png", record)
    save_design(out / BEST_DESIGN, u, space, score=float(sims[best]), selected=record["chosen"],
                score_at={"difficulty": D, "objects": f"{n_obj} training objects x {per_obj} trials"})
    if best == 0:
        log.info("no proposal of the model beat flat fingers in the simulated check: keeping neutral")
    if not evaluate:
        return {"finished": False}
    search = {"generations": 0, "wall_s": wall, "simulated_trials": trials, "gen_chosen": record["chosen"]}
    return judge_and_export(cfg, out, u, train, test, preset, space, search, finish_fn)


def _plot(path: Path, record: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5), dpi=110)
    ax = axes[0]
    for k, rnd in enumerate(record["rounds"]):
        ax.plot(np.arange(1, len(rnd["ascent_curve"]) + 1), rnd["ascent_curve"], label=f"round {k + 1}")
    ax.legend(fontsize=7)
    ax.set_xlabel("gradient step")
    ax.set_ylabel("model score, mean over starts")
    ax.grid(alpha=0.3)
    ax = axes[1]
    chk = record["checked"]
    ax.scatter([c["predicted"] for c in chk], [c["simulated"] for c in chk],
               c=["k" if c["design"] == "neutral" else f"C{c['round'] - 1}" for c in chk])
    for c in chk:
        ax.annotate(c["design"], (c["predicted"], c["simulated"]), fontsize=6)
    ax.set_xlabel("model score")
    ax.set_ylabel("simulated score (check)")
    ax.set_title("checked designs (black: neutral; colour: round)", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
