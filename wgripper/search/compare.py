"""Design runs compared over seeds: the table ``scripts/reproduce_fig2.py`` writes.

Each run row (``run_row`` of a finished run directory) holds its held-out neutral and designed success,
the paired gain with its interval over test objects, the training score of its best design and, where
replayed, the MuJoCo cross-check's gains. ``aggregate`` gives per dataset and method the mean, min and
max over seeds and every seed's value, and "selected": per seed the method whose best design scored
higher on the training objects (never the test results).
"""

from __future__ import annotations

import json
from pathlib import Path

METHODS = ("es", "cl", "gen", "es-gen", "es-6")
"""Search methods in table order: plain CMA-ES, CMA-ES with the curriculum, the learned model's proposals
with a small simulated check, CMA-ES screened by the model (``search.surrogate``), and es-gen's control:
plain CMA-ES that simulates as many candidates a generation as es-gen does (``SurrogateConfig.keep``, 6)
and no model, so the two spend the same simulated trials."""
SUMMARY_KEY = {"es-6": "es"}
"""The key of a method's designed success in its run's summary.json where it is not the method's own name
(es-6 is a plain-ES run)."""
SELECTABLE = ("es", "cl")
"""The methods "selected" chooses between: both record their best design's score at D on every training
object (``design_run.select_final``), so their training scores compare."""


def parse_seeds(text: str) -> list[int]:
    """Comma-separated distinct integer seeds, e.g. '0,1,2'; a ValueError naming the text otherwise."""
    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise ValueError(f"expected comma-separated integers, got {text!r}") from None
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"expected distinct seeds, got {text!r}")
    return seeds


def run_row(run: Path, summary: dict, method: str, mujoco: bool, progress_fn=None, reference: bool = False,
            bullet: bool = False) -> dict:
    """One run's figures: held-out success and gain, the training score of its best design, and (with
    ``mujoco``) its MuJoCo cross-check on held-out trials (``RUN/crosscheck.json``, made when missing;
    ``progress_fn(stage, done, total)`` follows its stages, ``validate.crosscheck``). With ``bullet`` too,
    the cross-check also replays them in Bullet, the second reference (made again if the file has no Bullet
    replay), and the row gains Bullet's gain. With ``reference``
    too, the design ``wgripper reference`` keeps (chosen in MuJoCo on training objects) judged on the same
    held-out trials in both engines (``RUN/reference_heldout.json``, made when missing).

    The training score is ``best_design.json``'s, at D on every training object for runs whose file says
    so (``score_at``); older curriculum runs recorded a score at d < D there, so "selected" is only fair
    between runs that carry ``score_at``."""
    best = json.loads((run / "best_design.json").read_text())
    row = {"neutral": summary["neutral"], "designed": summary[SUMMARY_KEY.get(method, method)],
           "gain": summary["gain"],
           "train_score": best["score"], "wall_s": summary["wall_s"],
           "simulated_trials": summary["simulated_trials"], "trials_per_object": summary["trials_per_object"]}
    if mujoco:
        path = run / "crosscheck.json"
        cc = json.loads(path.read_text()) if path.is_file() else None
        if cc is None or (bullet and "bullet" not in cc["gain"]):
            from ..util import write_json
            from ..validate.crosscheck import crosscheck_run

            cc = crosscheck_run(run, summary["trials_per_object"], progress_fn=progress_fn, bullet=bullet)
            write_json(path, cc)
        # The replay draws its own held-out trials (seed + trials per object): both engines' gains on them.
        row.update(engine_gains(cc["gain"]))
        row["agreement"] = {d: {k: cc["agreement"][d][k] for k in ("grasp", "shake")} for d in ("flat", "designed")}
        if reference:
            row["reference"] = reference_row(run, summary["trials_per_object"], progress_fn)
    return row


def reference_row(run: Path, trials_per_object: int, progress_fn=None) -> dict:
    """The kept design of ``wgripper reference`` on a run (``validate.select.reference_stage`` with its
    defaults, run when ``RUN/reference_heldout.json`` is missing): its label and both engines' held-out
    gains over flat fingers on the trials of ``RUN/crosscheck.json``."""
    from ..validate.select import HELDOUT, reference_stage

    path = run / HELDOUT
    held = json.loads(path.read_text()) if path.is_file() else None
    if held is None or held["trials_per_object"] != trials_per_object:
        _, held = reference_stage(run, heldout_trials=trials_per_object, progress_fn=progress_fn)
    return {"chosen": held["reference_choice"], **engine_gains(held["gain"])}


def engine_gains(gain: dict) -> dict:
    """A cross-check report's paired gains (its "gain"): wgripper's on the replayed trials, MuJoCo's, and
    Bullet's where the report has a Bullet replay."""
    return {f"{key}_gain": {"score": gain[engine]["score"], "score_ci": gain[engine]["score_ci"]}
            for key, engine in (("replay", "wgripper"), ("mujoco", "mujoco"), ("bullet", "bullet"))
            if engine in gain}


def aggregate(runs: dict, seeds: list[int], methods: list[str]) -> dict:
    """Per dataset and method: the gain's mean over seeds, min and max, and every seed's value (wgripper
    and, where replayed, MuJoCo); and 'selected', per seed the method with the higher training score."""
    import numpy as np

    table: dict[str, dict] = {}
    for r in runs.values():
        table.setdefault(r["dataset"], {}).setdefault(r["method"], []).append(r)

    def spread(values):
        v = np.asarray(values, dtype=float)
        return {"mean": float(v.mean()), "min": float(v.min()), "max": float(v.max()), "per_seed": v.tolist()}

    def replayed(rows):
        """Both engines' gains on the replayed trials (``engine_gains``), over seeds."""
        res = {"replay_gain": spread([r["replay_gain"]["score"] for r in rows])}
        for key in ("mujoco_gain", "bullet_gain"):  # Bullet's only where every row replayed it
            if key == "mujoco_gain" or all(key in r for r in rows):
                res[key] = spread([r[key]["score"] for r in rows])
                res[f"{key}_ci"] = [r[key]["score_ci"] for r in rows]
                res[f"{key}_ci_excludes_zero"] = sum(r[key]["score_ci"][0] > 0 for r in rows)
        return res

    out = {}
    for name, by_method in table.items():
        row = {}
        for method, rs in by_method.items():
            rs = sorted(rs, key=lambda r: r["seed"])
            row[method] = {
                "seeds": [r["seed"] for r in rs],
                "neutral": spread([r["neutral"]["score"] for r in rs]),
                "designed": spread([r["designed"]["score"] for r in rs]),
                "gain": spread([r["gain"]["score"] for r in rs]),
                "gain_ci": [r["gain"]["score_ci"] for r in rs],
                "gain_ci_excludes_zero": sum(r["gain"]["score_ci"][0] > 0 for r in rs),
                "wall_s": spread([r["wall_s"] for r in rs]),
                "simulated_trials": spread([r["simulated_trials"] for r in rs]),
            }
            if all("mujoco_gain" in r for r in rs):
                row[method].update(replayed(rs))
            if all("reference" in r for r in rs):
                ref = [r["reference"] for r in rs]
                row[method]["reference"] = {"chosen": [x["chosen"] for x in ref], **replayed(ref)}
        if all(m in by_method for m in SELECTABLE):
            picks = []
            for seed in seeds:
                cand = [r for m in SELECTABLE for r in by_method[m] if r["seed"] == seed]
                if len(cand) == len(SELECTABLE):
                    picks.append(max(cand, key=lambda r: r["train_score"]))
            if picks:
                row["selected"] = {"methods": [r["method"] for r in picks],
                                   "gain": spread([r["gain"]["score"] for r in picks])}
                if all("mujoco_gain" in r for r in picks):
                    row["selected"]["mujoco_gain"] = spread([r["mujoco_gain"]["score"] for r in picks])
        out[name] = row
    return out


def _fmt(s: dict) -> str:
    return f"{s['mean']:+.3f} [{s['min']:+.3f}, {s['max']:+.3f}]"


def markdown_table(table: dict, budget: str, seeds: list[int]) -> str:
    lines = [f"Held-out gain over neutral (paired, score = (grasp + shake) / 2), budget `{budget}`, seeds "
             f"{', '.join(map(str, seeds))}: mean over seeds [min, max]; 'CI > 0' counts the seeds whose 95% "
             "interval over test objects excludes zero; 'selected' takes, per seed, the method whose best design "
             "scored higher on the training objects.", "",
             "The MuJoCo columns replay other held-out trials of the same test objects (the cross-check's seed): "
             "wgripper's gain on those trials stands beside MuJoCo's.", "",
             "| dataset | neutral | method | designed | gain (wgripper) | CI > 0 | replayed: wgripper "
             "| replayed: MuJoCo | CI > 0 | wall s | simulated trials |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, row in table.items():
        for method in [m for m in METHODS if m in row]:
            r = row[method]
            mj = ("", "", "")
            if "mujoco_gain" in r:
                mj = (_fmt(r["replay_gain"]), _fmt(r["mujoco_gain"]),
                      f"{r['mujoco_gain_ci_excludes_zero']}/{len(r['seeds'])}")
            lines.append(f"| {name} | {r['neutral']['mean']:.3f} | {method.upper()} | {r['designed']['mean']:.3f} "
                         f"| {_fmt(r['gain'])} | {r['gain_ci_excludes_zero']}/{len(r['seeds'])} | {mj[0]} | {mj[1]} "
                         f"| {mj[2]} | {r['wall_s']['mean']:.0f} | {r['simulated_trials']['mean']:.0f} |")
            if "reference" in r:
                ref = r["reference"]
                lines.append(f"| {name} | | {method.upper()}, kept in MuJoCo ({', '.join(ref['chosen'])}) | | | "
                             f"| {_fmt(ref['replay_gain'])} | {_fmt(ref['mujoco_gain'])} "
                             f"| {ref['mujoco_gain_ci_excludes_zero']}/{len(r['seeds'])} | | |")
        if "selected" in row:
            sel = row["selected"]
            mj = _fmt(sel["mujoco_gain"]) if "mujoco_gain" in sel else ""
            lines.append(f"| {name} | | selected ({'/'.join(m.upper() for m in sel['methods'])}) | "
                         f"| {_fmt(sel['gain'])} | | | {mj} | | | |")
    lines.append("")
    second = [(name, method, row[method]) for name, row in table.items() for method in METHODS
              if method in row and "bullet_gain" in row[method]]
    if second:
        lines += ["The same replayed trials in Bullet, the second reference (--bullet):", "",
                  "| dataset | method | replayed: Bullet | CI > 0 |", "|---|---|---|---|"]
        lines += [f"| {name} | {method.upper()} | {_fmt(r['bullet_gain'])} "
                  f"| {r['bullet_gain_ci_excludes_zero']}/{len(r['seeds'])} |" for name, method, r in second]
        lines.append("")
    return "\n".join(lines)


