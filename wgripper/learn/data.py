"""Datasets of (gripper, object, trial) -> (grasp, shake) for the Graph Element Network.

A dataset is one ``.npz`` of columns (one row a trial) plus ``meta.json``:
    design [N, n] float32        design vector of the trial's gripper
    design_id [N] int32          index into the dataset's designs
    object_id [N] int32          index into the dataset's objects (meta.json names them)
    object_points [N, M, 3]      object surface points in trial pose, pinch frame [m], float32
    difficulty [N] float32       shake speed d [m/s]
    grasp, shake [N] bool        labels
    split [N] str                'train', 'new_gripper', 'new_object' or 'new_both'
The finger points are not stored: they are recomputed from ``design`` by the differentiable Warp path,
so the model sees the same function of the design that refinement differentiates. Designs are always
vectors of the two-finger space (50 values): a mirrored run's designs are expanded to both fingers.
``meta.json`` records the protocol version and the design space (``wgripper.provenance``).
"""

from __future__ import annotations

import hashlib
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import provenance
from ..config import check_positive_int, get_preset
from ..gripper.design import DesignSpace
from ..objects.datasets import load_dataset
from ..sim.executor import BatchRequest, make_executor
from ..util import atomic_write_bytes, check_device, write_json
from .points import object_cloud, posed_cloud

log = logging.getLogger(__name__)

DATA_FILE = "gen_dataset.npz"
META_FILE = "meta.json"


@dataclass(frozen=True)
class DatasetConfig:
    """How a GEN dataset is generated."""

    families: tuple[str, ...] = ("bottles", "fruits", "mugs")
    """Object datasets whose objects are pooled (100 each: 300 objects by default)."""
    designs: int = 64
    """Number of gripper designs (neutral, perturbations of run designs or of neutral, random)."""
    new_gripper_fraction: float = 0.2
    """Share of designs held out as 'new grippers'."""
    new_gripper_distance: float = 1.0
    """No 'new gripper' design lies within this distance (L2, normalised design units) of a design trained
    on (``design_split``): held-out designs nearer than that are kept out of every split ('near_gripper').
    0 restores the split of datasets made before 2026-12-15 (designs held out at random, logged rows
    hashed), which put near-twins of training designs among the new grippers."""
    new_gripper_region: float = 3.0
    """Designs are held out in whole clusters of at most this diameter (complete linkage, the same
    distance), so the new grippers are a region of design space, not scattered points between known ones."""
    difficulties: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5)
    """Shake speeds; each (design, object) pair gets one, rotating over objects and designs."""
    object_points: int = 128
    """Object points per trial."""
    objects_per_family: int = 100
    """Objects taken from each family (the first ones; split i % 5 == 4 as in the datasets)."""
    seed: int = 0
    preset: str = "design"
    overrides: tuple[tuple[str, float], ...] = ()
    """Physics changes against the preset, e.g. (("grip_force", 6.0),): a shifted "reality"."""
    design_list: tuple[int, ...] = ()
    """If set, simulate only these indices of the design pool (e.g. known grippers for adaptation)."""
    logs_per_run: int = 0
    """Rows taken (at random) from each run's trial logs (``RUN/trials/gen_*.npz``) besides the simulated
    pool: CMA-ES populations, already simulated. They are training objects of the run's dataset, so they
    join 'train' (or 'new_gripper' for the held-out share of their designs)."""
    workers: int = 2
    """Worker processes for the simulation (one core each)."""
    device: str = "cpu"
    """Warp device the trials run on: 'cpu', 'cuda' or 'cuda:N'."""

    def __post_init__(self) -> None:
        if not self.families or not all(isinstance(f, str) and f for f in self.families):
            raise ValueError(f"families must name at least one object dataset, got {self.families!r}")
        if not isinstance(self.designs, int) or self.designs < 2:
            raise ValueError(f"designs must be an integer >= 2 (neutral plus at least one held-out design), "
                             f"got {self.designs!r}")
        for name in ("object_points", "objects_per_family", "workers"):
            check_positive_int(name, getattr(self, name))
        if not isinstance(self.logs_per_run, int) or self.logs_per_run < 0:
            raise ValueError(f"logs_per_run must be a non-negative integer, got {self.logs_per_run!r}")
        f = self.new_gripper_fraction
        if not (isinstance(f, (int, float)) and 0.0 < f < 1.0):
            raise ValueError(f"new_gripper_fraction must be in (0, 1), got {f!r}")
        check_split_distances(self.new_gripper_distance, self.new_gripper_region)
        if not self.difficulties:
            raise ValueError("difficulties must hold at least one shake speed [m/s]")
        for d in self.difficulties:
            if not (isinstance(d, (int, float)) and 0.0 <= d <= 10.0):
                raise ValueError(f"difficulties must lie in [0, 10] m/s, got {d!r}")
        for i in self.design_list:
            if not isinstance(i, int) or not 0 <= i < self.designs:
                raise ValueError(f"design_list entries must be design indices in [0, {self.designs}), got {i!r}")
        get_preset(self.preset, **dict(self.overrides))  # an unknown preset or physics field fails here
        check_device("device", self.device)


def check_split_distances(distance: float, region: float) -> None:
    """The two distances of ``design_split``: distance >= 0 (0: the old random split), region > 0."""
    if not (isinstance(distance, (int, float)) and np.isfinite(distance) and distance >= 0.0):
        raise ValueError(f"new_gripper_distance must be a distance >= 0 in design units, got {distance!r}")
    if not (isinstance(region, (int, float)) and np.isfinite(region) and region > 0.0):
        raise ValueError(f"new_gripper_region must be a distance > 0 in design units, got {region!r}")


SPLIT_NAMES = {(False, True): "train", (True, True): "new_gripper", (False, False): "new_object",
               (True, False): "new_both"}
"""Split of a row by (its design held out, its object a training object)."""


def design_split(designs: np.ndarray, fraction: float, distance: float, region: float, seed: int,
                 known: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """Leak-free 'new gripper' rows: (held [N] bool, near [N] bool, a description), for rows with designs
    [N, n] (normalised).

    The distinct designs are clustered by complete linkage into clusters of diameter at most ``region``
    (L2); whole clusters, in a seeded random order, are held out until they hold ``fraction`` of the
    distinct designs. Clusters with a design of a ``known`` row (e.g. neutral's) are never held out. A
    held-out design within ``distance`` of any design left in training is 'near': its rows are neither
    trained on nor tested. So every new-gripper design lies at least ``distance`` from every training
    design (the description reports the least such distance, and how many designs were near)."""
    from scipy.cluster.hierarchy import fcluster, linkage
    from scipy.spatial import cKDTree

    designs = np.asarray(designs, dtype=np.float64)
    check_split_distances(distance, region)
    # Logs hold float32 designs: rows equal to 6 decimals are one design.
    unique, inverse = np.unique(designs.round(6), axis=0, return_inverse=True)
    inverse = inverse.ravel()
    if len(unique) < 2:
        raise ValueError("design_split needs at least two distinct designs")
    labels = fcluster(linkage(unique, method="complete"), t=region, criterion="distance")
    keep = set(labels[inverse[known]]) if known is not None and known.any() else set()
    held_design = np.zeros(len(unique), dtype=bool)
    for c in np.random.default_rng(seed).permutation(np.unique(labels)):
        if held_design.sum() >= fraction * len(unique):
            break
        if c not in keep:
            held_design |= labels == c
    near_design = np.zeros(len(unique), dtype=bool)
    least = None
    if held_design.any() and (~held_design).any():
        gap, _ = cKDTree(unique[~held_design]).query(unique[held_design])
        near_design[np.nonzero(held_design)[0][gap < distance]] = True
        far = gap[gap >= distance]
        least = float(far.min()) if len(far) else None
    info = {"rule": "whole design clusters held out; no new-gripper design within `distance` of a training design",
            "distance": float(distance), "region": float(region), "metric": "L2, normalised design units",
            "fraction": float(fraction), "seed": int(seed), "designs": int(len(unique)),
            "clusters": int(len(np.unique(labels))), "held_out_designs": int(held_design.sum()),
            "near_designs": int(near_design.sum()), "least_distance_to_training": least}
    return held_design[inverse], near_design[inverse], info


def assign_splits(held: np.ndarray, near: np.ndarray, object_known: np.ndarray) -> np.ndarray:
    """Row splits from ``design_split``'s flags and whether each row's object is a training object."""
    out = np.array([SPLIT_NAMES[(bool(h), bool(k))] for h, k in zip(held, object_known)], dtype=object)
    out[near] = "near_gripper"
    return out.astype(str)


def leak_free_split(arrays: dict, fraction: float, distance: float, region: float, seed: int
                    ) -> tuple[np.ndarray, set[int], dict]:
    """A dataset's columns split by ``design_split``, neutral (pool design 0) always known: (the new split
    column, the pool designs held out, the rule's description). A row's object stays a training object
    where its split was 'train' or 'new_gripper'."""
    object_known = np.isin(arrays["split"], ["train", "new_gripper"])
    held, near, info = design_split(arrays["design"], fraction, distance, region, seed,
                                    known=arrays["design_id"] == 0)
    new_designs = {int(d) for d in np.unique(arrays["design_id"][held]) if d >= 0}
    return assign_splits(held, near, object_known), new_designs, info


def resplit_dataset(data: str | Path, out: str | Path, *, fraction: float = 0.2, distance: float = 1.0,
                    region: float = 3.0, seed: int = 0) -> dict:
    """A dataset's rows again, in ``out``, with the leak-free split of ``design_split`` (labels, designs and
    clouds unchanged, so nothing is simulated); meta.json records the rule and where the rows came from.
    Objects keep their split: a row's object is a training object where its old split was 'train' or
    'new_gripper'."""
    src = Path(data)
    meta = read_meta(src)
    cols = load_columns(src)
    provenance.require_current(dataset_version(src), f"GEN dataset {src}", "resplit a dataset of this version")
    if not (isinstance(fraction, (int, float)) and 0.0 < fraction < 1.0):
        raise ValueError(f"fraction must be in (0, 1), got {fraction!r}")
    split, held_pool, info = leak_free_split(cols, fraction, distance, region, seed)
    cols = {**cols, "split": split}
    out = Path(out)
    write_columns(out / DATA_FILE, cols)
    new_meta = {**meta, "new_designs": sorted(held_pool), "split_rule": info, "resplit_from": str(src),
                "label_rates": _label_rates(cols)}
    new_meta["config"] = {**meta["config"], "new_gripper_fraction": float(fraction),
                          "new_gripper_distance": float(distance), "new_gripper_region": float(region)}
    write_json(out / META_FILE, new_meta)
    return new_meta


def _label_rates(arrays: dict) -> dict:
    return {s: {"grasp": float(arrays["grasp"][arrays["split"] == s].mean()),
                "shake": float(arrays["shake"][arrays["split"] == s].mean()),
                "rows": int((arrays["split"] == s).sum())}
            for s in ("train", "new_gripper", "new_object", "new_both", "near_gripper") if (arrays["split"] == s).any()}


def _design_pool(cfg: DatasetConfig, space: DesignSpace, run_designs: list[np.ndarray]) -> np.ndarray:
    """Neutral, then run designs and their perturbations, then perturbations of neutral at several scales
    and a few uniform random designs, to span from good to hopeless grippers."""
    rng = np.random.default_rng(cfg.seed)
    pool = [space.neutral]
    for u in run_designs:
        pool.append(u)
        pool.append(np.clip(u + rng.normal(0, 0.08, space.size), 0, 1))
    scales = (0.05, 0.1, 0.2, 0.3)
    while len(pool) < cfg.designs:
        k = len(pool)
        if k % 6 == 5:
            pool.append(rng.uniform(0, 1, space.size))
        else:
            base = run_designs[k % len(run_designs)] if run_designs and k % 2 else space.neutral
            pool.append(np.clip(base + rng.normal(0, scales[k % len(scales)], space.size), 0, 1))
    return np.stack(pool[: cfg.designs])


def generate_dataset(cfg: DatasetConfig, out: str | Path, runs: list[str | Path] = (), progress=None) -> dict:
    """Simulate every design on every object once (d rotating), write the dataset; returns meta."""
    from ..gripper.io import load_design

    out = Path(out)
    space = DesignSpace()
    for r in runs:
        provenance.require_current(provenance.run_version(r), f"the design run {r}",
                                   "a dataset mixes no versions: leave that run out, or make the dataset "
                                   "with the wgripper release of that version")
    run_designs = []
    for r in runs:
        u, run_space = load_design(r)
        if run_space.warped:
            raise ValueError(f"design run {r} searched the warped design space ({run_space.describe()['kind']}); a GEN "
                             f"dataset holds designs of the relief space ({space.describe()['kind']}, 50 values): "
                             "leave that run out")
        run_designs.append(run_space.expand(u))
    designs = _design_pool(cfg, space, run_designs)
    objects, obj_split, obj_family = [], [], []
    for fam in cfg.families:
        ds = load_dataset(fam, count=cfg.objects_per_family)
        objects += ds.objects
        obj_split += list(ds.split)
        obj_family += [fam] * len(ds)
    rng = np.random.default_rng(cfg.seed + 1)
    n_new = max(1, int(round(cfg.new_gripper_fraction * len(designs))))
    new_designs = set(int(i) for i in rng.choice(np.arange(1, len(designs)), n_new, replace=False))  # neutral stays known
    preset = get_preset(cfg.preset, **dict(cfg.overrides))
    L = len(cfg.difficulties)
    cols: dict[str, list] = {k: [] for k in ("design", "design_id", "object_id", "object_points", "difficulty",
                                             "grasp", "shake", "split")}
    chosen = list(cfg.design_list) if cfg.design_list else list(range(len(designs)))
    chunks = [chosen[c::L] for c in range(L)]
    total = len(chosen) * len(objects)
    done = 0
    with make_executor(objects, preset, cfg.workers, device=cfg.device) as ex:
        for c, design_ids in enumerate(chunks):
            for level, d in enumerate(cfg.difficulties):
                obj_ids = [o for o in range(len(objects)) if (o + c + level) % L == 0]
                if not design_ids or not obj_ids:
                    continue
                seed = int.from_bytes(hashlib.sha256(f"gen/{cfg.seed}/{c}/{level}".encode()).digest()[:4], "little")
                res = ex.evaluate(BatchRequest(designs[design_ids], tuple(obj_ids), 1, float(d), seed))
                for j, dsg in enumerate(design_ids):
                    for k, o in enumerate(obj_ids):
                        cols["design"].append(designs[dsg].astype(np.float32))
                        cols["design_id"].append(dsg)
                        cols["object_id"].append(o)
                        cols["object_points"].append(object_cloud(objects[o], res.scenario, k, 0, cfg.object_points, seed=o))
                        cols["difficulty"].append(d)
                        cols["grasp"].append(bool(res.grasp[j, k, 0]))
                        cols["shake"].append(bool(res.shake[j, k, 0]))
                        known_g = dsg not in new_designs
                        known_o = obj_split[o] == "train"
                        cols["split"].append({(True, True): "train", (False, True): "new_gripper",
                                              (True, False): "new_object", (False, False): "new_both"}[(known_g, known_o)])
                done += len(design_ids) * len(obj_ids)
                if progress is not None:
                    progress(done, total)
    n_logged = 0
    if cfg.logs_per_run > 0 and runs:
        logged = trial_log_rows(runs, cfg.logs_per_run, cfg.object_points, cfg.seed, cfg.new_gripper_fraction,
                                exclude=[o.name for o, sp in zip(objects, obj_split) if sp == "test"])
        for k in cols:
            cols[k] += list(logged[k])
        n_logged = len(logged["grasp"])
    arrays = {k: np.asarray(v) for k, v in cols.items()}
    arrays["difficulty"] = arrays["difficulty"].astype(np.float32)
    split_rule = None
    if cfg.new_gripper_distance > 0:
        # The leak-free split replaces the random one: whole design clusters held out, near-twins of
        # training designs kept out of every split.
        arrays["split"], new_designs, split_rule = leak_free_split(
            arrays, cfg.new_gripper_fraction, cfg.new_gripper_distance, cfg.new_gripper_region, cfg.seed + 1)
    write_columns(out / DATA_FILE, arrays)
    meta = {
        **provenance.record(space),
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in cfg.__dict__.items()},
        "physics": dict(cfg.overrides),
        "objects": [o.name for o in objects], "object_family": obj_family, "object_split": obj_split,
        "designs": designs.tolist(), "new_designs": sorted(new_designs), "runs": [str(r) for r in runs],
        "rows": int(len(arrays["grasp"])), "logged_rows": n_logged, "split_rule": split_rule,
        "label_rates": _label_rates(arrays),
    }
    write_json(out / META_FILE, meta)
    return meta


def resolve_objects(names, cache: dict | None = None) -> list:
    """Prepared objects for names like 'boxes/017' (built-in dataset/index) or paths to mesh files."""
    from ..objects.datasets import BUILTIN
    from ..objects.mesh import load_mesh, prepare

    cache = {} if cache is None else cache
    out = []
    for name in names:
        name = str(name)
        if name not in cache:
            family, _, index = name.partition("/")
            if family in BUILTIN and index.isdigit():
                ds = load_dataset(family, count=int(index) + 1)
                cache[name] = ds.objects[int(index)]
            elif Path(name).is_file():
                cache[name] = prepare(load_mesh(name), name, 0, normalise=False)  # real objects: metres, as measured
            else:
                raise ValueError(f"object {name!r}: expected a built-in object like 'boxes/017' "
                                 f"(datasets {list(BUILTIN)}) or a path to a mesh file")
        out.append(cache[name])
    return out


def read_trial_logs(run) -> list[dict]:
    """A design run's trial logs (``RUN/trials/gen_*.npz``, docs/gen.md), one dict of columns per generation, read
    without pickle."""
    files = sorted((Path(run) / "trials").glob("gen_*.npz"))
    if not files:
        raise FileNotFoundError(f"run {run}: no trial logs under {Path(run) / 'trials'}")
    logs = []
    for f in files:
        with np.load(f, allow_pickle=False) as z:
            logs.append({k: z[k] for k in z.files})
    return logs


def trial_log_rows(runs, per_run: int, points: int, seed: int, new_fraction: float, exclude=()) -> dict:
    """Dataset rows from design runs' trial logs: ``per_run`` random rows of each run (pinch-frame clouds
    from each row's pose). Designs are hashed into 'train' or, for a ``new_fraction`` share, 'new_gripper'."""
    rng = np.random.default_rng(seed + 7)
    cols: dict[str, list] = {k: [] for k in ("design", "design_id", "object_id", "object_points", "difficulty",
                                             "grasp", "shake", "split")}
    cache: dict = {}
    exclude = set(exclude)
    from ..gripper.io import load_design

    for r in runs:
        run_space = load_design(r)[1]  # the logs hold the run's own design vectors
        logs = read_trial_logs(r)
        log_cols = {k: np.concatenate([lg[k] for lg in logs]) for k in logs[0]}
        keep = np.nonzero(~np.isin(log_cols["object_name"], list(exclude)))[0]
        take = rng.choice(keep, min(per_run, len(keep)), replace=False)
        objs = resolve_objects(log_cols["object_name"][take], cache)
        for i, obj in zip(take, objs):
            u = run_space.expand(log_cols["design"][i]).astype(np.float32)
            h = int.from_bytes(hashlib.sha256(u.tobytes()).digest()[:4], "little") / 2**32
            cols["design"].append(u)
            cols["design_id"].append(-1)
            cols["object_id"].append(-1)
            cols["object_points"].append(posed_cloud(obj, log_cols["position"][i], log_cols["quat"][i],
                                                     log_cols["grasp_z"][i], points, seed=int(i)))
            cols["difficulty"].append(float(log_cols["difficulty"][i]))
            cols["grasp"].append(bool(log_cols["grasp"][i]))
            cols["shake"].append(bool(log_cols["shake"][i]))
            cols["split"].append("new_gripper" if h < new_fraction else "train")
    return cols


LOGGED_COLUMNS = ("design", "design_id", "object_id", "object_points", "difficulty", "grasp", "shake", "split",
                  "scenario_id")
"""The columns of ``logged_scenario_rows``: a dataset's, plus each row's ``scenario_id``."""


def logged_scenario_rows(runs, count: int, points: int, seed: int, exclude=()) -> dict:
    """Dataset rows of ``count`` whole scenarios from each design run's trial logs: a scenario is one
    generation's object, pose and shake speed, and its rows are every design the generation simulated there (a
    CMA-ES population, its mean and the incumbent), with one pinch-frame cloud. Each row's ``scenario_id``
    (0, 1, ... over all runs) names its scenario, so that ``train.scenario_keys`` pairs its designs for the
    ranking loss and ``paired_auc``: a population's candidates lie much closer together than a pool's designs
    (docs/gen.md, "What the GEN resolves"). Objects named in ``exclude`` are left out."""
    from ..gripper.io import load_design

    rng = np.random.default_rng(seed + 11)
    cols: dict[str, list] = {k: [] for k in LOGGED_COLUMNS}
    cache: dict = {}
    exclude = set(exclude)
    scenario = 0
    for r in runs:
        provenance.require_current(provenance.run_version(r), f"the design run {r}",
                                   "a dataset mixes no versions: leave that run out")
        run_space = load_design(r)[1]
        if run_space.warped:
            raise ValueError(f"design run {r} searched the warped design space; a GEN dataset holds designs of the "
                             "relief space: leave that run out")
        logs = read_trial_logs(r)
        found = sorted({(g, str(n), int(t), float(d)) for g, lg in enumerate(logs)
                        for n, t, d in zip(lg["object_name"], lg["trial"], lg["difficulty"]) if str(n) not in exclude})
        if not found:
            raise ValueError(f"run {r}: its trial logs hold no scenario of an object that may be used")
        for k in sorted(rng.choice(len(found), min(count, len(found)), replace=False)):
            g, name, t, d = found[k]
            lg = logs[g]
            rows = np.nonzero((lg["object_name"] == name) & (lg["trial"] == t) & (lg["difficulty"] == d))[0]
            i = rows[0]
            obj = resolve_objects([name], cache)[0]
            cloud = posed_cloud(obj, lg["position"][i], lg["quat"][i], lg["grasp_z"][i], points, seed=scenario)
            for i in rows:
                cols["design"].append(run_space.expand(lg["design"][i]).astype(np.float32))
                cols["design_id"].append(-1)
                cols["object_id"].append(-1)
                cols["object_points"].append(cloud)
                cols["difficulty"].append(float(d))
                cols["grasp"].append(bool(lg["grasp"][i]))
                cols["shake"].append(bool(lg["shake"][i]))
                cols["split"].append("train")  # training objects of the run; the dataset's split rule assigns designs
                cols["scenario_id"].append(scenario)
            scenario += 1
    return cols


def add_log_scenarios(data: str | Path, out: str | Path, runs, count: int, seed: int = 0) -> dict:
    """A dataset's rows plus ``count`` whole scenarios of each run's trial logs (``logged_scenario_rows``), written
    to ``out`` (nothing is simulated). The dataset's rows keep their splits; the logged rows are training rows of
    training objects, as far from the held-out designs as the split rule keeps training designs. The runs must be of
    this protocol version and contact revision."""
    if not runs:
        raise ValueError("add_log_scenarios needs at least one design run with trial logs")
    check_positive_int("count", count)
    src = Path(data)
    meta = read_meta(src)
    cols = load_columns(src)
    provenance.require_current(dataset_version(src), f"GEN dataset {src}", "add logs to a dataset of this version")
    unknown = set(cols) - set(LOGGED_COLUMNS)
    if unknown:
        raise ValueError(f"GEN dataset {src} has column(s) {sorted(unknown)} that logged rows cannot fill")
    revision = meta.get("contact_revision")
    for r in runs:
        run_revision = provenance.run_contact_revision(r)
        if run_revision != revision:
            raise ValueError(f"design run {r} was simulated under contact revision {run_revision}, the dataset {src} "
                             f"under {revision}: a dataset mixes no contact revisions")
    test_objects = [n for n, sp in zip(meta.get("objects", []), meta.get("object_split", [])) if sp == "test"]
    logged = logged_scenario_rows(runs, count, int(np.asarray(cols["object_points"]).shape[1]), seed,
                                  exclude=test_objects)
    n = len(cols["grasp"])
    old = {**cols, "scenario_id": np.asarray(cols.get("scenario_id", np.full(n, -1)), dtype=np.int64)}
    offset = int(old["scenario_id"].max()) + 1  # after the dataset's own logged scenarios (-1: none)
    logged["scenario_id"] = [offset + k for k in logged["scenario_id"]]
    arrays = {k: np.concatenate([np.asarray(old[k]), np.asarray(v).astype(np.asarray(old[k]).dtype)])
              for k, v in logged.items()}
    # The dataset's rows keep their splits, so a model trained on the new dataset is judged on the very rows
    # a model of the old one was. A logged row trains, unless its design lies within the split's distance of a
    # held-out design: then it is 'near_gripper' (neither trained on nor tested), and every new-gripper
    # design stays that far from every training design.
    rule = meta.get("split_rule")
    arrays["split"] = arrays["split"].astype("<U16")  # room for 'near_gripper'
    logged_rows = np.arange(n, len(arrays["grasp"]))
    if rule and rule.get("distance", 0) > 0:
        from scipy.spatial import cKDTree

        held = np.isin(arrays["split"][:n], ["new_gripper", "new_both"])
        if held.any():
            gap, _ = cKDTree(np.asarray(cols["design"], dtype=np.float64)[held]).query(
                arrays["design"][logged_rows].astype(np.float64))
            arrays["split"][logged_rows[gap < rule["distance"]]] = "near_gripper"
    out = Path(out)
    write_columns(out / DATA_FILE, arrays)
    new_meta = {**meta, "rows": int(len(arrays["grasp"])),
                "logged_scenarios": {"from": str(src), "runs": [str(r) for r in runs], "per_run": int(count),
                                     "seed": int(seed), "scenarios": int(len(set(logged["scenario_id"]))),
                                     "rows": int(len(logged["grasp"])),
                                     "near_gripper_rows": int((arrays["split"][logged_rows] == "near_gripper").sum()),
                                     "split": "the dataset's rows keep theirs; a logged row trains unless its design "
                                              "lies within the split rule's distance of a held-out design "
                                              "(near_gripper)"},
                "label_rates": _label_rates(arrays)}
    write_json(out / META_FILE, new_meta)
    return new_meta


def write_columns(path: Path, arrays: dict) -> None:
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load_columns(path: str | Path) -> dict[str, np.ndarray]:
    """A dataset's columns; the file is read without pickle."""
    path = Path(path)
    if path.is_dir():
        path = path / DATA_FILE
    if not path.is_file():
        raise FileNotFoundError(f"GEN dataset {path} does not exist (make one with 'wgripper gen dataset')")
    with np.load(path, allow_pickle=False) as f:
        data = {k: f[k] for k in f.files}
    missing = {"design", "object_points", "difficulty", "grasp", "shake", "split"} - set(data)
    if missing:
        raise ValueError(f"GEN dataset {path} lacks column(s) {sorted(missing)}")
    return data


def read_meta(path: str | Path) -> dict:
    """A dataset's meta.json (``path`` is the dataset folder or its .npz file)."""
    path = Path(path)
    file = path / META_FILE if path.is_dir() else path.parent / META_FILE
    if not file.is_file():
        raise FileNotFoundError(f"GEN dataset {path}: no {META_FILE} (make datasets with 'wgripper gen dataset')")
    return json.loads(file.read_text())


def dataset_contact_revision(path: str | Path) -> str | None:
    """The contact revision a dataset was simulated under (``config.CONTACT_REVISION`` when it was made), None
    if its meta.json records none (datasets made before session 17) or is missing."""
    try:
        value = read_meta(path).get("contact_revision")
    except FileNotFoundError:
        return None
    return None if value is None else str(value)


def dataset_version(path: str | Path) -> int:
    """The protocol version a dataset was simulated under (1 if its meta.json records none or is missing).
    A path that is neither a folder nor a file is an error, not a v1 dataset."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"GEN dataset {path}: no such folder (make datasets with 'wgripper gen dataset')")
    file = path / META_FILE if path.is_dir() else path.parent / META_FILE
    if not file.is_file():
        return provenance.UNRECORDED_VERSION
    return provenance.version_of(json.loads(file.read_text()), str(file))
