"""GEN gradients and short-horizon diff-sim gradients against finite differences of simulated success.

    python scripts/gradient_report.py --model runs/gen/report2/gen --runs runs/fig2/boxes-es runs/fig2/chairs-es \
        runs/fig2/adversarial-es --out docs/results/gradients.json

Per run (its best design u, its training objects, d = D):
- fd: central differences of the simulated score, coordinate by coordinate (step --h), every perturbed
  design on the same trials (common random numbers); a second estimate on other trials gives the noise
  floor (cosine of two independent FD estimates);
- gen: the gradient of the GEN's predicted score over the objects' poses;
- diffsim: the gradient of minus the slip surrogate over a short window (--window, --horizon);
- cosines between them, and seconds per gradient;
- a directional check: the simulated slope of the score along each gradient's direction (and along
  the FD estimate's and two random directions) on every training object, with 95% intervals. With
  binary outcomes and 50 coordinates the coordinate-wise FD estimate is mostly noise (see its noise
  floor); the slopes say whether a direction actually ascends.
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


def fd_gradient(ex, u: np.ndarray, objs: tuple, trials: int, d: float, seed: int, h: float, space) -> np.ndarray:
    """Central differences of the mean simulated score, all 2 n perturbed designs in one batch."""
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
    s = res.score.mean(axis=(1, 2))
    return (s[:n] - s[n:]) / np.asarray(steps)


def directional_slopes(objects, preset, u: np.ndarray, directions: dict, step: float, trials: int, d: float,
                       seed: int, workers: int, space) -> dict:
    """Slope of the simulated score along each unit direction: (f(u + t v) - f(u - t v)) / 2 t on every
    object x ``trials`` (all designs on the same trials), with a 95% interval from the paired trials."""
    from wgripper.sim.executor import BatchRequest, make_executor
    from wgripper.stats import normal_ci

    names = list(directions)
    designs = []
    for n in names:
        v = directions[n] / max(np.linalg.norm(directions[n]), 1e-12)
        designs += [np.clip(u + step * v, 0, 1), np.clip(u - step * v, 0, 1)]
    with make_executor(objects, preset, workers) as ex:
        res = ex.evaluate(BatchRequest(np.stack(designs), tuple(range(len(objects))), trials, d, seed, space))
    out = {}
    for i, n in enumerate(names):
        slope, lo, hi = normal_ci((res.score[2 * i] - res.score[2 * i + 1]) / (2 * step))
        out[n] = {"slope": slope, "ci": [lo, hi], "trials": int(2 * res.score[2 * i].size)}
    return out


def main(argv=None) -> int:
    import warp as wp

    from wgripper.learn.train import load_model
    from wgripper.refine.objectives import run_diffsim_objective, run_gen_objective
    from wgripper.refine.refine import RunInfo
    from wgripper.sim.executor import make_executor
    from wgripper.util import quiet_warp, write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True)
    p.add_argument("--runs", nargs="+", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--h", type=float, default=0.1, help="finite-difference step (normalised units)")
    p.add_argument("--fd-objects", type=int, default=16)
    p.add_argument("--fd-trials", type=int, default=4)
    p.add_argument("--window", default="lift")
    p.add_argument("--horizon", type=int, default=100)
    p.add_argument("--horizons", default="10,25,50,100,200,400,800")
    p.add_argument("--dir-step", type=float, default=0.25, help="directional check: step along a unit direction")
    p.add_argument("--dir-trials", type=int, default=8, help="directional check: trials per training object")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    quiet_warp()
    model, _ = load_model(args.model)
    rows = []
    for run in args.runs:
        info = RunInfo.from_run(run)
        train, _ = info.objects()
        u = info.start
        rng = np.random.default_rng(0)
        objs = tuple(sorted(int(i) for i in rng.choice(len(train), min(args.fd_objects, len(train)), replace=False)))
        preset = info.protocol()
        t0 = time.perf_counter()
        with make_executor(train.objects, preset, args.workers) as ex:
            fd_a = fd_gradient(ex, u, objs, args.fd_trials, info.difficulty, 1001, args.h, info.space)
            fd_b = fd_gradient(ex, u, objs, args.fd_trials, info.difficulty, 2002, args.h, info.space)
        fd_s = time.perf_counter() - t0
        fd = (fd_a + fd_b) / 2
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
        rows.append({
            "run": run, "dataset": info.dataset, "directional_slopes": slopes, "fd_trials_per_estimate": 2 * u.size * len(objs) * args.fd_trials,
            "fd_wall_s": fd_s, "fd_noise_floor_cosine": cosine(fd_a, fd_b),
            "cos_gen_fd": cosine(g_gen, fd), "cos_diffsim_fd": cosine(g_ds, fd), "cos_gen_diffsim": cosine(g_gen, g_ds),
            "gen_s_per_gradient": gen_s, "diffsim_s_per_gradient": ds_s, "diffsim_worlds": ds_obj.model.world_count,
            "fd_norm": float(np.linalg.norm(fd)), "gen_norm": float(np.linalg.norm(g_gen)),
            "diffsim_norm": float(np.linalg.norm(g_ds)),
        })
        print(json.dumps(rows[-1]), flush=True)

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
        for H in [int(x) for x in args.horizons.split(",")]:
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
    result = {"command": " ".join(["python", "scripts/gradient_report.py"] + (argv if argv is not None else sys.argv[1:])),
              "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "fd_step": args.h,
              "designs": rows, "horizons": horizons}
    write_json(Path(args.out), result)
    plot_horizons(Path(args.out).with_suffix(".png"), horizons)
    return 0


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
