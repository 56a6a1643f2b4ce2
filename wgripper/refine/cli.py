"""``wgripper refine``: local refinement of a run's best design through the GEN's (or diff-sim) gradient."""

from __future__ import annotations

import json
from pathlib import Path


def add_refine_parser(sub) -> None:
    from ..cli_common import HelpFormatter, add_device_argument

    r = sub.add_parser("refine", help="refine a run's best design by gradient ascent, judged in the simulator",
                       formatter_class=HelpFormatter)
    r.add_argument("run", help="design-run folder (its best design is the start)")
    r.add_argument("--model", default=None, help="GEN model folder(s), comma-separated for an ensemble "
                   "(default: the shipped GEN, wgripper/assets/gen/gen)")
    r.add_argument("--gradient", default="gen", choices=["gen", "diffsim"], help="gradient source")
    r.add_argument("--out", default=None, help="output folder (default: RUN/refine-GRADIENT)")
    r.add_argument("--steps", type=int, default=40, help="gradient steps at most")
    r.add_argument("--lr", type=float, default=0.01, help="Adam step size (normalised design units)")
    r.add_argument("--trust-radius", type=float, default=0.1, help="largest change of a design coordinate")
    r.add_argument("--check-every", type=int, default=5, help="simulator check every N steps")
    r.add_argument("--budget", type=int, default=0, help="simulator trials at most (0 = no limit)")
    r.add_argument("--eval-trials", type=int, default=8, help="held-out trials per test object")
    r.add_argument("--penalty", type=float, default=0.0, help="ensemble-spread penalty (with several models)")
    r.add_argument("--samples", type=int, default=2, help="gen: poses per training object in the objective")
    r.add_argument("--window", default="lift", choices=["close", "lift", "shake"], help="diffsim: window start")
    r.add_argument("--horizon", type=int, default=400, help="diffsim: steps under the tape")
    r.add_argument("--diff-objects", type=int, default=8, help="diffsim: training objects (2 trials each)")
    r.add_argument("--physics", default="", help="checks and judgement in shifted physics, e.g. 'mu=0.3' "
                   "(default: none, the run's physics)")
    r.add_argument("--seed", type=int, default=0, help="seed of the check objects and trials")
    r.add_argument("--workers", type=int, default=2, help="worker processes (one core each)")
    add_device_argument(r)
    r.set_defaults(func=cmd_refine)


def make_objective(args, info):
    """The objective named by ``args.gradient`` for a run (GEN over training-object poses, or diff-sim)."""
    from .objectives import run_diffsim_objective, run_gen_objective

    if args.gradient == "gen":
        from ..learn.train import load_model, model_version
        from ..provenance import require_current

        from ..search.surrogate import SHIPPED_MODEL

        folders = [m.strip() for m in str(args.model or SHIPPED_MODEL / "gen").split(",") if m.strip()]
        for m in folders:
            if not (Path(m) / "model.pt").is_file():
                raise FileNotFoundError(f"--model {m}: no model.pt there (expected a folder from 'wgripper gen "
                                        "train' or 'gen adapt')")
            require_current(model_version(m), f"the GEN model {m}",
                            "its predictions are of another protocol's trials; train one on a dataset of this version")
        models = [load_model(m, args.device)[0] for m in folders]
        return run_gen_objective(info, models, args.samples, args.penalty)
    train, _ = info.objects()
    return run_diffsim_objective(info, train.objects[: max(1, args.diff_objects)], args.window, args.horizon,
                                 device=args.device)


def cmd_refine(args) -> int:
    from ..learn.cli import parse_physics
    from .refine import RefineConfig, RunInfo, refine

    physics = parse_physics(args.physics)
    cfg = RefineConfig(steps=args.steps, lr=args.lr, trust_radius=args.trust_radius, check_every=args.check_every,
                       budget=args.budget, eval_trials=args.eval_trials, physics=physics, seed=args.seed,
                       workers=args.workers, device=args.device)
    info = RunInfo.from_run(args.run)
    objective = make_objective(args, info)
    out = Path(args.out or Path(args.run) / f"refine-{args.gradient}")
    rep = refine(info, objective, cfg, out)
    h = rep["held_out"]
    for k in ("start", "refined"):
        t = h[k]
        print(f"{k:8s} score {t['score']:.3f} [{t['score_ci'][0]:.3f}, {t['score_ci'][1]:.3f}]  grasp {t['grasp']:.3f}  "
              f"shake {t['shake']:.3f}  ({t['trials']} held-out trials)")
    print(json.dumps({"stopped": rep["stopped"], "steps": rep["steps"], "sim_trials": rep["sim_trials"],
                      "distance": round(rep["distance"], 4), "paired_difference": round(h["paired_difference"], 4)}))
    print(f"wrote {out / 'refine.json'} and {out / 'refined_design.json'}")
    return 0
