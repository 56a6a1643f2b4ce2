"""The paper's Figure 2 over seeds: neutral vs ES vs CL (curriculum) on every built-in dataset.

    python scripts/reproduce_fig2.py --budget default --seeds 0,1,2 --mujoco --out runs/fig2

--methods takes es, cl, gen (the learned model's proposals and a small simulated check) and es-gen (ES whose
candidates the model screens); gen and es-gen use the shipped model unless --model is given:

    python scripts/reproduce_fig2.py --datasets boxes,adversarial --methods es,gen,es-gen --mujoco --out runs/fig2h

es-6 is es-gen's control: plain ES that simulates 6 candidates a generation, as many as es-gen keeps of its
16, with no model, so both spend the same simulated trials (20,480 at budget default).

--datasets takes built-in names and folders of meshes (``scripts/random_urdfs.py`` makes one from outside
the families):

    python scripts/reproduce_fig2.py --datasets runs/random_urdfs --methods es --mujoco --out runs/fig2u

Each (dataset, method, seed) is a full design run in OUT/<dataset>-<method>-s<seed> (a folder by its
last path component); finished runs are
reused and interrupted ones resumed, so the script can be stopped and restarted. With --mujoco every
run's best design is also replayed on its own held-out trials in MuJoCo (OUT/<run>/crosscheck.json,
reused when present), and its MuJoCo gain goes beside the wgripper gain. With --bullet too, the replay
also runs in Bullet, the second reference, and fig2.json carries its gains (bullet_gain). With
--reference too, each
run's design is also chosen as `wgripper reference` chooses it: among the designs the search passed
through, in MuJoCo, on training objects (flat fingers unless one gains there with an interval above zero;
OUT/<run>/reference_*.json), and that design's held-out gains in both engines, on the same trials, get a
row of their own.

--target-difficulty D designs for, and judges at, another shake speed than PROTOCOL v3's D = 1.0 m/s (a
measurement, not the protocol: each run records its D, and a run made for another D is refused):

    python scripts/reproduce_fig2.py --datasets bottles,xboxes --methods es --target-difficulty 2.0 --mujoco --out runs/d2

What it reports (OUT/fig2.json, OUT/fig2.md, OUT/fig2.png), all on held-out test objects at d = D:
- per run: neutral and designed success and the paired gain, each with a 95% interval that resamples
  the test objects (trials nested), and the MuJoCo gain on the same trials;
- per (dataset, method): the mean gain over seeds, its spread (min and max) and every seed's value;
- "selected": per (dataset, seed) the method whose best design scored higher on the run's own
  training objects (best_design.json), never on the test results.

    python scripts/reproduce_fig2.py --budget default --out runs/fig2 --eval-trials 64

re-evaluates every finished run's best design against neutral with 64 new trials per test object
(``RUN/heldout_t64.json``, reused when present) and tabulates those instead; the search is not rerun.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path


def _seeds(text: str) -> list[int]:
    from wgripper.search.compare import parse_seeds

    try:
        return parse_seeds(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def main(argv=None) -> int:
    from wgripper.objects.datasets import BUILTIN
    from wgripper.search.compare import METHODS, aggregate, markdown_table, run_row
    from wgripper.search.curriculum import CurriculumConfig
    from wgripper.search.design_run import (
        BUDGETS, CHECKPOINT, CONFIG, SUMMARY, DesignRunConfig, SurrogateConfig, reevaluate, run_design,
    )
    from wgripper.cli_common import stage_bars
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--budget", default="default", choices=sorted(BUDGETS))
    p.add_argument("--out", default="runs/fig2")
    p.add_argument("--datasets", default=",".join(BUILTIN))
    p.add_argument("--methods", default="es,cl",
                   help="comma-separated: es, cl, gen, es-gen, es-6 (default: %(default)s)")
    p.add_argument("--model", default="", help="the model of gen and es-gen (default: the shipped ensemble)")
    p.add_argument("--seeds", type=_seeds, default=[0, 1, 2], help="search seeds (default: 0,1,2)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--eval-trials", type=int, default=0,
                   help="re-evaluate finished runs with this many new trials per test object (0 = the runs' own)")
    p.add_argument("--mujoco", action="store_true", help="replay every run's held-out trials in MuJoCo too")
    p.add_argument("--bullet", action="store_true",
                   help="with --mujoco: replay them in Bullet too, the second reference (needs pybullet)")
    p.add_argument("--reference", action="store_true",
                   help="with --mujoco: also keep each run's design as `wgripper reference` chooses it (in MuJoCo, on "
                   "training objects) and judge it on the same held-out trials in both engines")
    p.add_argument("--shake-turn-limit", type=float, default=180.0, metavar="DEG",
                   help="every run's shake test also asks that the object turned less than DEG degrees in the hand, "
                   "in both engines (default: 180, no bound, as PROTOCOL v3)")
    p.add_argument("--target-difficulty", type=float, default=CurriculumConfig().target, metavar="D",
                   help="D, the shake speed every run designs for and is judged at [m/s] (default: %(default)s, "
                   "as PROTOCOL v3)")
    args = p.parse_args(argv)
    if not args.target_difficulty > 0:
        p.error(f"--target-difficulty must be > 0 m/s, got {args.target_difficulty}")
    if args.reference and not args.mujoco:
        p.error("--reference needs --mujoco")
    if args.bullet and not args.mujoco:
        p.error("--bullet needs --mujoco")
    if args.bullet:
        try:
            import pybullet  # noqa: F401
        except ImportError:
            p.error("--bullet needs pybullet: pip install 'wgripper[validate]'")
    methods = [m for m in args.methods.split(",") if m]
    if not methods or set(methods) - set(METHODS):
        p.error(f"--methods must be a comma-separated subset of {', '.join(METHODS)}, got {args.methods!r}")
    if args.eval_trials < 0:
        p.error(f"--eval-trials must be >= 0, got {args.eval_trials}")
    quiet_warp()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs: dict[str, dict] = {}
    for name in [d for d in args.datasets.split(",") if d]:
        for method in methods:
            for seed in args.seeds:
                budget = BUDGETS[args.budget]
                if method == "es-6":  # es-gen's control: its simulated candidates a generation, no model
                    budget = dataclasses.replace(budget, popsize=SurrogateConfig().keep)
                cfg = DesignRunConfig(dataset=name, seed=seed, workers=args.workers, search=budget,
                                      method={"es": "cma", "cl": "cma", "es-6": "cma"}.get(method, method),
                                      curriculum=dataclasses.replace(CurriculumConfig(), enabled=method == "cl",
                                                                 target=args.target_difficulty),
                                      surrogate=SurrogateConfig(model=args.model),
                                      shake_turn_limit=args.shake_turn_limit)
                run = out / f"{Path(name).name}-{method}-s{seed}"  # a folder of meshes by its own name
                t0 = time.time()
                if (run / CONFIG).is_file():
                    made = DesignRunConfig.from_toml(run / CONFIG)
                    for flag, was, want in (("--shake-turn-limit", made.shake_turn_limit, cfg.shake_turn_limit),
                                            ("--target-difficulty", made.curriculum.target, cfg.curriculum.target)):
                        if was != want:
                            raise SystemExit(f"{run} was made with {flag} {was:g}, not {want:g}: give another --out")
                if (run / SUMMARY).is_file():
                    summary = json.loads((run / SUMMARY).read_text())
                else:
                    summary = run_design(cfg, run, resume=(run / CHECKPOINT).is_file())
                search = summary
                if args.eval_trials:
                    summary = {**reevaluate(run, args.eval_trials, workers=args.workers),
                               "wall_s": search["wall_s"], "simulated_trials": search["simulated_trials"]}
                row = run_row(run, summary, method, args.mujoco, progress_fn=stage_bars(), reference=args.reference,
                              bullet=args.bullet)
                runs[run.name] = {"dataset": name, "method": method, "seed": seed, **row}
                mj = f", MuJoCo {row['mujoco_gain']['score']:+.3f}" if row.get("mujoco_gain") else ""
                if row.get("bullet_gain"):
                    mj += f", Bullet {row['bullet_gain']['score']:+.3f}"
                if row.get("reference"):
                    mj += (f"; kept in MuJoCo: {row['reference']['chosen']}, MuJoCo "
                           f"{row['reference']['mujoco_gain']['score']:+.3f}")
                print(f"{run.name}: gain {row['gain']['score']:+.3f}{mj} ({time.time() - t0:.0f} s this call, "
                      f"{row['wall_s']:.0f} s of search)", flush=True)
    table = aggregate(runs, args.seeds, methods)
    write_json(out / "fig2.json", {"budget": args.budget, "seeds": args.seeds, "eval_trials": args.eval_trials or None,
                                    "shake_turn_limit": args.shake_turn_limit,
                                    "target_difficulty": args.target_difficulty, "runs": runs, "datasets": table})
    preamble = ("" if args.shake_turn_limit >= 180.0 else
                f"Every run's shake test, in both engines, also asked that the object never turned more than "
                f"{args.shake_turn_limit:g} degrees in the hand (--shake-turn-limit).\n\n")
    if args.target_difficulty != CurriculumConfig().target:
        preamble += (f"Every run designed for, and was judged at, D = {args.target_difficulty:.2f} m/s "
                     f"(--target-difficulty; PROTOCOL v3's is {CurriculumConfig().target:.2f} m/s).\n\n")
    (out / "fig2.md").write_text(preamble + markdown_table(table, args.budget, args.seeds))
    _plot(table, out / "fig2.png")
    print((out / "fig2.md").read_text())
    return 0


def _plot(table: dict, path: Path) -> None:
    """Gain over neutral per dataset and method: the mean over seeds, whiskers from min to max seed, and
    MuJoCo's beside it where replayed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    names = list(table)
    from wgripper.search.compare import METHODS

    series = [(m, e) for m in METHODS for e in ("gain", "mujoco_gain")
              if any(m in table[n] and e in table[n][m] for n in names)]
    if not series:
        return
    x = np.arange(len(names))
    width = 0.8 / len(series)
    fig, ax = plt.subplots(figsize=(max(4.8, 1.8 + 1.3 * len(names)), 3.4), dpi=120)
    colours = {("es", "gain"): "tab:blue", ("es", "mujoco_gain"): "lightsteelblue",
               ("cl", "gain"): "tab:orange", ("cl", "mujoco_gain"): "navajowhite",
               ("gen", "gain"): "tab:green", ("gen", "mujoco_gain"): "palegreen",
               ("es-gen", "gain"): "tab:purple", ("es-gen", "mujoco_gain"): "thistle",
               ("es-6", "gain"): "tab:gray", ("es-6", "mujoco_gain"): "lightgray"}
    for k, (m, e) in enumerate(series):
        s = [table[n].get(m, {}).get(e) for n in names]
        mean = np.array([v["mean"] if v else np.nan for v in s])
        lo = np.array([v["mean"] - v["min"] if v else 0 for v in s])
        hi = np.array([v["max"] - v["mean"] if v else 0 for v in s])
        ax.bar(x + (k - (len(series) - 1) / 2) * width, mean, width, yerr=[lo, hi], capsize=3,
               color=colours[(m, e)], label=f"{m.upper()} ({'MuJoCo' if e == 'mujoco_gain' else 'wgripper'})")
    ax.axhline(0.0, color="0.3", lw=0.8)
    ax.set_xticks(x, names, fontsize=8)
    ax.set_ylabel("held-out gain over neutral\n(mean over seeds, min-max)")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
