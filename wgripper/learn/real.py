"""Real trial logs, and adapting a trained GEN to them (node positions first, optionally the decoder).

Log format (CSV with a header, one row a trial; docs/refine.md):

    design,object,x,y,z,qx,qy,qz,qw,grasp_z,difficulty,grasp,shake

- design: 'neutral', a design JSON file or a design-run folder (relative paths are taken from the
  log's folder);
- object: a built-in object such as 'boxes/017', or a mesh file in metres (as measured; not rescaled);
- x, y, z: the object's centre of mass at the start [m], floor at z = 0, gripper closing along x;
- qx, qy, qz, qw: its orientation (unit quaternion, scalar last);
- grasp_z: palm-centre height at grasp [m];
- difficulty: peak shake speed d [m/s];
- grasp, shake: 0 or 1 (shake = 1 needs grasp = 1).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

COLUMNS = ("design", "object", "x", "y", "z", "qx", "qy", "qz", "qw", "grasp_z", "difficulty", "grasp", "shake")


class LogError(ValueError):
    """A real trial log that does not follow the format."""


def write_real_log(path: str | Path, rows: list[dict]) -> None:
    """Write rows (dicts with ``COLUMNS``) as a trial log, atomically."""
    import io

    from ..util import atomic_write_bytes

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS)
    w.writeheader()
    for r in rows:
        w.writerow({k: r[k] for k in COLUMNS})
    atomic_write_bytes(Path(path), buf.getvalue().encode())


def read_real_log(path: str | Path, object_points: int = 128) -> dict[str, np.ndarray]:
    """A log as dataset columns (design, object_points, difficulty, grasp, shake, split='real', object)."""
    from ..gripper.io import load_design
    from .data import resolve_objects
    from .points import posed_cloud

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"real trial log {path} does not exist")
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise LogError(f"{path}: missing column(s) {missing}; expected the header {','.join(COLUMNS)}")
        rows = list(reader)
    if not rows:
        raise LogError(f"{path}: no trials")
    designs: dict[str, np.ndarray] = {}
    cache: dict = {}
    cols: dict[str, list] = {k: [] for k in ("design", "object_points", "difficulty", "grasp", "shake", "object")}
    for line, r in enumerate(rows, start=2):
        where = f"{path} line {line}"
        spec = (r["design"] or "").strip()
        if spec not in designs:
            target = spec if spec == "neutral" or Path(spec).is_absolute() else str(path.parent / spec)
            try:
                u, space = load_design(target)
                if space.warped:
                    raise ValueError(f"a warped design ({space.describe()['kind']}); the model reads designs of the "
                                     "relief space")
                designs[spec] = space.expand(u)  # the model reads designs of the two-finger space
            except (FileNotFoundError, ValueError) as exc:
                raise LogError(f"{where}: design {spec!r}: {exc}") from None
        num = {}
        for k in ("x", "y", "z", "qx", "qy", "qz", "qw", "grasp_z", "difficulty"):
            try:
                num[k] = float(r[k])
            except (TypeError, ValueError):
                raise LogError(f"{where}: column {k!r} must be a number, got {r[k]!r}") from None
            if not np.isfinite(num[k]):
                raise LogError(f"{where}: column {k!r} must be finite, got {r[k]!r}")
        q = np.array([num["qx"], num["qy"], num["qz"], num["qw"]])
        if abs(np.linalg.norm(q) - 1.0) > 1e-3:
            raise LogError(f"{where}: (qx, qy, qz, qw) must be a unit quaternion, norm is {np.linalg.norm(q):.4g}")
        if num["z"] < 0.0 or num["grasp_z"] <= 0.0:
            raise LogError(f"{where}: z must be >= 0 and grasp_z > 0 (metres above the floor)")
        if not 0.0 <= num["difficulty"] <= 10.0:
            raise LogError(f"{where}: difficulty must be in [0, 10] m/s, got {num['difficulty']}")
        labels = {}
        for k in ("grasp", "shake"):
            if str(r[k]).strip() not in ("0", "1"):
                raise LogError(f"{where}: column {k!r} must be 0 or 1, got {r[k]!r}")
            labels[k] = str(r[k]).strip() == "1"
        if labels["shake"] and not labels["grasp"]:
            raise LogError(f"{where}: shake = 1 needs grasp = 1 (a dropped object cannot survive the shake)")
        obj_name = (r["object"] or "").strip()
        obj_path = path.parent / obj_name
        key = str(obj_path) if obj_path.is_file() else obj_name
        try:
            obj = resolve_objects([key], cache)[0]
        except ValueError as exc:
            raise LogError(f"{where}: {exc}") from None
        cols["design"].append(designs[spec].astype(np.float32))
        cols["object_points"].append(posed_cloud(obj, (num["x"], num["y"], num["z"]), q / np.linalg.norm(q),
                                                 num["grasp_z"], object_points, seed=line))
        cols["difficulty"].append(num["difficulty"])
        cols["grasp"].append(labels["grasp"])
        cols["shake"].append(labels["shake"])
        cols["object"].append(obj_name)
    out = {k: np.asarray(v) for k, v in cols.items()}
    out["difficulty"] = out["difficulty"].astype(np.float32)
    out["split"] = np.full(len(rows), "real")
    return out


def adapt(model_dir: str | Path, log: str | Path, out: str | Path, *, steps: int = 100, lr: float = 1e-3,
          decoder_steps: int = 0, decoder_lr: float = 3e-4, holdout: float = 0.25, seed: int = 0,
          device: str = "cpu") -> dict:
    """Adapt a GEN to a real log: node positions only (weights frozen), then optionally the decoder.

    A ``holdout`` share of the log's rows is kept out of adaptation and reports accuracy before and after.
    Writes OUT as a model folder (model.pt, model.json, keeping the source model's protocol version and
    contact revision) plus adapt.json. ``device`` is the torch device of the model and the rows.
    """
    import torch

    from ..util import write_json
    from ..util import check_device
    from .train import Batches, adapt_nodes, evaluate, load_model, model_version, save_model

    if not 0.0 <= holdout < 1.0:
        raise ValueError(f"holdout must be in [0, 1), got {holdout!r}")
    check_device("device", device)
    model, cfg = load_model(model_dir, device)
    version = model_version(model_dir)
    data = read_real_log(log, object_points=128)
    batches = Batches(data).to(device)
    rng = np.random.default_rng(seed)
    order = rng.permutation(len(data["grasp"]))
    n_hold = int(round(holdout * len(order)))
    hold, fit = np.sort(order[:n_hold]), np.sort(order[n_hold:])
    if len(fit) == 0:
        raise ValueError(f"{log}: no rows left to adapt on after holding out {n_hold}")
    splits = {"adapt": fit, **({"holdout": hold} if len(hold) else {})}
    before = evaluate(model, batches, splits)
    nodes_before = model.node_pos.detach().clone()
    node_losses = adapt_nodes(model, batches, fit, steps=steps, lr=lr, seed=seed)
    decoder_losses = []
    if decoder_steps > 0:
        decoder_losses = fine_tune_decoder(model, batches, fit, decoder_steps, decoder_lr, seed)
    after = evaluate(model, batches, splits)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    source = json.loads((Path(model_dir) / "model.json").read_text())
    save_model(model, cfg, out, protocol_version=version, contact_revision=source.get("contact_revision"))
    report = {"model": str(model_dir), "log": str(log), "rows": int(len(order)), "adapt_rows": int(len(fit)),
              "holdout_rows": int(len(hold)), "steps": steps, "decoder_steps": decoder_steps,
              "node_shift_m": float(torch.linalg.norm(model.node_pos.detach() - nodes_before, dim=1).mean()),
              "before": before, "after": after, "node_loss": node_losses[-1] if node_losses else None,
              "decoder_loss": decoder_losses[-1] if decoder_losses else None}
    write_json(out / "adapt.json", report)
    return report


def fine_tune_decoder(model, batches, idx: np.ndarray, steps: int, lr: float, seed: int = 0, batch: int = 64) -> list[float]:
    """Train only the decoder (the read-out MLP) on a few rows; every other weight and the nodes frozen."""
    from .train import fit_some

    return fit_some(model, list(model.decoder.parameters()), batches, idx, steps, lr, seed + 1, batch)
