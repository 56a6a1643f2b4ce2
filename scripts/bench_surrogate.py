"""Time one ascent step of the learned model over many starts: the plain forward on concatenated point
clouds against the batched one (object writes computed once, ``GEN.scatter`` / ``combine``). Prints JSON.

    python scripts/bench_surrogate.py --starts 16 --clouds 32 --repeats 3

Both paths run forward and backward with respect to the designs, on the members of ``--model`` (default:
the shipped ensemble), ``--threads`` torch threads; the figure is the median of ``--repeats`` steps.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--starts", type=int, default=16)
    p.add_argument("--clouds", type=int, default=32)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--model", default="", help="model folder or folder of them (default: the shipped ensemble)")
    args = p.parse_args(argv)

    import numpy as np
    import torch

    from wgripper.gripper.design import DesignSpace
    from wgripper.learn.points import FLAG_OBJECT, finger_cloud, finger_flags
    from wgripper.search.surrogate import Surrogate, load_ensemble, member_dirs, starts_around
    from wgripper.util import quiet_warp

    quiet_warp()
    torch.set_num_threads(args.threads)
    space = DesignSpace()
    models, names = load_ensemble(args.model)
    clouds = np.random.default_rng(0).normal(0, 0.02, (args.clouds, 128, 3)).astype(np.float32)
    u0 = starts_around(space.neutral, args.starts, 0.15, seed=0)
    import sys

    given = sys.argv[1:] if argv is None else argv
    out = {"command": " ".join(["python scripts/bench_surrogate.py", *given]), "starts": args.starts,
           "clouds": args.clouds, "threads": args.threads, "machine": platform.node(),
           "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "members": {}}
    for model, name, folder in zip(models, names, member_dirs(args.model)):
        sur = Surrogate([model], clouds, 1.0, space)
        obj = torch.tensor(clouds)
        flags = torch.tensor(np.concatenate([finger_flags(sur.pad.shape[0]), np.full(128, FLAG_OBJECT)]))
        K, C = args.starts, args.clouds

        def plain():
            u = torch.tensor(u0, dtype=torch.float32, requires_grad=True)
            f = finger_cloud(u, space, sur.pad)
            pts = torch.cat([f[:, None].expand(K, C, -1, -1), obj[None].expand(K, C, -1, -1)], 2).reshape(K * C, -1, 3)
            s = torch.sigmoid(model(pts, flags.expand(K * C, -1), torch.ones(K * C))).mean(-1).reshape(K, C).mean(1)
            s.sum().backward()

        def batched():
            u = torch.tensor(u0, dtype=torch.float32, requires_grad=True)
            sur.objective(sur.predict(u)).sum().backward()

        for p_ in model.parameters():
            p_.requires_grad_(False)
        row = {}
        for label, fn in (("plain_s", plain), ("batched_s", batched)):
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                fn()
                times.append(time.perf_counter() - t0)
            row[label] = statistics.median(times)
        row["speedup"] = row["plain_s"] / row["batched_s"]
        row["parameters"] = int(sum(p_.numel() for p_ in model.parameters()))
        out["members"][name] = {"folder": str(folder), **row}
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
