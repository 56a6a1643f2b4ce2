"""GEN gradients and short-horizon diff-sim gradients against finite differences of simulated success.

    python scripts/gradient_report.py --model assets/gen/gen --runs runs/fig2c/adversarial-es-s0 \
        runs/fig2c/adversarial-es-s1 runs/fig2c/adversarial-es-s2 --h 0.2 --horizon 400 --out runs/refine/gradients.json

Per run (its best design u, its training objects, d = D):
- fd: central differences of the simulated score, coordinate by coordinate (step --h), every perturbed
  design on the same trials (common random numbers), in two halves on independent trials. Its noise is
  measured, not assumed: each coordinate's standard error over objects gives the estimate's
  reliability (the share of its squared norm that is signal; its square root is the highest cosine the
  estimate can have with the true gradient), and each gradient's cosine with it has a bootstrap
  interval over objects: a cosine whose interval holds 0 says nothing. A second cosine, the measured
  slope along the gradient over the norm from the two halves' product, is free of the FD noise;
- gen: the gradient of the GEN's predicted score over the objects' poses;
- diffsim: the gradient of minus the slip surrogate over a short window (--window, --horizon);
- cosines between them, and seconds per gradient;
- a directional check: the simulated slope of the score along each gradient's direction (and along
  the FD estimate's and two random directions) on every training object, with 95% intervals over
  objects (the paired trials nested).
Then the horizon study on the first run: gradient norm and agreement with finite differences of the
surrogate itself (the truncated gradient's own check) for growing horizons, to show where it explodes.
Prints JSON and writes it to --out.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np


def cosine(a: np.ndarray, b: np.ndarray) -> float:
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    return float(a @ b / (na * nb)) if na > 0 and nb > 0 else float("nan")


def fd_gradient(ex, u: np.ndarray, objs: tuple, trials: int, d: float, seed: int, h: float,
                space) -> tuple[np.ndarray, np.ndarray]:
    """Central differences of the mean simulated score, all 2 n perturbed designs in one batch and on the
    same trials (common random numbers: a coordinate's two designs differ only in that coordinate).

    Returns (estimate [n], per-object differences [n, objects]): the second gives each coordinate's
    standard error over objects, the unit a set's noise comes in."""
    from wgripper.sim.executor import BatchRequest

    n = u.size
    plus, minus, steps = [], [], []
    for i in range(n):
        up, dn = u.copy(), u.copy()
        up[i] = min(1.0, u[i] + h)
        dn[i] = max(0.0, u[i] - h)
        plus.append(up)
        minus.append(dn)
        steps.append(up[i] - dn[i])
    res = ex.evaluate(BatchRequest(np.stack(plus + minus), objs, trials, d, seed, space))
    per_object = (res.score[:n].mean(axis=2) - res.score[n:].mean(axis=2)) / np.asarray(steps)[:, None]
    return per_object.mean(axis=1), per_object


def directional_slopes(objects, preset, u: np.ndarray, directions: dict, step: float, trials: int, d: float,
                       seed: int, workers: int, space) -> dict:
    """Slope of the simulated score along each unit direction: (f(u + t v) - f(u - t v)) / 2 t on every
    object x ``trials`` (all designs on the same trials), with a 95% interval over objects (trials nested)."""
    from wgripper.sim.executor import BatchRequest, make_executor
    from wgripper.stats import bootstrap_over_objects

    names = list(directions)
    designs = []
    for n in names:
        v = directions[n] / max(np.linalg.norm(directions[n]), 1e-12)
        designs += [np.clip(u + step * v, 0, 1), np.clip(u - step * v, 0, 1)]
    with make_executor(objects, preset, workers) as ex:
        res = ex.evaluate(BatchRequest(np.stack(designs), tuple(range(len(objects))), trials, d, seed, space))
    out = {}
    for i, n in enumerate(names):
        per_trial = (res.score[2 * i] - res.score[2 * i + 1]) / (2 * step)
        slope, lo, hi = bootstrap_over_objects(per_trial, seed=i)
        out[n] = {"slope": slope, "ci": [lo, hi], "trials": int(2 * res.score[2 * i].size),
                  "per_object": per_trial.mean(axis=1).tolist()}
    return out


def main(argv=None) -> int:
    import warp as wp

    from wgripper.learn.train import load_model
    from wgripper.refine.objectives import run_diffsim_objective, run_gen_objective
    from wgripper.refine.refine import RunInfo
    from wgripper.sim.executor import make_executor
    from wgripper.stats import cosine_interval, directional_cosine, estimate_reliability
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True)
    p.add_argument("--runs", nargs="+", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--h", type=float, default=0.1, help="finite-difference step (normalised units)")
    p.add_argument("--fd-objects", type=int, default=0, help="training objects of the FD estimate (0 = all)")
    p.add_argument("--fd-trials", type=int, default=4)
    p.add_argument("--window", default="lift")
    p.add_argument("--horizon", type=int, default=100)
    p.add_argument("--horizons", default="10,25,50,100,200,400,800",
                   help="horizon study on the first run, in steps ('' skips it)")
    p.add_argument("--dir-step", type=float, default=0.25, help="directional check: step along a unit direction")
    p.add_argument("--dir-trials", type=int, default=8, help="directional check: trials per training object")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    quiet_warp()
    model, _ = load_model(args.model)
    command = " ".join(["python", "scripts/gradient_report.py"] + (argv if argv is not None else sys.argv[1:]))
    partial = Path(args.out).with_suffix(".partial.json")
    try:  # the runs an interrupted report of this very command finished
        done = json.loads(partial.read_text())
        rows = done["designs"] if done["command"] == command else []
    except (OSError, ValueError, KeyError):
        rows = []
    for run in args.runs:
        if any(r["run"] == run for r in rows):
            continue
        info = RunInfo.from_run(run)
        train, _ = info.objects()
        u = info.start
        rng = np.random.default_rng(0)
        k = len(train) if args.fd_objects <= 0 else min(args.fd_objects, len(train))
        objs = tuple(sorted(int(i) for i in rng.choice(len(train), k, replace=False)))
        preset = info.protocol()
        t0 = time.perf_counter()
        with make_executor(train.objects, preset, args.workers) as ex:
            fd_a, obj_a = fd_gradient(ex, u, objs, args.fd_trials, info.difficulty, 1001, args.h, info.space)
            fd_b, obj_b = fd_gradient(ex, u, objs, args.fd_trials, info.difficulty, 2002, args.h, info.space)
        fd_s = time.perf_counter() - t0
        fd = (fd_a + fd_b) / 2
        _, reliability = estimate_reliability((obj_a + obj_b) / 2)  # both halves on the same objects
        gen_obj = run_gen_objective(info, [model])
        gen_obj.value_and_grad(u)  # warm-up (kernel load)
        t0 = time.perf_counter()
        _, g_gen, _ = gen_obj.value_and_grad(u)
        gen_s = time.perf_counter() - t0
        ds_obj = run_diffsim_objective(info, [train.objects[i] for i in objs[:8]], args.window, args.horizon)
        ds_obj.value_and_grad(u)
        t0 = time.perf_counter()
        _, g_ds, _ = ds_obj.value_and_grad(u)
        ds_s = time.perf_counter() - t0
        # Directional check in the simulator, independent of the FD trials: the slope of the simulated
        # score along each gradient's direction (and along random ones, whose expected slope is 0).
        directions = {"gen": g_gen, "diffsim": g_ds, "fd": fd}
        for k in range(2):
            directions[f"random{k}"] = rng.normal(size=u.size)
        slopes = directional_slopes(train.objects, preset, u, directions, args.dir_step, args.dir_trials,
                                    info.difficulty, 3003, args.workers, info.space)
        # Two cosines with the true gradient per source, each with an interval over objects: against the FD
        # estimate (pulled toward 0 by the estimate's noise), and as the measured slope along the source
        # over the gradient's norm from the FD halves' product (free of that pull; the same objects).
        cosines = {}
        for name, g in (("gen", g_gen), ("diffsim", g_ds)):
            c, lo, hi = cosine_interval(g, (obj_a + obj_b) / 2)
            d, dlo, dhi = (directional_cosine(np.asarray(slopes[name]["per_object"]), obj_a, obj_b)
                           if len(objs) == len(train) else (float("nan"),) * 3)
            cosines[name] = {"vs_fd": c, "vs_fd_ci": [lo, hi], "directional": d, "directional_ci": [dlo, dhi]}
        rows.append({
            "run": run, "dataset": info.dataset, "directional_slopes": slopes, "fd_trials_per_estimate": 2 * u.size * len(objs) * args.fd_trials,
            "fd_wall_s": fd_s, "fd_objects": len(objs), "fd_trials_per_object": args.fd_trials,
            "fd_halves_cosine": cosine(fd_a, fd_b), "fd_reliability": reliability,
            "fd_cosine_ceiling": float(np.sqrt(max(reliability, 0.0))),
            "cos_gen_fd": cosine(g_gen, fd), "cos_diffsim_fd": cosine(g_ds, fd), "cosines": cosines,
            "fd_norm_sq_from_halves": float(fd_a @ fd_b),
            "cos_gen_diffsim": cosine(g_gen, g_ds),
            "gen_s_per_gradient": gen_s, "diffsim_s_per_gradient": ds_s, "diffsim_worlds": ds_obj.model.world_count,
            "fd_norm": float(np.linalg.norm(fd)), "gen_norm": float(np.linalg.norm(g_gen)),
            "diffsim_norm": float(np.linalg.norm(g_ds)),
        })
        write_json(partial, {"command": command, "designs": rows})
        print(json.dumps({k: v for k, v in rows[-1].items() if k != "directional_slopes"}), flush=True)

    # Horizon study: where the truncated adjoint explodes, per window.
    info = RunInfo.from_run(args.runs[0])
    train, _ = info.objects()
    u = np.clip(info.start, 0.01, 0.99)
    space = info.space
    c0 = space.to_control(u[None]).astype(np.float32)
    rng = np.random.default_rng(3)
    direction = rng.normal(size=u.size)
    direction /= np.linalg.norm(direction)
    horizons = []
    for window in ("lift", "shake"):
        for H in [int(x) for x in args.horizons.split(",") if x.strip()]:
            objective = run_diffsim_objective(info, train.objects[:4], window, H)
            sims = objective.model
            t0 = time.perf_counter()
            value, g, _ = objective.value_and_grad(u)
            wall = time.perf_counter() - t0
            fds = {}
            for h in (1e-3, 1e-2):
                f = [sims.run(wp.array(space.to_control((u + s * h * direction)[None]).astype(np.float32), dtype=float),
                              with_grad=False, prefix=c0)[0] for s in (1, -1)]
                fds[str(h)] = float(-(f[0] - f[1]) / (2 * h))
            ad = float(g @ direction)
            horizons.append({"window": window, "horizon_steps": H, "horizon_s": H * sims.dt, "surrogate_mm2": -value,
                             "grad_norm": float(np.linalg.norm(g)), "directional_ad": ad, "directional_fd": fds,
                             "rel_error_fd_1e-3": abs(ad - fds["0.001"]) / max(abs(fds["0.001"]), 1e-12),
                             "s_per_gradient": wall})
            print(json.dumps(horizons[-1]), flush=True)
    result = {"command": command,
              "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "fd_step": args.h,
              "designs": rows, "horizons": horizons}
    write_json(Path(args.out), result)
    Path(args.out).with_suffix(".md").write_text(table(result))
    partial.unlink(missing_ok=True)
    if horizons:
        plot_horizons(Path(args.out).with_suffix(".png"), horizons)
    return 0


def table(result: dict) -> str:
    """The report as Markdown: per run, the FD estimate's noise, each gradient's cosine with the true
    gradient (against FD, and directional) with intervals over objects, and the simulated slopes along
    each direction; then per dataset over its runs (seeds)."""
    rows = result["designs"]

    def ci(v, lo, hi, fmt="+.2f"):
        return f"{v:{fmt}} [{lo:{fmt}}, {hi:{fmt}}]"

    def slope(r, k):
        v = r["directional_slopes"][k]
        return ci(v["slope"], *v["ci"], fmt="+.3f")

    lines = [f"FD step {result['fd_step']}; every interval 95%, over objects (trials nested).", "",
             "| run | FD trials | FD reliability | cos(GEN, FD) | cos(GEN), directional | cos(diff-sim, FD) | "
             "cos(diff-sim), directional | slope GEN | slope diff-sim | slope FD | slope random |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        c = r["cosines"]
        lines.append(f"| {Path(r['run']).name} | {r['fd_trials_per_estimate']} | {r['fd_reliability']:+.2f} | "
                     f"{ci(c['gen']['vs_fd'], *c['gen']['vs_fd_ci'])} | {ci(c['gen']['directional'], *c['gen']['directional_ci'])} | "
                     f"{ci(c['diffsim']['vs_fd'], *c['diffsim']['vs_fd_ci'])} | "
                     f"{ci(c['diffsim']['directional'], *c['diffsim']['directional_ci'])} | "
                     f"{slope(r, 'gen')} | {slope(r, 'diffsim')} | {slope(r, 'fd')} | {slope(r, 'random0')} |")
    lines += ["", "| dataset | runs | slope GEN: mean (per run) | GEN slopes with interval > 0 / < 0 | "
              "slope diff-sim: mean (per run) | diff-sim slopes > 0 / < 0 |", "|---|---|---|---|---|---|"]
    for ds in dict.fromkeys(r["dataset"] for r in rows):
        rs = [r for r in rows if r["dataset"] == ds]
        cells = []
        for k in ("gen", "diffsim"):
            v = [r["directional_slopes"][k] for r in rs]
            per_run = ", ".join(f"{x['slope']:+.3f}" for x in v)
            cells.append(f"{np.mean([x['slope'] for x in v]):+.3f} ({per_run})")
            cells.append(f"{sum(x['ci'][0] > 0 for x in v)} / {sum(x['ci'][1] < 0 for x in v)}")
        lines.append(f"| {ds} | {len(rs)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_horizons(path: Path, horizons: list[dict]) -> None:
    """Gradient norm and relative error against finite differences, per window, over the horizon."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2), dpi=120)
    for window in dict.fromkeys(h["window"] for h in horizons):
        rows = [h for h in horizons if h["window"] == window]
        ms = [1000 * h["horizon_s"] for h in rows]
        axes[0].loglog(ms, [h["grad_norm"] for h in rows], "o-", label=window)
        axes[1].loglog(ms, [max(h["rel_error_fd_1e-3"], 1e-3) for h in rows], "o-", label=window)
    axes[0].set_ylabel("|gradient| (slip surrogate)")
    axes[1].set_ylabel("relative error vs finite differences")
    for ax in axes:
        ax.set_xlabel("horizon [ms]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
