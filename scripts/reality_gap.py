"""Sim-to-real without a robot: adapt the GEN to a few hundred trials of a shifted "reality", then refine.

    python scripts/reality_gap.py --model assets/gen/gen --run runs/fig2c/bottles-es-s0 runs/fig2c/bottles-es-s1 \
        runs/fig2c/bottles-es-s2 --reality mu=0.3 --real-trials 300 --out runs/reality

"Reality" is a physics setting no design and no model saw (--reality, e.g. another friction). From it:
1. --real-trials adaptation trials: the run's design, neutral and perturbations of the run's design
   on training objects, written as a real trial log (docs/refine.md) and read back through it;
2. evaluation trials: other perturbations on the test objects (never adapted on);
3. ``wgripper gen adapt``'s path: node positions (weights frozen), then optionally the decoder
   (--decoder-steps); GEN accuracy on the evaluation trials before and after;
4. success in reality on held-out trials (test objects, fresh seed) of (a) the simulation-only design,
   (b) the design refined through the adapted GEN and (c) refined through the unadapted GEN, the
   refinements' checks also run in reality and counted as real trials.
Writes OUT/reality.json and prints it.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime, timezone
from pathlib import Path

import numpy as np


def simulate_log(info, objects, designs: np.ndarray, names: list[str], trials: int, preset, seed: int,
                 design_files: list[str], workers: int) -> list[dict]:
    """Trials of every design on every object in ``preset``, as rows of the real trial log."""
    from wgripper.sim.executor import BatchRequest, make_executor

    with make_executor(objects, preset, workers) as ex:
        res = ex.evaluate(BatchRequest(designs, tuple(range(len(objects))), trials, info.difficulty, seed, info.space))
    sc = res.scenario
    rows = []
    for d in range(len(designs)):
        for o in range(len(objects)):
            for t in range(trials):
                x, y, z = sc.position[o, t]
                qx, qy, qz, qw = sc.quat[o, t]
                rows.append({"design": design_files[d], "object": names[o], "x": x, "y": y, "z": z, "qx": qx,
                             "qy": qy, "qz": qz, "qw": qw, "grasp_z": sc.grasp_z[o, t], "difficulty": sc.difficulty[o, t],
                             "grasp": int(res.grasp[d, o, t]), "shake": int(res.shake[d, o, t])})
    return rows


def main(argv=None) -> int:
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True)
    p.add_argument("--run", required=True, nargs="+",
                   help="design run(s); several runs (e.g. the seeds of one dataset) are done one after the other, "
                        "run i with seed --seed + i, each in OUT/RUNNAME, and OUT/reality.md sums them up")
    p.add_argument("--reality", default="mu=0.3")
    p.add_argument("--real-trials", type=int, default=300)
    p.add_argument("--check-budget", type=int, default=480, help="real trials the refinement checks may use")
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--decoder-steps", type=int, default=0, help="decoder-only steps after the nodes (0 = nodes only)")
    p.add_argument("--eval-trials", type=int, default=16)
    p.add_argument("--out", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    quiet_warp()
    command = " ".join(["python", "scripts/reality_gap.py"] + (argv if argv is not None else sys.argv[1:]))
    if len(args.run) == 1:
        report = reality_gap(args, args.run[0], args.seed, Path(args.out), command)
        print(json.dumps(report, indent=2))
        return 0
    reports = []
    for i, run in enumerate(args.run):
        folder = Path(args.out) / Path(run).name
        try:  # a finished run of this report is kept (an interrupted report resumes)
            done = json.loads((folder / "reality.json").read_text())
            if done["command"] == command and done["run"] == run:
                reports.append(done)
                continue
        except (OSError, ValueError, KeyError):
            pass
        reports.append(reality_gap(args, run, args.seed + i, folder, command))
        print(json.dumps({k: reports[-1][k] for k in ("run", "seed", "success_in_reality")}), flush=True)
    Path(args.out, "reality.md").write_text(summary_table(reports))
    write_json(Path(args.out) / "reality_seeds.json", {"command": command, "reports": reports})
    print(Path(args.out, "reality.md").read_text())
    return 0


def summary_table(reports: list[dict]) -> str:
    """One row per run (seed): GEN accuracy in the reality before and after adaptation, held-out success in
    the reality of the simulation-only design and of the two refinements, and the paired differences."""
    def cell(t):
        return f"{t['score']:.3f} [{t['score_ci'][0]:.3f}, {t['score_ci'][1]:.3f}]"

    def diff(d):
        return f"{d[0]:+.3f} [{d[1][0]:+.3f}, {d[1][1]:+.3f}]"

    lines = ["Held-out score in the reality; 95% intervals over test objects, trials nested.", "",
             "| run | seed | real trials (adaptation + checks) | shake acc. before -> after | AUC before -> after | "
             "sim-only design | refined, adapted GEN | adapted - sim-only | refined, unadapted GEN | unadapted - sim-only |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in reports:
        a, s = r["gen_accuracy"], r["success_in_reality"]
        b, f = a["before"], a["after"]
        lines.append(f"| {Path(r['run']).name} | {r['seed']} | {r['real_trials_adaptation']} + "
                     f"{r['real_trials_refinement_checks']['adapted']} | {b['shake']['accuracy']:.3f} -> {f['shake']['accuracy']:.3f} | "
                     f"{b['shake']['auc']:.3f} -> {f['shake']['auc']:.3f} | {cell(s['sim_only_design'])} | "
                     f"{cell(s['refined_adapted_gen'])} | {diff(s['paired_difference_adapted'])} | "
                     f"{cell(s['refined_unadapted_gen'])} | {diff(s['paired_difference_unadapted'])} |")
    return "\n".join(lines) + "\n"


def reality_gap(args, run: str, seed: int, out: Path, command: str) -> dict:
    """Adapt, refine and judge for one design run (the module docstring); writes OUT/reality.json|png."""
    from wgripper.gripper.io import save_design
    from wgripper.learn.cli import parse_physics
    from wgripper.learn.real import adapt, read_real_log, write_real_log
    from wgripper.learn.train import Batches, evaluate, load_model
    from wgripper.refine.objectives import run_gen_objective
    from wgripper.refine.refine import RefineConfig, RunInfo, refine
    from wgripper.util import write_json

    (out / "designs").mkdir(parents=True, exist_ok=True)
    physics = parse_physics(args.reality)
    info = RunInfo.from_run(run)
    train, test = info.objects()
    reality = info.protocol(**dict(physics))
    rng = np.random.default_rng(seed)
    space = info.space

    def pool(k: int, tag: str) -> tuple[np.ndarray, list[str]]:
        ds = [np.clip(info.start + rng.normal(0, s, space.size), 0, 1) for s in np.resize([0.03, 0.06, 0.1], k)]
        files = []
        for i, u in enumerate(ds):
            save_design(out / "designs" / f"{tag}{i:02d}.json", u, space)
            files.append(f"designs/{tag}{i:02d}.json")
        return np.stack(ds), files

    # 1. Adaptation trials: the run's design, neutral and 8 perturbations, on training objects, 1 trial each.
    n_designs = 10
    n_objects = max(1, args.real_trials // n_designs)
    adapt_designs, adapt_files = pool(n_designs - 2, "adapt")
    save_design(out / "designs" / "start.json", info.start, space)
    adapt_designs = np.concatenate([info.start[None], space.neutral[None], adapt_designs])
    adapt_files = ["designs/start.json", "neutral"] + adapt_files
    objs = [train.objects[i] for i in rng.choice(len(train), min(n_objects, len(train)), replace=False)]
    rows = simulate_log(info, objs, adapt_designs, [o.name for o in objs], 1, reality, seed + 11, adapt_files,
                        args.workers)
    write_real_log(out / "real_adapt.csv", rows)
    # 2. Evaluation trials: other perturbations on the test objects.
    eval_designs, eval_files = pool(8, "eval")
    eval_rows = simulate_log(info, test.objects, eval_designs, [o.name for o in test.objects], 2, reality,
                             seed + 12, eval_files, args.workers)
    write_real_log(out / "real_eval.csv", eval_rows)
    # 3. Adapt (node positions only) through the log format; accuracy before and after on the eval trials.
    adapted = out / "gen_adapted"
    adapt_rep = adapt(args.model, out / "real_adapt.csv", adapted, decoder_steps=args.decoder_steps, holdout=0.0,
                      seed=seed)
    ev = read_real_log(out / "real_eval.csv")
    batches = Batches(ev)
    split = {"reality_eval": np.arange(len(ev["grasp"]))}
    acc_before = evaluate(load_model(args.model)[0], batches, split)["reality_eval"]
    acc_after = evaluate(load_model(adapted)[0], batches, split)["reality_eval"]
    # 4. Refine through the adapted and the unadapted model, checks and judgement in reality.
    results = {}
    for name, model in (("adapted", adapted), ("unadapted", args.model)):
        cfg = RefineConfig(steps=args.steps, budget=args.check_budget, eval_trials=args.eval_trials, physics=physics,
                           workers=args.workers, seed=seed)
        objective = run_gen_objective(info, [load_model(model)[0]])
        results[name] = refine(info, objective, cfg, out / f"refine-{name}", progress=False)
    r_ad, r_un = results["adapted"], results["unadapted"]
    report = {
        "command": command, "seed": seed,
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "run": run, "reality": dict(physics),
        "real_trials_adaptation": len(rows), "real_trials_eval": len(eval_rows),
        "gen_accuracy": {"before": acc_before, "after": acc_after},
        "node_shift_mm": 1000 * adapt_rep["node_shift_m"], "decoder_steps": args.decoder_steps,
        "success_in_reality": {
            "sim_only_design": r_ad["held_out"]["start"],
            "refined_adapted_gen": r_ad["held_out"]["refined"],
            "refined_unadapted_gen": r_un["held_out"]["refined"],
            "paired_difference_adapted": [r_ad["held_out"]["paired_difference"], r_ad["held_out"]["paired_difference_ci"]],
            "paired_difference_unadapted": [r_un["held_out"]["paired_difference"], r_un["held_out"]["paired_difference_ci"]],
        },
        "real_trials_refinement_checks": {"adapted": r_ad["sim_trials"], "unadapted": r_un["sim_trials"]},
        "held_out_trials_per_design": r_ad["held_out_trials_per_design"],
    }
    write_json(out / "reality.json", report)
    plot(out / "reality.png", report)
    return report


def plot(path: Path, report: dict) -> None:
    """Bars of held-out success in the reality, with 95% intervals."""
    from wgripper.plots import score_bars

    s = report["success_in_reality"]
    keys = [("sim_only_design", "simulation-only\ndesign"), ("refined_unadapted_gen", "refined through\nunadapted GEN"),
            ("refined_adapted_gen", "refined through\nadapted GEN")]
    score_bars(path, [label for _, label in keys], [("", [s[k] for k, _ in keys])],
               ylabel="held-out score in the reality", ylim=(0.0, 1.0),
               title=f"reality {report['reality']}, {report['real_trials_adaptation']} adaptation trials")


if __name__ == "__main__":
    sys.exit(main())
