"""Training, evaluation and node-position adaptation of the grasp-success models (docs/gen.md).

Model directory: ``model.pt`` (a state dict, loaded with ``weights_only=True``), ``model.json`` (the
architecture, with the protocol version and design space of its training data), ``report.json``
(metrics per split beside the baselines) and ``curves.png``.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from .. import provenance
from ..config import PROTOCOL_VERSION, check_positive_int
from ..gripper.design import DesignSpace
from ..util import atomic_write_bytes, check_device, write_json
from .data import dataset_contact_revision, dataset_version, load_columns
from .gen import MODELS
from .points import FLAG_LEFT, FLAG_OBJECT, FLAG_RIGHT, finger_cloud, finger_flags, pad_samples

log = logging.getLogger(__name__)

SPLITS = ("train", "val", "new_gripper", "new_object")


@dataclass(frozen=True)
class TrainConfig:
    """How a grasp-success model is trained (docs/gen.md, "Model")."""

    model: str = "gen"
    """'gen' or 'deepsets'."""
    epochs: int = 12
    """Passes over the training rows."""
    batch: int = 64
    """Rows per optimiser step."""
    lr: float = 1e-3
    """Adam learning rate of the weights (GEN: 3e-3 in the original; lower is steadier here)."""
    lr_nodes: float = 3e-4
    """Adam learning rate of the node positions (the original GEN's, docs/gen.md)."""
    hidden: int = 64
    """Width of every hidden layer and of the node states."""
    steps: int = 4
    """GEN: message-passing rounds over the node grid."""
    val_fraction: float = 0.1
    """Share of the 'train' rows held out to pick the epoch."""
    mirror: bool = True
    """Augment: each training batch mirrors a random half of its rows in x with the fingers' flags
    swapped. The protocol is symmetric under that mirror (fingers close along x from both sides)."""
    point_pool: bool = True
    """GEN: also read out the mean and max of the point encodings over all points (see GEN)."""
    seed: int = 0
    """Seed of the weights, the validation split and the batch order."""
    threads: int = 2
    """torch CPU threads."""
    pair_weight: float = 0.0
    """Weight of a ranking loss within scenarios (``scenario_keys``): besides each batch of rows, every step
    takes ``pair_groups`` scenarios (all their training rows) and adds the logistic loss, on the difference
    of their logits, of each pair of rows of one scenario whose labels differ. Within a scenario only the
    fingers differ, so this loss teaches which fingers help on an object, where the rows' own loss mostly
    teaches which objects are hard (docs/gen.md). 0 (the default, and every model trained before
    2026-12-24): off."""
    pair_groups: int = 4
    """Scenarios in each step's ranking batch (with ``pair_weight`` > 0)."""

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {sorted(MODELS)}, got {self.model!r}")
        for name in ("epochs", "batch", "hidden", "steps", "threads", "pair_groups"):
            check_positive_int(name, getattr(self, name))
        if not (isinstance(self.pair_weight, (int, float)) and math.isfinite(self.pair_weight)
                and self.pair_weight >= 0):
            raise ValueError(f"pair_weight must be a finite number >= 0, got {self.pair_weight!r}")
        for name in ("lr", "lr_nodes"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if not (isinstance(self.val_fraction, (int, float)) and 0.0 < self.val_fraction < 1.0):
            raise ValueError(f"val_fraction must be in (0, 1), got {self.val_fraction!r}")


class Batches:
    """Tensors of a dataset: finger clouds per design (Warp path, computed once) + object clouds per row."""

    def __init__(self, data: dict[str, np.ndarray], pad_shape=(8, 12)) -> None:
        self.pad = torch.tensor(pad_samples(*pad_shape))
        designs, inverse = np.unique(data["design"], axis=0, return_inverse=True)
        self.designs = designs
        """The distinct design vectors (numpy, as the dataset's design column); row i's is designs[design_index[i]]."""
        self.design_index = torch.tensor(inverse.ravel(), dtype=torch.long)
        with torch.no_grad():
            self.fingers = finger_cloud(torch.tensor(designs, dtype=torch.float32), DesignSpace(), self.pad)
        self.objects = torch.tensor(data["object_points"], dtype=torch.float32)
        self.d = torch.tensor(data["difficulty"], dtype=torch.float32)
        self.y = torch.tensor(np.stack([data["grasp"], data["shake"]], 1), dtype=torch.float32)
        S2, M = self.fingers.shape[1], self.objects.shape[1]
        self.flags = torch.tensor(np.concatenate([finger_flags(S2 // 2), np.full(M, FLAG_OBJECT)]), dtype=torch.long)
        self.scenario = scenario_keys(data)
        """Each row's scenario id (numpy; -1: shared with no other row)."""

    def row_designs(self, idx: np.ndarray) -> np.ndarray:
        """The design vectors of rows idx (numpy)."""
        return self.designs[self.design_index[torch.as_tensor(idx, dtype=torch.long)].cpu().numpy()]

    def to(self, device: str | torch.device) -> Batches:
        """The tensors moved to ``device`` (in place; returns self)."""
        for name in ("pad", "design_index", "fingers", "objects", "d", "y", "flags"):
            setattr(self, name, getattr(self, name).to(device))
        return self

    def get(self, idx: torch.Tensor):
        idx = torch.as_tensor(idx, device=self.y.device)
        pts = torch.cat([self.fingers[self.design_index[idx]], self.objects[idx]], 1)
        return pts, self.flags.expand(len(idx), -1), self.d[idx], self.y[idx]


def scenario_keys(data: dict[str, np.ndarray]) -> np.ndarray:
    """Each row's scenario, the (object, pose, shake speed) that several designs were simulated in, as an id
    [N] int64; -1 for a row that shares its scenario with no other (a row of a design run's trial log, or
    rows without ``object_id`` and ``design_id`` columns).

    ``data.generate_dataset`` simulates each chunk of the pool's designs on an object in one pose (one seed
    for the chunk and shake level) at one d, and which chunk meets an object at a d is fixed by the object and
    the level (the rotation ``(object + chunk + level) % levels == 0``): so (object_id, difficulty) names
    the scenario. Rows added from trial logs as whole scenarios (``data.add_log_scenarios``) carry their own
    ``scenario_id`` (>= 0), numbered after the pool's."""
    n = len(data["grasp"])
    if "object_id" not in data or "design_id" not in data:
        return np.full(n, -1, dtype=np.int64)
    obj = np.asarray(data["object_id"], dtype=np.int64)
    d = np.round(np.asarray(data["difficulty"], dtype=np.float64) * 1000.0).astype(np.int64)
    _, key = np.unique(np.stack([obj, d], 1), axis=0, return_inverse=True)
    keys = np.where((np.asarray(data["design_id"]) >= 0) & (obj >= 0), key.ravel(), -1).astype(np.int64)
    if "scenario_id" in data:
        sid = np.asarray(data["scenario_id"], dtype=np.int64)
        logged = sid >= 0
        keys[logged] = int(key.max()) + 1 + sid[logged]
    return keys


def scenario_groups(keys: np.ndarray, rows: np.ndarray) -> list[np.ndarray]:
    """The given rows grouped by scenario (``scenario_keys``), groups of one row and rows without a
    scenario left out; each group's rows in ascending order."""
    rows = np.asarray(rows)
    k = keys[rows]
    rows, k = rows[k >= 0], k[k >= 0]
    order = np.lexsort((rows, k))
    rows, k = rows[order], k[order]
    groups = np.split(rows, np.flatnonzero(np.diff(k)) + 1) if len(rows) else []
    return [g for g in groups if len(g) > 1]


def ranking_pairs(y: np.ndarray, sizes: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(better, worse, label) row positions of every pair within consecutive groups of the given sizes whose
    label (column of y [n, 2]) differs: better's label is 1, worse's 0."""
    better, worse, label = [], [], []
    start = 0
    for size in sizes:
        for j in range(y.shape[1]):
            col = y[start:start + size, j] > 0.5
            pos, neg = np.flatnonzero(col) + start, np.flatnonzero(~col) + start
            if len(pos) and len(neg):
                b, w = np.meshgrid(pos, neg, indexing="ij")
                better.append(b.ravel())
                worse.append(w.ravel())
                label.append(np.full(b.size, j))
        start += size
    if not better:
        return (np.zeros(0, dtype=np.int64),) * 3
    return np.concatenate(better), np.concatenate(worse), np.concatenate(label)


def mirror_x(points: torch.Tensor, flags: torch.Tensor, rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The chosen rows mirrored in x (x -> -x), left and right finger flags swapped."""
    points = points.clone()
    points[rows, :, 0] = -points[rows, :, 0]
    flags = flags.clone()
    f = flags[rows]
    flags[rows] = torch.where(f == FLAG_LEFT, FLAG_RIGHT, torch.where(f == FLAG_RIGHT, FLAG_LEFT, f))
    return points, flags


def split_indices(data: dict[str, np.ndarray], val_fraction: float, seed: int) -> dict[str, np.ndarray]:
    """Row indices of each split; 'val' is a random share of 'train' rows used to pick the epoch."""
    split = data["split"]
    train = np.nonzero(split == "train")[0]
    rng = np.random.default_rng(seed)
    rng.shuffle(train)
    n_val = int(len(train) * val_fraction)
    return {"train": np.sort(train[n_val:]), "val": np.sort(train[:n_val]),
            "new_gripper": np.nonzero(split == "new_gripper")[0], "new_object": np.nonzero(split == "new_object")[0]}


def predict(model, batches: Batches, idx: np.ndarray, batch: int = 256) -> np.ndarray:
    """Probabilities [len(idx), 2] of grasp and shake."""
    model.eval()
    out = []
    with torch.no_grad():
        for s in range(0, len(idx), batch):
            pts, fl, d, _ = batches.get(torch.as_tensor(idx[s:s + batch]))
            out.append(torch.sigmoid(model(pts, fl, d)).cpu())
    return torch.cat(out).numpy() if out else np.zeros((0, 2))


def roc_auc(y: np.ndarray, p: np.ndarray) -> float:
    """Area under the ROC curve (Mann-Whitney U with ties averaged); NaN with one class only."""
    y = y.astype(bool)
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    from scipy.stats import rankdata

    ranks = rankdata(p)
    return float((ranks[y].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def paired_auc(keys: np.ndarray, y: np.ndarray, p: np.ndarray, designs: np.ndarray | None = None,
               within: float | None = None) -> tuple[float, int]:
    """(share, pairs): over the pairs of rows of one scenario (``scenario_keys``) whose labels y differ, the
    share that p orders right (ties count half), and how many such pairs there are; NaN with none. With the
    rows' ``designs`` and a distance ``within``, only the pairs whose two designs lie closer than that (L2).

    Across scenarios a model can score by telling hard objects from easy ones; within one only the
    fingers differ, so this is what it knows of which fingers help: 0.5 is nothing."""
    y = y.astype(bool)
    right, pairs = 0.0, 0
    for g in scenario_groups(keys, np.arange(len(keys))):
        pos, neg = g[y[g]], g[~y[g]]
        if not (len(pos) and len(neg)):
            continue
        diff = p[pos][:, None] - p[neg][None, :]
        if within is not None:
            diff = diff[np.linalg.norm(designs[pos][:, None, :] - designs[neg][None, :, :], axis=-1) < within]
        right += float((diff > 0).sum() + 0.5 * (diff == 0).sum())
        pairs += int(diff.size)
    return (right / pairs if pairs else float("nan")), pairs


NEAR_PAIR = 1.0
"""Design distance (L2, normalised units, both fingers) below which ``metrics`` also reports a pair as near: about
the spread of a CMA-ES population at the default budget (its candidates lie 0.57-0.91 apart, median 0.73, in session
23's adversarial run), where a screen of es-gen has to tell them apart (docs/gen.md, "What the GEN resolves")."""


def metrics(y: np.ndarray, p: np.ndarray, bins: int = 10, keys: np.ndarray | None = None,
            designs: np.ndarray | None = None) -> dict:
    """Accuracy, balanced accuracy, ROC AUC and expected calibration error of one binary label; with the
    rows' scenario ``keys`` also the within-scenario ranking (``paired_auc``: ``paired_auc``, ``pairs``), and
    with their ``designs`` too that ranking over the pairs closer than ``NEAR_PAIR`` (``paired_auc_near``,
    ``pairs_near``)."""
    y = y.astype(bool)
    pred = p >= 0.5
    tpr = pred[y].mean() if y.any() else float("nan")
    tnr = (~pred[~y]).mean() if (~y).any() else float("nan")
    edges = np.linspace(0, 1, bins + 1)
    which = np.clip(np.digitize(p, edges) - 1, 0, bins - 1)
    ece = sum(abs(p[which == b].mean() - y[which == b].mean()) * (which == b).mean() for b in range(bins) if (which == b).any())
    out = {"accuracy": float((pred == y).mean()), "balanced_accuracy": float(np.nanmean([tpr, tnr])),
           "auc": roc_auc(y, p), "ece": float(ece), "positive_rate": float(y.mean()), "n": int(len(y))}
    if keys is not None:
        out["paired_auc"], out["pairs"] = paired_auc(keys, y, p)
        if designs is not None:
            out["paired_auc_near"], out["pairs_near"] = paired_auc(keys, y, p, designs, NEAR_PAIR)
    return out


def evaluate(model, batches: Batches, splits: dict[str, np.ndarray]) -> dict:
    out = {}
    for name, idx in splits.items():
        if len(idx) == 0:
            continue
        p = predict(model, batches, idx)
        y = batches.y[idx].cpu().numpy()
        keys, designs = batches.scenario[idx], batches.row_designs(idx)
        out[name] = {k: metrics(y[:, j], p[:, j], keys=keys, designs=designs) for j, k in enumerate(("grasp", "shake"))}
    return out


def base_rate_report(batches: Batches, splits: dict[str, np.ndarray]) -> dict:
    """The base-rate baseline: predict the training split's positive rate for everyone."""
    rate = batches.y[splits["train"]].mean(0).cpu().numpy()
    out = {}
    for name, idx in splits.items():
        if len(idx) == 0:
            continue
        y = batches.y[idx].cpu().numpy()
        keys, designs = batches.scenario[idx], batches.row_designs(idx)
        out[name] = {k: metrics(y[:, j], np.full(len(idx), rate[j]), keys=keys, designs=designs)
                     for j, k in enumerate(("grasp", "shake"))}
    return out


def build_model(cfg: TrainConfig):
    torch.manual_seed(cfg.seed)
    if cfg.model == "gen":
        return MODELS["gen"](hidden=cfg.hidden, steps=cfg.steps, seed=cfg.seed, point_pool=cfg.point_pool)
    if cfg.model == "deepsets":
        return MODELS["deepsets"](hidden=cfg.hidden)
    raise ValueError(f"model must be 'gen' or 'deepsets', got {cfg.model!r}")


TRAIN_STATE = "train_state.pt"


def train(cfg: TrainConfig, data_dir: str | Path, out: str | Path, progress: bool = True, resume: bool = False,
          stop_after: int | None = None, device: str = "cpu") -> dict:
    """Train one model on a dataset; keeps the epoch with the best validation loss; writes the model dir.

    After every epoch OUT/train_state.pt holds everything needed to continue (weights, optimiser,
    schedule, data order, history); ``resume=True`` continues from it exactly. ``stop_after`` ends the
    call after that many epochs in total (a test's stand-in for a killed run). ``device`` is the torch
    device of the model and the batches. A dataset of another protocol version is refused.
    """
    from tqdm import tqdm

    check_device("device", device)
    provenance.require_current(dataset_version(data_dir), f"the GEN dataset {data_dir}",
                               "labels of two protocol versions do not mix; make the dataset again with "
                               "'wgripper gen dataset'")
    torch.set_num_threads(cfg.threads)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = load_columns(data_dir)
    contact_revision = dataset_contact_revision(data_dir)
    batches = Batches(data).to(device)
    splits = split_indices(data, cfg.val_fraction, cfg.seed)
    model = build_model(cfg).to(device)
    node_params = [model.node_pos] if hasattr(model, "node_pos") else []
    other = [p for p in model.parameters() if all(p is not q for q in node_params)]
    groups = [{"params": other, "lr": cfg.lr}] + ([{"params": node_params, "lr": cfg.lr_nodes}] if node_params else [])
    opt = torch.optim.Adam(groups)
    # Cosine decay of every learning rate to 5% over the run: the validation loss of a constant rate
    # jumps by 10-20% between epochs, and the kept epoch would be a matter of luck.
    total_steps = cfg.epochs * max(1, -(-len(splits["train"]) // cfg.batch))
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda k: 0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(k, total_steps) / total_steps)))
    lossf = torch.nn.BCEWithLogitsLoss()
    rng = np.random.default_rng(cfg.seed)
    history, best, best_state, start = [], float("inf"), None, 0
    if resume:
        if not (out / TRAIN_STATE).is_file():
            raise FileNotFoundError(f"{out}: no {TRAIN_STATE} to resume from")
        st = torch.load(out / TRAIN_STATE, weights_only=True, map_location=device)
        provenance.require_current(provenance.version_of(st, str(out / TRAIN_STATE)), f"the training in {out}",
                                   "start a new training with another --out")
        if {**asdict(TrainConfig()), **st["config"]} != asdict(cfg):  # a field added since: its default
            raise ValueError(f"{out}: the saved training used another config {st['config']}; not resuming")
        model.load_state_dict(st["model"])
        opt.load_state_dict(st["opt"])
        sched.load_state_dict(st["sched"])
        rng.bit_generator.state = st["rng"]
        history, best, best_state, start = st["history"], st["best"], st["best_state"], st["epoch"]
    t0 = time.perf_counter() - (history[-1]["wall_s"] if history else 0.0)
    train_idx = splits["train"]
    pair_groups = ranking_groups(batches, train_idx, data_dir) if cfg.pair_weight > 0 else []
    end = cfg.epochs if stop_after is None else min(cfg.epochs, stop_after)
    bar = tqdm(range(start, end), desc=f"train {cfg.model}", disable=not progress, initial=start, total=cfg.epochs)
    for epoch in bar:
        model.train()
        order = rng.permutation(train_idx)
        total, pair_total, n_steps = 0.0, 0.0, 0
        for s in range(0, len(order), cfg.batch):
            pts, fl, d, y = batches.get(torch.as_tensor(order[s:s + cfg.batch]))
            if cfg.mirror:
                pts, fl = mirror_x(pts, fl, torch.as_tensor(rng.random(len(y)) < 0.5, device=pts.device))
            loss = lossf(model(pts, fl, d), y)
            total += float(loss.detach()) * len(y)
            if pair_groups:
                pair = ranking_loss(model, batches, pair_groups, cfg.pair_groups, cfg.mirror, rng)
                pair_total += float(pair.detach())
                loss = loss + cfg.pair_weight * pair
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            n_steps += 1
        val_idx = torch.as_tensor(splits["val"])
        with torch.no_grad():
            model.eval()
            pts, fl, d, y = batches.get(val_idx)
            val = float(lossf(model(pts, fl, d), y))
        history.append({"epoch": epoch + 1, "train_loss": total / len(order), "val_loss": val,
                        "wall_s": time.perf_counter() - t0,
                        **({"pair_loss": pair_total / n_steps} if pair_groups else {})})
        bar.set_postfix(train=f"{total / len(order):.3f}", val=f"{val:.3f}")
        if val < best:
            best = val
            best_state = {k: v.detach().clone() for k, v in model.state_dict().items()}
            save_model(model, cfg, out, contact_revision=contact_revision)
        _save_state(out / TRAIN_STATE, {"epoch": epoch + 1, "model": model.state_dict(), "opt": opt.state_dict(),
                                        "sched": sched.state_dict(), "rng": rng.bit_generator.state,
                                        "history": history, "best": best, "best_state": best_state,
                                        "config": asdict(cfg), "protocol_version": PROTOCOL_VERSION,
                                        "design_space": DesignSpace().describe()})
    if end < cfg.epochs:
        return {"config": asdict(cfg), "stopped_after": end, "history": history}
    model.load_state_dict(best_state)
    wall = time.perf_counter() - t0
    report = {"config": asdict(cfg), "train_rows": int(len(train_idx)), "wall_s": wall, "history": history,
              "metrics": evaluate(model, batches, splits)}
    write_json(out / "report.json", report)
    _curves(out / "curves.png", history)
    return report


def ranking_groups(batches: Batches, rows: np.ndarray, data_dir) -> list[np.ndarray]:
    """The scenarios among ``rows`` (``scenario_groups``) whose rows' labels differ in grasp or shake: those
    the ranking loss learns from. A dataset without them is refused."""
    y = batches.y.cpu().numpy() > 0.5
    groups = [g for g in scenario_groups(batches.scenario, rows) if (y[g].any(0) & ~y[g].all(0)).any()]
    if not groups:
        raise ValueError(f"pair_weight > 0 needs training rows of several designs in one scenario whose labels "
                         f"differ; the GEN dataset {data_dir} has none (datasets of 'wgripper gen dataset' have "
                         "them; rows from trial logs do not)")
    return groups


def ranking_loss(model, batches: Batches, groups: list[np.ndarray], count: int, mirror: bool,
                 rng: np.random.Generator) -> torch.Tensor:
    """``TrainConfig.pair_weight``'s loss on ``count`` random scenarios of ``groups``: the mean softplus of
    minus the logit difference (better minus worse) over every pair of rows of one scenario whose label
    differs (``ranking_pairs``). With ``mirror`` each scenario's rows are mirrored together, at random."""
    chosen = [groups[i] for i in rng.choice(len(groups), min(count, len(groups)), replace=False)]
    sizes = [len(g) for g in chosen]
    pts, fl, d, y = batches.get(torch.as_tensor(np.concatenate(chosen)))
    if mirror:
        flip = np.repeat(rng.random(len(chosen)) < 0.5, sizes)
        pts, fl = mirror_x(pts, fl, torch.as_tensor(flip, device=pts.device))
    z = model(pts, fl, d)
    better, worse, label = (torch.as_tensor(a, device=z.device) for a in ranking_pairs(y.cpu().numpy(), sizes))
    if len(better) == 0:
        return z.sum() * 0.0
    return torch.nn.functional.softplus(z[worse, label] - z[better, label]).mean()


def _save_state(path: Path, state: dict) -> None:
    """torch.save, written atomically (a killed run never leaves half a file)."""
    import io

    buf = io.BytesIO()
    torch.save(state, buf)
    atomic_write_bytes(path, buf.getvalue())


def save_model(model, cfg: TrainConfig, out: Path, protocol_version: int = PROTOCOL_VERSION,
               contact_revision: str | None = None) -> None:
    """model.pt (state dict) and model.json (the TrainConfig, the protocol version and, where its dataset
    records one, the contact revision of the training data, and the design space the model reads designs in)."""
    _save_state(out / "model.pt", model.state_dict())
    extra = {} if contact_revision is None else {"contact_revision": contact_revision}
    write_json(out / "model.json", {**asdict(cfg), "protocol_version": protocol_version, **extra,
                                    "design_space": DesignSpace().describe()})


def model_version(model_dir: str | Path) -> int:
    """The protocol version of a model's training data (1 for models that record none)."""
    file = Path(model_dir) / "model.json"
    if not file.is_file():
        raise FileNotFoundError(f"{model_dir}: no model.json (train one with 'wgripper gen train')")
    return provenance.version_of(json.loads(file.read_text()), str(file))


def load_model(model_dir: str | Path, device: str = "cpu"):
    """(model, config) from a model directory, on ``device``; the weights are loaded with weights_only=True."""
    model_dir = Path(model_dir)
    if not (model_dir / "model.pt").is_file():
        raise FileNotFoundError(f"{model_dir}: no model.pt (train one with 'wgripper gen train')")
    raw = json.loads((model_dir / "model.json").read_text())
    raw.pop("protocol_version", None)
    raw.pop("contact_revision", None)
    if "design_space" in raw:
        DesignSpace.from_description(raw.pop("design_space"), f"{model_dir / 'model.json'}: design_space")
    raw.setdefault("point_pool", False)  # models saved before the option existed
    cfg = TrainConfig(**raw)
    model = build_model(cfg)
    model.load_state_dict(torch.load(model_dir / "model.pt", weights_only=True, map_location="cpu"))
    return model.to(device), cfg


def fit_some(model, params: list, batches: Batches, idx: np.ndarray, steps: int, lr: float, seed: int = 0,
             batch: int = 64, after_step=None) -> list[float]:
    """Adam on ``params`` only (every other parameter frozen) over random batches of rows ``idx``."""
    for p in model.parameters():
        p.requires_grad_(False)
    for p in params:
        p.requires_grad_(True)
    opt = torch.optim.Adam(params, lr=lr)
    lossf = torch.nn.BCEWithLogitsLoss()
    rng = np.random.default_rng(seed)
    losses = []
    model.train()
    try:
        for _ in range(steps):
            sel = torch.as_tensor(rng.choice(idx, min(batch, len(idx)), replace=False))
            pts, fl, d, y = batches.get(sel)
            loss = lossf(model(pts, fl, d), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            if after_step is not None:
                with torch.no_grad():
                    after_step()
            losses.append(float(loss.detach()))
    finally:
        for p in model.parameters():
            p.requires_grad_(True)
    return losses


def adapt_nodes(model, batches: Batches, idx: np.ndarray, steps: int = 100, lr: float = 3e-3, seed: int = 0,
                batch: int = 64) -> list[float]:
    """GEN's meta-learning step: update only the node positions (weights frozen) on a few labelled rows."""
    if not hasattr(model, "node_pos"):
        raise ValueError("only a GEN has node positions to adapt")
    from .gen import REGION

    lo = torch.tensor([r[0] for r in REGION], device=model.node_pos.device)
    hi = torch.tensor([r[1] for r in REGION], device=model.node_pos.device)

    def clamp():  # stay in the domain
        model.node_pos.copy_(torch.max(torch.min(model.node_pos, hi), lo))

    return fit_some(model, [model.node_pos], batches, idx, steps, lr, seed, batch, after_step=clamp)


def _curves(path: Path, history: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3), dpi=110)
    ax.plot([h["epoch"] for h in history], [h["train_loss"] for h in history], label="train")
    ax.plot([h["epoch"] for h in history], [h["val_loss"] for h in history], label="validation")
    ax.set_xlabel("epoch")
    ax.set_ylabel("BCE (grasp + shake)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
