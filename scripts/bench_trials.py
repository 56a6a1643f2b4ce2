"""Throughput, memory and fidelity of batched grasp trials; prints JSON.

Examples:
    python scripts/bench_trials.py --preset bench --trials 256 --json
    python scripts/bench_trials.py --preset bench --trials 512 --processes 2 --json
    python scripts/bench_trials.py --preset bench --sweep 16,64,256,1024 --json
    python scripts/bench_trials.py --preset bench --dataset mugs --trials 256 --json
    python scripts/bench_trials.py --preset bench --grip-force 1.5 --trials 160 --json
    python scripts/bench_trials.py --preset bench --trials 256 --mujoco --json
    python scripts/bench_trials.py --preset bench --trials 256 --design runs/s25/adversarial-warped-s0 --json

Timing excludes kernel compilation and model building (a warm-up batch runs first, as in a design run
where both happen once per process). With --processes P, P worker processes each run trials/P trials
after a common barrier and the rate is total trials over the slowest worker's wall time.

With --mujoco the same run also replays `bench` trials of the four bench objects in stock MuJoCo
(``wgripper.validate.mujoco_ref``: 'multi' mode, --mujoco-envs trials side by side in one model, one
thread) and reports its rate beside ours and their ratio; MuJoCo's model building is timed apart.
MuJoCo steps at --mujoco-dt, by default 2 ms, the step of the flat-finger bench that the throughput
floor was set against; the reference's own step (``mujoco_ref.DT``, finer: docs/benchmarks.md,
"The reference's step") is slower in proportion, so quote its ratio apart.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import platform
import resource
import statistics
import subprocess
import sys
import time
from datetime import datetime, timezone


def _objects(args):
    from wgripper.objects.datasets import load_dataset

    if args.dataset == "bench":
        return load_dataset("bench").objects
    return load_dataset(args.dataset, count=args.count).objects


def _preset(args):
    from wgripper.config import get_preset, parse_overrides

    over = {}
    if args.grip_force is not None:
        over["grip_force"] = args.grip_force
    if args.dt is not None:
        over["dt"] = args.dt
    try:
        over.update(parse_overrides(args.override))
    except ValueError as e:
        raise SystemExit(f"--override: {e}") from None
    return get_preset(args.preset, **over)


def _kernel_options(args) -> None:
    """--opt-level: the optimisation level Warp compiles our kernel modules with (its CPU default is 2)."""
    if args.opt_level is None:
        return
    import warp as wp

    from wgripper.kernels import contact_solve, finger_contact, finger_field, finger_surface, hand_schedule, object_sdf

    for module in (contact_solve, finger_contact, finger_field, finger_surface, hand_schedule, object_sdf):
        wp.set_module_options({"optimization_level": args.opt_level}, module=module)


def _digest(res) -> str:
    """A short hash of a batch's final object poses: equal digests mean bit-identical trials."""
    import hashlib

    return hashlib.sha1(res.final_position.tobytes() + res.final_quat.tobytes()).hexdigest()[:12]


def _design(args):
    """(design vector, its space): --design's file, else the flat fingers."""
    from wgripper.gripper.design import DesignSpace
    from wgripper.gripper.io import load_design

    if args.design is None:
        return DesignSpace().neutral, DesignSpace()
    return load_design(args.design)


def _run_once(args, objects, trials_total: int, seed: int, device: str | None):
    import numpy as np

    from wgripper.sim.trials import run_trials

    per_object = max(1, trials_total // len(objects))
    u, space = _design(args)
    return run_trials(u, objects, per_object, args.difficulty, _preset(args), seed=seed, design_space=space,
                      device=device), np


def _worker(args, trials: int, barrier, queue, seed: int) -> None:
    from wgripper.util import quiet_warp

    quiet_warp()
    _kernel_options(args)
    objects = _objects(args)
    _run_once(args, objects, trials, seed + 99, args.device)  # warm-up: compile, build model
    barrier.wait()
    t0 = time.perf_counter()
    res, _ = _run_once(args, objects, trials, seed, args.device)
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    queue.put({"wall": wall, "trials": int(res.layout.world_count), "grasp": float(res.grasp.mean()),
               "shake": float(res.shake.mean()), "rss": rss})


def bench_processes(args) -> dict:
    """Throughput of P processes running concurrently (one Warp CPU core each)."""
    ctx = mp.get_context("spawn")
    runs = []
    for r in range(args.repeat):
        barrier = ctx.Barrier(args.processes)
        queue = ctx.Queue()
        per = args.trials // args.processes
        procs = [ctx.Process(target=_worker, args=(args, per, barrier, queue, 1000 * r + k)) for k in range(args.processes)]
        for p in procs:
            p.start()
        outs = [queue.get() for _ in procs]
        for p in procs:
            p.join()
        total = sum(o["trials"] for o in outs)
        runs.append({"trials_per_s": total / max(o["wall"] for o in outs), "outs": outs})
    best = runs[-1]["outs"]
    return {
        "trials_per_s": statistics.median(r["trials_per_s"] for r in runs),
        "trials_per_s_runs": [round(r["trials_per_s"], 2) for r in runs],
        "world_count_per_process": best[0]["trials"],
        "grasp": sum(o["grasp"] for o in best) / len(best),
        "shake": sum(o["shake"] for o in best) / len(best),
        "peak_rss_mb_per_process": max(o["rss"] for o in best),
    }


def bench_single(args) -> dict:
    """One process: a warm-up batch, then ``repeat`` timed batches with fresh seeds."""
    from wgripper.util import quiet_warp

    quiet_warp()
    _kernel_options(args)
    objects = _objects(args)
    _run_once(args, objects, args.trials, 999, args.device)
    rates, results = [], []
    for r in range(args.repeat):
        res, np = _run_once(args, objects, args.trials, args.seed + r, args.device)
        rates.append(res.trials_per_s)
        results.append(res)
    res = results[0]
    d = res.scenario.difficulty
    per_object = {}
    for o, obj in enumerate(objects if len(objects) <= 8 else []):
        per_object[obj.name] = {
            "grasp": float(res.grasp[0, o].mean()),
            "shake": float(res.shake[0, o].mean()),
            "shake_by_difficulty": {f"{x:g}": float(res.shake[0, o][d[o] == x].mean()) for x in np.unique(d[o])},
            "max_penetration_mm": float(res.max_penetration[0, o].max() * 1000),
        }
    import numpy as _np

    all_grasp = _np.concatenate([r.grasp.ravel() for r in results])
    all_shake = _np.concatenate([r.shake.ravel() for r in results])
    shake_by_d = {}
    all_d = _np.concatenate([_np.broadcast_to(r.scenario.difficulty[None], r.shake.shape).ravel() for r in results])
    for x in _np.unique(all_d):
        shake_by_d[f"{x:g}"] = float(all_shake[all_d == x].mean())
    return {
        "trials_per_s": statistics.median(rates),
        "trials_per_s_runs": [round(x, 2) for x in rates],
        "world_count": int(res.layout.world_count),
        "grasp": float(all_grasp.mean()),
        "shake": float(all_shake.mean()),
        "shake_by_difficulty": shake_by_d,
        "trials_measured": int(all_grasp.size),
        "final_pose_digest": _digest(res),
        "nonfinite_worlds": int(sum(r.nonfinite.sum() for r in results)),
        "per_object": per_object,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def bench_mujoco(args) -> dict:
    """MuJoCo's throughput on `bench` trials of the four bench objects, one thread, stepping timed alone."""
    from wgripper.config import get_preset
    from wgripper.gripper.design import DesignSpace
    from wgripper.objects.datasets import load_dataset
    from wgripper.sim.scenario import make_scenario
    from wgripper.validate.mujoco_ref import run_mujoco_trials

    objects = load_dataset("bench").objects
    preset = get_preset("bench", **({} if args.grip_force is None else {"grip_force": args.grip_force}))
    per_object = max(1, (args.mujoco_trials or args.trials) // len(objects))
    scenario = make_scenario(objects, per_object, preset.trial, args.difficulty, args.seed)
    space = DesignSpace()
    res = run_mujoco_trials(objects, scenario, space.to_control(space.neutral), preset, envs_per_model=args.mujoco_envs,
                            dt=args.mujoco_dt)
    n = int(res.grasp.size)
    return {
        "preset": "bench", "objects": [o.name for o in objects], "trials": n, "dt": args.mujoco_dt,
        "envs_per_model": args.mujoco_envs, "threads": 1, "version": res.info["version"], "solver": res.info["solver"],
        "trials_per_s": res.trials_per_s,
        "trials_per_s_incl_setup": n / (res.wall_time + res.setup_time),
        "wall_s": res.wall_time, "setup_s": res.setup_time,
        "grasp": float(res.grasp.mean()), "shake": float(res.shake.mean()),
        "per_object": {o.name: {"grasp": float(res.grasp[i].mean()), "shake": float(res.shake[i].mean())}
                       for i, o in enumerate(objects)},
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--preset", default="bench")
    p.add_argument("--trials", type=int, default=256, help="trials (= worlds) per batch, over all processes")
    p.add_argument("--processes", type=int, default=1)
    p.add_argument("--repeat", type=int, default=3, help="timed batches; the median rate is reported")
    p.add_argument("--dataset", default="bench", help="'bench' (the four bench objects) or a dataset name")
    p.add_argument("--count", type=int, default=4, help="objects of --dataset to use")
    p.add_argument("--difficulty", type=float, default=0.75, help="d for presets without per-trial d")
    p.add_argument("--grip-force", type=float, default=None)
    p.add_argument("--dt", type=float, default=None)
    p.add_argument("--override", action="append", default=[], metavar="KEY=VALUE",
                   help="a TrialConfig / SimConfig field of the preset, e.g. edge_crossings=0 (repeatable)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--design", default=None, help="a design file (or run directory) to time instead of the flat "
                   "fingers, of either design space (default: flat fingers)")
    p.add_argument("--device", default=None, help="Warp device, e.g. cpu or cuda:0")
    p.add_argument("--sweep", default=None, help="comma-separated world counts, each in a fresh process")
    p.add_argument("--json", action="store_true", help="print one JSON object (always JSON; kept for clarity)")
    p.add_argument("--mujoco", action="store_true", help="also measure MuJoCo on bench trials (needs mujoco)")
    p.add_argument("--mujoco-trials", type=int, default=None, help="MuJoCo trials (default: --trials)")
    p.add_argument("--mujoco-envs", type=int, default=16, help="MuJoCo trials per model ('multi' mode)")
    p.add_argument("--mujoco-dt", type=float, default=0.002,
                   help="MuJoCo's time step [s] (default: %(default)s, the flat-finger bench's)")
    p.add_argument("--opt-level", type=int, default=None, choices=[0, 1, 2, 3],
                   help="compile our Warp kernels at this optimisation level (default: Warp's, 2 on the CPU)")
    args = p.parse_args(argv)

    meta = {
        "command": " ".join(["python", "scripts/bench_trials.py"] + (argv if argv is not None else sys.argv[1:])),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": f"{platform.machine()} {platform.processor() or ''} {mp.cpu_count()} cores".strip(),
        "device": args.device or "cpu",
        "preset": args.preset, "dataset": args.dataset, "grip_force": args.grip_force, "overrides": args.override,
        "processes": args.processes, "repeat": args.repeat, "opt_level": args.opt_level, "design": args.design,
    }
    if args.sweep:
        rows = []
        for w in [int(x) for x in args.sweep.split(",")]:
            cmd = [sys.executable, __file__, "--preset", args.preset, "--trials", str(w), "--repeat", str(args.repeat),
                   "--dataset", args.dataset, "--count", str(args.count), "--seed", str(args.seed)]
            if args.device:
                cmd += ["--device", args.device]
            if args.opt_level is not None:
                cmd += ["--opt-level", str(args.opt_level)]
            for item in args.override:
                cmd += ["--override", item]
            if args.design:
                cmd += ["--design", args.design]
            out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            r = json.loads(out)
            rows.append({k: r[k] for k in ("world_count", "trials_per_s", "trials_per_s_runs", "peak_rss_mb", "grasp", "shake")})
        print(json.dumps({**meta, "sweep": rows}, indent=2))
        return 0
    result = bench_processes(args) if args.processes > 1 else bench_single(args)
    if args.mujoco:
        result["mujoco"] = bench_mujoco(args)
        result["ratio_wgripper_to_mujoco"] = result["trials_per_s"] / result["mujoco"]["trials_per_s"]
    print(json.dumps({**meta, **result}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
