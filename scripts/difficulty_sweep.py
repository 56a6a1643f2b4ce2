"""Flat fingers against the shake speed d, in wgripper and in stock MuJoCo, on the same trials.

    python scripts/difficulty_sweep.py --datasets boxes,xboxes,bottles,fruits,mugs,chairs,adversarial \
        --difficulties 1.0,1.25,1.5,2.0 --out runs/dsweep

PROTOCOL v3 designs for D = 1.0 m/s. Where flat fingers already hold nearly everything at D, there is
little for a design to win; this measures, per dataset and d, how often flat fingers hold (grasp, shake,
score) in both engines and how often the engines agree trial for trial, so that a target D where geometry
can matter is chosen on **training** objects (the default split), never on test results.

Each (dataset, d) point is one ``scripts/crosscheck_mujoco.py --dataset DS --design neutral`` report,
written to OUT/<dataset>_d<d>.json and reused when it was made with the same split, objects, trials and
seed (so the sweep resumes). OUT/difficulty_sweep.json holds the table, OUT/difficulty_sweep.md and
OUT/difficulty_sweep.png show it. Intervals are 95% bootstrap over objects, trials nested.
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime, timezone
from pathlib import Path

_HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(_HERE))

import crosscheck_mujoco  # noqa: E402  (the script beside this one)


def _floats(text: str) -> list[float]:
    try:
        vals = [float(t) for t in text.split(",") if t]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated shake speeds in m/s, got {text!r}") from None
    if not vals or any(not v >= 0 for v in vals):
        raise argparse.ArgumentTypeError(f"expected shake speeds >= 0 m/s, got {text!r}")
    return vals


def _point_args(ds: str, d: float, args, path: Path) -> list[str]:
    return ["--dataset", ds, "--design", "neutral", "--split", args.split, "--trials", str(args.trials),
            "--max-objects", str(args.max_objects), "--difficulty", f"{d:g}", "--seed", str(args.seed),
            "--out", str(path)]


def _matches(report: dict, ds: str, d: float, args) -> bool:
    """A stored point was made with this sweep's inputs."""
    want = {"dataset": ds, "design": "neutral", "split": args.split, "max_objects": args.max_objects,
            "trials_per_object": args.trials, "seed": args.seed}
    return (all(report.get(k) == v for k, v in want.items())
            and abs(float(report.get("difficulty", -1.0)) - d) < 1e-9)


def _row(report: dict) -> dict:
    s, a = report["success"], report["agreement"]["flat"]
    row = {"objects": report["object_count"], "trials": len(report["trials"]),
           "agreement": {"grasp": a["grasp"], "shake": a["shake"],
                         "shake_only_wgripper": a["shake_only_wgripper"], "shake_only_mujoco": a["shake_only_mujoco"]}}
    for engine in ("wgripper", "mujoco"):
        f = s[engine]["flat"]
        row[engine] = {k: f[k] for k in ("score", "score_ci", "grasp", "shake", "shake_ci")}
    return row


def main(argv=None) -> int:
    from wgripper.objects.datasets import BUILTIN
    from wgripper.util import write_json

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--datasets", default=",".join(BUILTIN))
    p.add_argument("--difficulties", type=_floats, default=[1.0, 1.25, 1.5, 2.0], help="shake speeds d [m/s]")
    p.add_argument("--split", choices=["train", "test", "all"], default="train")
    p.add_argument("--trials", type=int, default=8, help="trials per object (default: %(default)s)")
    p.add_argument("--max-objects", type=int, default=20, help="objects per dataset (default: %(default)s)")
    p.add_argument("--seed", type=int, default=11, help="scenario seed (default: %(default)s)")
    p.add_argument("--out", default="runs/dsweep")
    args = p.parse_args(argv)
    if args.trials < 1 or args.max_objects < 1:
        p.error("--trials and --max-objects must be >= 1")
    datasets = [d for d in args.datasets.split(",") if d]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table: dict[str, dict[str, dict]] = {}
    for ds in datasets:
        for d in args.difficulties:
            path = out / f"{Path(ds).name}_d{d:g}.json"
            report = json.loads(path.read_text()) if path.is_file() else None
            if report is None or not _matches(report, ds, d, args):
                crosscheck_mujoco.main(_point_args(ds, d, args, path))
                report = json.loads(path.read_text())
            table.setdefault(ds, {})[f"{d:g}"] = _row(report)
    write_json(out / "difficulty_sweep.json", {
        "command": " ".join(["python", "scripts/difficulty_sweep.py"] + (argv if argv is not None else sys.argv[1:])),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"), "design": "neutral", "split": args.split,
        "trials_per_object": args.trials, "max_objects": args.max_objects, "seed": args.seed,
        "interval": "95% bootstrap over objects, trials nested", "datasets": table})
    (out / "difficulty_sweep.md").write_text(markdown(table, args))
    _plot(table, out / "difficulty_sweep.png")
    print((out / "difficulty_sweep.md").read_text())
    return 0


def markdown(table: dict, args) -> str:
    lines = [f"Flat fingers, {args.split} objects (at most {args.max_objects} a dataset, {args.trials} trials each, "
             f"seed {args.seed}); score = (grasp + shake) / 2 with its 95% interval over objects; agreement is "
             "per trial between the engines.", "",
             "| dataset | d [m/s] | wgripper score | grasp / shake | MuJoCo score | grasp / shake | "
             "agreement grasp / shake | shake held in one engine only (wgripper / MuJoCo) |",
             "|---|---|---|---|---|---|---|---|"]
    for ds, rows in table.items():
        for d, r in rows.items():
            w, m, a = r["wgripper"], r["mujoco"], r["agreement"]
            lines.append(f"| {Path(ds).name} | {d} | {w['score']:.3f} [{w['score_ci'][0]:.3f}, "
                         f"{w['score_ci'][1]:.3f}] | {w['grasp']:.2f} / {w['shake']:.2f} | {m['score']:.3f} [{m['score_ci'][0]:.3f}, "
                         f"{m['score_ci'][1]:.3f}] | {m['grasp']:.2f} / {m['shake']:.2f} | {a['grasp']:.2f} / "
                         f"{a['shake']:.2f} | {a['shake_only_wgripper']} / {a['shake_only_mujoco']} |")
    return "\n".join(lines) + "\n"


def _plot(table: dict, path: Path) -> None:
    """Flat-finger shake rate against d per dataset: wgripper solid, MuJoCo dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for i, (ds, rows) in enumerate(table.items()):
        ds_d = [float(d) for d in rows]
        colour = f"C{i % 10}"
        ax.plot(ds_d, [r["wgripper"]["shake"] for r in rows.values()], "-o", color=colour, label=Path(ds).name)
        ax.plot(ds_d, [r["mujoco"]["shake"] for r in rows.values()], "--s", color=colour, alpha=0.7)
    ax.set_xlabel("shake speed d [m/s]")
    ax.set_ylabel("flat fingers: shake success")
    ax.set_ylim(0, 1.02)
    ax.set_title("flat fingers against d (solid: wgripper, dashed: MuJoCo)")
    ax.legend(fontsize=8, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
