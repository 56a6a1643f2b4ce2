"""A design run: CMA-ES over the finger design vector, with the curriculum, checkpoints and evaluation.

Per generation: ask CMA-ES for a population, evaluate population + the distribution mean + the
incumbent in one batch on the same objects, poses and shakes (common random numbers; fresh ones every
generation), tell CMA-ES the negated success, update the curriculum, append a line to
``generations.jsonl`` and write a checkpoint.

Noise: the incumbent is re-evaluated every generation and its challenger is CMA-ES's mean, compared on
the very same trials. The best member of a population is deliberately not the challenger: the maximum
of a dozen noisy scores is biased upward, and crowning it crowns luck. While the curriculum holds d below
D, the two meet on those objects and poses shaken at D, in a second batch: the population learns at d,
the incumbent is the design for D. At the end the incumbent and the final mean meet once more on a
validation batch of every training object at d = D.

Run directory:
    config.toml          the exact configuration, with the protocol version and design space it ran under
    generations.jsonl    one JSON line a generation
    checkpoint.pkl       our own state (CMA-ES, RNG, curriculum, incumbent); pickle of our own objects only
    trials/gen_NNNN.npz  every simulated trial of a generation, by column (design, object, pose, d, labels)
    best_design.json     the incumbent design vector
    fingers/             its left and right fingers as STL (mm), checks.json, fingers.png and solids.png
    fitness.png, curriculum.png
    summary.json         final held-out evaluation of neutral and designed fingers (and the paired gain),
                         what the held-out trials are ("held_out"), the same trials at other friction and
                         grip force ("robustness", ``robustness.py``), the protocol version and design space
    heldout_tN.json      optional re-evaluation with N trials per object (``reevaluate``)
"""

from __future__ import annotations

import copy
import hashlib
import json
import logging
import math
import pickle
import time
from dataclasses import dataclass, field, fields
from dataclasses import replace as dataclass_replace
from functools import partial
from pathlib import Path
from typing import Callable

import numpy as np

from .. import provenance
from ..config import (
    PRESETS, Preset, check_positive_int, dataclass_from_dict, dataclass_to_dict, get_preset, read_toml, to_toml,
)
from ..gripper.design import DesignSpace
from ..gripper.io import BEST_DESIGN, save_design
from ..gripper.presets import check_objects_fit, get_gripper, gripper_overrides
from ..objects.parts import NORMALISED, check_part_options, held_out_kind, load_objects, mass_bounds
from ..sim.executor import BatchRequest, evaluate_with_progress, make_executor
from ..stats import paired_gain, success_table
from ..util import atomic_write_bytes, atomic_write_text, check_device, write_json
from .curriculum import BEFORE_2026_12_24, CurriculumConfig, CurriculumState, update

log = logging.getLogger(__name__)

CHECKPOINT = "checkpoint.pkl"
CONFIG = "config.toml"
METHODS = ("cma", "gen", "es-gen")
"""How a run searches: CMA-ES (with the curriculum unless it is off), the learned model alone
(``surrogate.py``), or CMA-ES whose candidates the model screens."""
EXECUTION_FIELDS = ("workers", "executor", "ray_address")
"""Config fields that say how a run executes, not what it computes: a resumed run may change them."""
GENERATIONS = "generations.jsonl"
SUMMARY = "summary.json"


@dataclass(frozen=True)
class SearchConfig:
    """CMA-ES settings and the per-generation evaluation budget."""

    generations: int = 80
    """Number of generations."""
    popsize: int = 16
    """CMA-ES population size."""
    sigma0: float = 0.12
    """Initial CMA-ES step size in the normalised design space."""
    objects_per_generation: int = 16
    """Training objects drawn (without replacement) each generation."""
    trials_per_object: int = 2
    """Trials per object per design each generation."""
    mirrored: bool = False
    """Both fingers share one field."""
    warped: bool = False
    """Search the warped space: the relief plus a warp of the whole finger solid (``DesignSpace(warped=True)``)."""

    def __post_init__(self) -> None:
        for name in ("generations", "popsize", "objects_per_generation", "trials_per_object"):
            check_positive_int(f"search.{name}", getattr(self, name))
        if self.popsize < 4:
            raise ValueError(f"search.popsize must be >= 4 for CMA-ES, got {self.popsize}")
        if not 0 < self.sigma0 <= 0.5:
            raise ValueError(f"search.sigma0 must be in (0, 0.5], got {self.sigma0!r}")


BUDGETS: dict[str, SearchConfig] = {
    "tiny": SearchConfig(generations=3, popsize=4, objects_per_generation=2, trials_per_object=1),
    "small": SearchConfig(generations=20, popsize=10, objects_per_generation=10, trials_per_object=2),
    "default": SearchConfig(generations=80, popsize=16, objects_per_generation=16, trials_per_object=2),
    "large": SearchConfig(generations=200, popsize=24, objects_per_generation=24, trials_per_object=2),
}


@dataclass(frozen=True)
class EvalConfig:
    """The final held-out evaluation."""

    trials_per_object: int = 8
    """Trials per test object. The project reports held-out success on at least 8 trials per test object:
    fewer give intervals too wide to tell designs apart."""
    seed_offset: int = 7919
    """Added to the run seed for the held-out trials (new poses, new seeds)."""
    robustness: bool = True
    """Also judge both fingers on the same held-out trials at mu 0.3 and 0.8 and at 0.7 x and 1.3 x the grip
    force (``wgripper.search.robustness``; summary.json "robustness")."""

    def __post_init__(self) -> None:
        check_positive_int("eval.trials_per_object", self.trials_per_object)
        if not isinstance(self.robustness, bool):
            raise ValueError(f"eval.robustness must be true or false, got {self.robustness!r}")


@dataclass(frozen=True)
class SurrogateConfig:
    """How ``--method gen`` and ``--method es-gen`` use the model (``surrogate.py``; config.toml table
    ``surrogate``). Here, not there, so that a run's config imports no torch."""

    model: str = ""
    """Model folder, or a folder of model folders (an ensemble); empty: the shipped ensemble."""
    penalty: float = 1.0
    """Score = mean prediction - penalty x the ensemble's spread (standard deviation over members)."""
    objects: int = 16
    """Training objects whose clouds the model scores designs on (drawn with the run seed)."""
    poses: int = 2
    """Poses (clouds) per such object."""
    starts: int = 16
    """gen: designs climbing the prediction at once (neutral and perturbations of it)."""
    steps: int = 40
    """gen: gradient steps (Adam)."""
    lr: float = 0.02
    """gen: Adam step size in the normalised design space."""
    start_sigma: float = 0.15
    """gen: spread of the starts around neutral."""
    radius: float = 0.25
    """gen: trust region, the largest change of any design value from its start."""
    check: int = 4
    """gen: best predictions checked in the simulator (besides neutral)."""
    check_trials: int = 1800
    """gen: simulated trials of the checks, at most, all rounds together."""
    rounds: int = 2
    """gen: propose-and-check rounds; after each but the last the model is fitted to the check's trials
    (``adapt_steps``, ``adapt_lr``) before it proposes again."""
    keep: int = 6
    """es-gen: population members simulated each generation (the model's best)."""
    adapt_every: int = 10
    """es-gen: generations between fits of the model to the run's own trials (0: never)."""
    adapt_steps: int = 20
    """Adam steps per fit of the model to simulated trials (gen: between rounds; es-gen: every adapt_every)."""
    adapt_lr: float = 1e-3
    """Learning rate of those fits."""

    def __post_init__(self) -> None:
        for name in ("objects", "poses", "starts", "steps", "check", "check_trials", "rounds", "keep", "adapt_steps"):
            check_positive_int(f"surrogate.{name}", getattr(self, name))
        if not isinstance(self.adapt_every, int) or self.adapt_every < 0:
            raise ValueError(f"surrogate.adapt_every must be an integer >= 0, got {self.adapt_every!r}")
        for name in ("penalty", "lr", "start_sigma", "radius", "adapt_lr"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"surrogate.{name} must be a finite number >= 0, got {v!r}")
        if not 0 < self.radius <= 1:
            raise ValueError(f"surrogate.radius must be in (0, 1], got {self.radius!r}")
        if not isinstance(self.model, str):
            raise ValueError(f"surrogate.model must be a folder path (or empty for the shipped model), got {self.model!r}")


@dataclass(frozen=True)
class DesignRunConfig:
    """Everything a design run depends on; saved as config.toml in the run directory."""

    dataset: str = "adversarial"
    """Built-in dataset name or a folder of meshes. The default is the one set where design matters in
    both engines under PROTOCOL v3 (contact v3.1): flat fingers score 0.68-0.70 on its held-out objects in
    MuJoCo, and default-budget ES fingers gain +0.05 to +0.08 there, 3 seeds (docs/history.md, "Contact v3.1").
    Flat fingers keep 93-99% of the boxes, the earlier default, through the shake, and MuJoCo does not
    show what designs gain on them in wgripper; fruits, the first default, score 0.99."""
    units: str = NORMALISED
    """How a folder's meshes are scaled: 'normalised' (docs/protocol.md, "Objects": each mesh rescaled to
    fit the gripper, as for the built-in families), or 'mm' / 'm' (true scale: the mesh coordinates are in
    those units, nothing is rescaled, and a part that cannot fit the open gripper is refused)."""
    mass: float | None = None
    """Mass of every part [kg], unclamped; None: from ``density``."""
    density: float | None = None
    """Density of the parts [kg/m^3]; None: the protocol's 500. Normalised objects' density masses are
    clamped to [0.05, 0.5] kg as the protocol asks; true-scale parts' are not."""
    mu: float | None = None
    """Friction coefficient of object-finger and object-floor contact; None: the preset's (0.5 for 'design')."""
    dataset_count: int = 0
    """Use only the first N objects of the dataset (0 = all)."""
    seed: int = 0
    """Seed of CMA-ES and of the trial randomness."""
    preset: str = "design"
    """Protocol preset."""
    placement: str = "extent"
    """Where the object's offset is measured from: 'extent' (PROTOCOL v2) or 'com' (v1) (``TrialConfig.placement``)."""
    shake_turn_limit: float = 180.0
    """The shake test's bound on the object's turn in the hand [deg] (``TrialConfig.shake_turn_limit``); 180
    sets none, as PROTOCOL v3 does."""
    gripper: str = "generic"
    """The gripper the fingers are for (``wgripper.gripper.presets.GRIPPERS``): its grip force and opening set
    the trials, and its mount the exported fingers. 'generic' is the protocol's own and changes nothing."""
    workers: int = 2
    """Workers for evaluation (one core each): processes, or Ray actors with executor = 'ray'."""
    executor: str = "auto"
    """'auto' (in-process for 1 worker, else processes), 'inprocess', 'process' or 'ray'."""
    ray_address: str = ""
    """Ray cluster to join ('auto' = the one this node belongs to); empty starts a local one."""
    device: str = "cpu"
    """Warp device the trials run on: 'cpu', 'cuda' or 'cuda:N'."""
    method: str = "cma"
    """'cma' (CMA-ES; 'es' or 'cl' by the curriculum), 'gen' (the learned model proposes, the simulator
    checks a few: ``surrogate.py``) or 'es-gen' (CMA-ES whose candidates the model screens; plain ES at D)."""
    search: SearchConfig = field(default_factory=lambda: BUDGETS["default"])
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    evaluation: EvalConfig = field(default_factory=EvalConfig)
    surrogate: SurrogateConfig = field(default_factory=SurrogateConfig)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.method in ("gen", "es-gen") and self.search.warped:
            raise ValueError(f"method {self.method!r} designs in the relief space, whose designs the learned model "
                             "reads: leave search.warped (--warped) off, or use method 'cma'")
        if self.method == "es-gen" and self.curriculum.enabled:
            raise ValueError("method 'es-gen' is plain ES at d = D: set curriculum.enabled = false "
                             "(the CLI's --method es-gen does)")
        if self.preset not in ("design", "bench"):
            raise ValueError(f"preset must be 'design' or 'bench', got {self.preset!r}")
        get_gripper(self.gripper)  # an unknown gripper fails here, naming the choices
        self.protocol()  # an unknown placement fails here
        check_positive_int("workers", self.workers)
        from ..sim.executor import EXECUTORS

        if self.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}, got {self.executor!r}")
        if not isinstance(self.dataset_count, int) or self.dataset_count < 0:
            raise ValueError(f"dataset_count must be >= 0, got {self.dataset_count!r}")
        check_device("device", self.device)
        check_part_options(self.units, self.mass, self.density, self.dataset)
        if self.preset == "bench" and (self.mass is not None or self.density is not None):
            raise ValueError("mass and density apply to the 'design' preset; 'bench' draws its masses from "
                             "U(0.1, 0.3) kg")

    def physics_overrides(self) -> dict:
        """The TrialConfig and SimConfig fields this run sets on its preset: placement, the shake test's turn
        bound, friction ``mu`` where
        given, mass bounds that keep a true-scale part's or a given mass unclamped, and the gripper's grip
        force, fit clearance and, for strong grippers, stiffer numerics (``gripper.presets.gripper_overrides``;
        none for 'generic')."""
        over: dict = {"placement": self.placement, "shake_turn_limit": self.shake_turn_limit,
                      **gripper_overrides(get_gripper(self.gripper), PRESETS[self.preset].trial.fit_clearance)}
        if self.mu is not None:
            over["mu"] = self.mu
        if self.preset == "design" and (self.units != NORMALISED or self.mass is not None):
            over["mass_min"], over["mass_max"] = mass_bounds(self.units, self.mass)
        return over

    def protocol(self) -> Preset:
        """The run's preset with its placement, friction and mass bounds."""
        return get_preset(self.preset, **self.physics_overrides())

    def design_space(self) -> DesignSpace:
        """The space the run searches (``search.mirrored``, ``search.warped``)."""
        return DesignSpace(mirrored=self.search.mirrored, warped=self.search.warped)

    def method_name(self) -> str:
        """The method's name in summaries and tables: 'es', 'cl', 'gen' or 'es-gen'."""
        if self.method == "cma":
            return "cl" if self.curriculum.enabled else "es"
        return self.method

    def to_toml(self) -> str:
        """The config as a run directory holds it: its fields, the protocol version and the design space."""
        return to_toml({**provenance.record(self.design_space()), **dataclass_to_dict(self)})

    @classmethod
    def from_toml(cls, path: str | Path) -> DesignRunConfig:
        """A config from TOML: a run's config.toml or a hand-written file of DesignRunConfig fields.

        The recorded ``protocol_version`` is not a setting and is not checked here (a v1 run's config can
        seed a new run); ``load_run_config`` checks it for a run directory. A recorded ``design_space``
        must be one this code implements and agree with ``search.mirrored`` and ``search.warped``.
        """
        data = read_toml(path)
        if "protocol_version" in data and isinstance(data.get("curriculum"), dict):
            # A run's own record (it holds the protocol version) from before a curriculum field existed ran
            # without it: resumed or replayed, it goes on as it began.
            for key, before in BEFORE_2026_12_24.items():
                data["curriculum"].setdefault(key, before)
        data.pop("protocol_version", None)
        data.pop("contact_revision", None)
        desc = data.pop("design_space", None)
        cfg = dataclass_from_dict(cls, data, str(path))
        if desc is not None:
            space = DesignSpace.from_description(desc, f"{path}: design_space")
            if space != cfg.design_space():
                raise ValueError(f"{path}: design_space (kind {space.describe()['kind']!r}, mirrored = "
                                 f"{space.mirrored}) contradicts search.mirrored = {cfg.search.mirrored}, "
                                 f"search.warped = {cfg.search.warped}")
        return cfg


def load_run_config(run: str | Path, todo: str) -> DesignRunConfig:
    """The config of design-run directory ``run``, refusing a run made under another protocol version
    (``todo`` says what to do instead)."""
    run = Path(run)
    if not (run / CONFIG).is_file():
        raise FileNotFoundError(f"{run}: not a design run (no {CONFIG}); make one with 'wgripper design'")
    provenance.require_current(provenance.run_version(run), f"the design run {run}", todo)
    return DesignRunConfig.from_toml(run / CONFIG)


def heldout_seed(cfg: DesignRunConfig, trials_per_object: int, seed_offset: int | None = None) -> int:
    """The seed of a re-evaluation of a finished run with ``trials_per_object`` trials per test object:
    run seed + ``seed_offset``, by default the run's evaluation offset + the trial count (so its trials
    differ from the run's own evaluation)."""
    offset = cfg.evaluation.seed_offset + trials_per_object if seed_offset is None else seed_offset
    return cfg.seed + offset


def generation_seed(seed: int, generation: int) -> int:
    """Fresh trial randomness per generation, reproducible from the run seed."""
    digest = hashlib.sha256(f"gen/{seed}/{generation}".encode()).digest()
    return int.from_bytes(digest[:4], "little")


@dataclass
class RunState:
    """Everything needed to continue a run exactly: pickled to checkpoint.pkl after every generation."""

    generation: int
    es: object
    np_random_state: tuple
    curriculum: CurriculumState
    incumbent: np.ndarray
    incumbent_score: float
    history: list = field(default_factory=list)
    surrogate: dict | None = None
    """es-gen: the model's adapted weights ("weights") and the run's recent trials it fits ("rows")."""


def run_objects(cfg: DesignRunConfig, sampling=None):
    """(train, test) objects of a run's dataset, scaled and weighed as the run says (``units``, ``mass``,
    ``density``) and sampled for contact as its physics says (or as ``sampling``, an
    ``objects.mesh.ContactSampling``, asks). A dataset of fewer than 5 objects has no test object under the
    every-fifth split; test is then the training objects, judged on new poses (the held-out seed), and
    ``held_out_kind`` says so."""
    objs = load_objects(cfg.dataset, units=cfg.units, mass=cfg.mass, density=cfg.density,
                        count=cfg.dataset_count or None, seed=0, workers=cfg.workers,
                        sampling=sampling or cfg.protocol().sim.object_sampling())
    if cfg.gripper != "generic":  # the generic opening is the one load_objects already checks against
        check_objects_fit(objs.objects, get_gripper(cfg.gripper), PRESETS[cfg.preset].trial.fit_clearance,
                          what=cfg.dataset, true_scale=cfg.units != NORMALISED)
    train, test = objs.subset("train"), objs.subset("test")
    if len(train) == 0:
        raise ValueError(f"dataset {cfg.dataset} has no training objects")
    if len(test) == 0:
        log.info("dataset %s has %d objects, none held out: judging on new poses of the same parts",
                 cfg.dataset, len(train))
        test = train
    return train, test


def _new_state(cfg: DesignRunConfig, space: DesignSpace) -> RunState:
    import cma

    np.random.seed(cfg.seed % (2**32 - 1))
    opts = {
        "bounds": [0.0, 1.0], "popsize": cfg.search.popsize, "seed": cfg.seed + 1, "verbose": -9,
        "maxiter": cfg.search.generations + 1, "tolfun": 0, "tolx": 0, "tolfunhist": 0, "tolstagnation": 10**9,
    }
    es = cma.CMAEvolutionStrategy(space.neutral.tolist(), cfg.search.sigma0, opts)
    return RunState(
        generation=0, es=es, np_random_state=np.random.get_state(),
        curriculum=CurriculumState.initial(cfg.curriculum), incumbent=space.neutral.copy(),
        incumbent_score=float("-inf"),
    )


def run_design(
    cfg: DesignRunConfig,
    out: str | Path,
    *,
    resume: bool = False,
    progress_fn: Callable[[int, dict], None] | None = None,
    evaluate: bool = True,
    stop_after: int | None = None,
    finish_fn: Callable[[str, int, int], None] | None = None,
) -> dict:
    """Run (or resume) a design run into directory ``out``; returns the summary dict.

    progress_fn(generation, record) is called after every generation; finish_fn(stage, done, total)
    during the steps after the search ('final selection' and 'held-out evaluation' in trials, 'export'
    in files), so a caller can show their progress too.
    stop_after: stop after this many generations of this call (a test hook for interrupted runs).
    """
    started = time.perf_counter()
    out = Path(out)
    space = cfg.design_space()
    train, test = run_objects(cfg)  # validates the dataset before any simulation
    preset = cfg.protocol()
    if cfg.method == "gen":
        from .gen_design import run_gen_design

        return run_gen_design(cfg, out, train, test, preset, space, resume=resume, finish_fn=finish_fn,
                              evaluate=evaluate, started=started)
    ckpt = out / CHECKPOINT
    if resume:
        if not ckpt.is_file():
            raise FileNotFoundError(f"--resume: no {CHECKPOINT} in {out}")
        saved = load_run_config(out, "finish it with the wgripper release that started it, or start a new run "
                                     "with another --out")
        differ = [f.name for f in fields(cfg)
                  if f.name not in EXECUTION_FIELDS and getattr(saved, f.name) != getattr(cfg, f.name)]
        if differ:
            raise ValueError(f"--resume: the config differs from the run's {out / CONFIG} in {', '.join(differ)}; "
                             "resume with the same settings (only how it runs may change: "
                             f"{', '.join(EXECUTION_FIELDS)})")
        if saved != cfg:
            atomic_write_text(out / CONFIG, cfg.to_toml())  # it goes on with these execution settings
        with open(ckpt, "rb") as f:
            state: RunState = pickle.load(f)  # our own run-directory state
        _truncate_generations(out / GENERATIONS, state.generation)
        log.info("resuming %s at generation %d", out, state.generation)
    else:
        if (out / CHECKPOINT).exists():
            raise ValueError(f"{out} already holds a run; pass --resume to continue it or choose another --out")
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / CONFIG, cfg.to_toml())
        state = _new_state(cfg, space)

    surrogate = _run_surrogate(cfg, state, train, preset, space) if cfg.method == "es-gen" else None
    executor = _executor(cfg, train, preset)
    done_this_call = 0
    interrupted = False
    try:
        while state.generation < cfg.search.generations:
            if stop_after is not None and done_this_call >= stop_after:
                break
            # Work on a copy: an interruption mid-generation leaves the last consistent state intact.
            work = copy.deepcopy(state)
            record, trial_log = _generation(cfg, work, executor, train, space, surrogate)
            write_trial_log(out / "trials" / f"gen_{work.generation:04d}.npz", trial_log)
            state = work
            with open(out / GENERATIONS, "a") as f:
                f.write(json.dumps(record) + "\n")
            state.history.append(record)
            _write_checkpoint(ckpt, state)
            save_design(out / BEST_DESIGN, state.incumbent, space, generation=state.generation,
                        score=state.incumbent_score)
            done_this_call += 1
            if progress_fn is not None:
                progress_fn(state.generation, record)
    except KeyboardInterrupt:
        interrupted = True
        _write_checkpoint(ckpt, state)
        log.warning("interrupted: checkpoint at generation %d written to %s; continue with --resume", state.generation, out)
    finally:
        executor.close(terminate=interrupted)
    if interrupted:
        _plots(out, state.history)
        raise KeyboardInterrupt

    _plots(out, state.history)
    if state.generation < cfg.search.generations or not evaluate:
        return {"generations_done": state.generation, "finished": False}

    state = select_final(cfg, state, train, preset, space, progress=stage_progress(finish_fn, "final selection"))
    save_design(out / BEST_DESIGN, state.incumbent, space, generation=state.generation,
                score=state.incumbent_score, selected=state.history[-1].get("selected", "incumbent"),
                score_at={"difficulty": cfg.curriculum.target, "objects": "every training object"})
    search = {"generations": state.generation, "wall_s": float(sum(r["wall_s"] for r in state.history)),
              "simulated_trials": int(sum(r["trials"] for r in state.history))}
    if cfg.method == "es-gen":
        search["screened_out"] = int(sum(r.get("screened_out", 0) for r in state.history))
    return judge_and_export(cfg, out, state.incumbent, train, test, preset, space, search, finish_fn)


def judge_and_export(cfg: DesignRunConfig, out: Path, u: np.ndarray, train, test, preset: Preset,
                     space: DesignSpace, search: dict, finish_fn=None) -> dict:
    """The end of every design run: design u against neutral on the held-out trials, the robustness
    check, the exported fingers, and summary.json (with ``search``: what the search cost)."""
    stage = partial(stage_progress, finish_fn)
    summary = heldout_comparison(cfg, u, test, preset, space, cfg.evaluation.trials_per_object,
                                 cfg.seed + cfg.evaluation.seed_offset, progress=stage("held-out evaluation"),
                                 held_out=held_out_kind(train, test))
    summary.update(search)
    if cfg.evaluation.robustness:
        from .robustness import robustness

        summary["robustness"] = robustness(
            u, test, preset, space, summary["trials_per_object"], summary["difficulty"],
            summary["seed"], workers=cfg.workers, device=cfg.device, executor=cfg.executor,
            address=cfg.ray_address, method=summary["method"], progress=stage("robustness"))
    export_progress = stage("export")
    if export_progress:
        export_progress(0, 1)
    summary["fingers"] = export_run_fingers(u, space, out / "fingers", mount=get_gripper(cfg.gripper).mount)
    if export_progress:
        export_progress(1, 1)
    summary["gripper"] = get_gripper(cfg.gripper).describe()
    summary.update(provenance.record(space))
    write_json(out / SUMMARY, summary)
    return summary


def stage_progress(finish_fn: Callable[[str, int, int], None] | None, name: str) -> Callable[[int, int], None] | None:
    """progress(done, total) of stage ``name`` for a run's ``finish_fn(stage, done, total)``; None without one."""
    return None if finish_fn is None else (lambda done, total: finish_fn(name, done, total))


def export_run_fingers(u: np.ndarray, space: DesignSpace, out: Path, mount: str = "generic-plate") -> dict:
    """The best design as printable meshes beside the run, with ``mount`` (the run's gripper's); checks
    reported, never fatal here."""
    from ..export.export import export_design

    report = export_design(u, space, out, formats=("stl",), mount=mount, force=True)
    if not report["pass"]:
        log.warning("the best design fails export checks; see %s", out / "checks.json")
    return {"folder": str(out), "mount": mount, "checks_pass": bool(report["pass"])}


def _run_surrogate(cfg: DesignRunConfig, state: RunState, train, preset: Preset, space: DesignSpace):
    """es-gen: the screening model on clouds of the training objects, with the run's adapted weights."""
    from .surrogate import Surrogate, load_ensemble, training_clouds

    models, _ = load_ensemble(cfg.surrogate.model, cfg.device)
    clouds, _ = training_clouds(train, cfg.surrogate, preset, cfg.curriculum.target, cfg.seed + 41)
    surrogate = Surrogate(models, clouds, cfg.curriculum.target, space, penalty=cfg.surrogate.penalty)
    if state.surrogate and state.surrogate.get("weights"):
        surrogate.load_state(state.surrogate["weights"])
    return surrogate


ADAPT_ROWS = 2048
"""es-gen: the most recent simulated trials kept for fitting the model."""


def _screen(cfg: DesignRunConfig, surrogate, pop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(members to simulate, members screened out): es-gen simulates the model's ``keep`` best and
    returns the rest in the model's order; without a model every member is simulated."""
    if surrogate is None:
        return np.arange(len(pop)), np.arange(0)
    score, _ = surrogate.score(pop)
    ranking = np.argsort(-score, kind="stable")
    keep = min(cfg.surrogate.keep, len(pop))
    return ranking[:keep], ranking[keep:]


def _generation(cfg: DesignRunConfig, state: RunState, executor, train, space: DesignSpace,
                surrogate=None) -> tuple[dict, dict]:
    t0 = time.perf_counter()
    np.random.set_state(state.np_random_state)
    es = state.es
    pop = np.clip(np.asarray(es.ask()), 0.0, 1.0)
    state.np_random_state = np.random.get_state()
    gseed = generation_seed(cfg.seed, state.generation)
    rng = np.random.default_rng(gseed)
    n_train = len(train)
    k = min(cfg.search.objects_per_generation, n_train)
    objs = tuple(sorted(int(i) for i in rng.choice(n_train, size=k, replace=False)))
    d = state.curriculum.d
    mean = np.clip(np.asarray(es.mean), 0.0, 1.0)
    chosen, rest = _screen(cfg, surrogate, pop)
    designs = np.concatenate([pop[chosen], mean[None], state.incumbent[None]])
    res = executor.evaluate(BatchRequest(designs, objs, cfg.search.trials_per_object, d, gseed, space))
    scores = res.score.mean(axis=(1, 2))
    pop_scores, mean_score, inc_score = scores[:-2], float(scores[-2]), float(scores[-1])
    # Below D the population is ranked at d, but the incumbent is the design for D: the mean challenges it on
    # the same objects and poses shaken at D (until 2026-12-24 at d, so a curriculum crowned designs for a
    # gentler shake than D's).
    at_D = None
    D = cfg.curriculum.target
    if d < D - 1e-9 and cfg.curriculum.judge_at_target:
        at_D = executor.evaluate(BatchRequest(designs[-2:], objs, cfg.search.trials_per_object, D, gseed, space))
        mean_score, inc_score = (float(v) for v in at_D.score.mean(axis=(1, 2)))
    fitness = np.empty(len(pop))
    fitness[chosen] = pop_scores
    # Screened out: below every simulated member, in the model's order (CMA-ES uses only the ranks).
    fitness[rest] = pop_scores.min() - 1e-3 * (1 + np.arange(len(rest)))
    es.tell(pop.tolist(), (-fitness).tolist())
    adapt = None
    if surrogate is not None:
        state.surrogate = state.surrogate or {}
        state.surrogate["rows"] = _merge_rows(state.surrogate.get("rows"), designs, space, [train.objects[i] for i in objs], res)
        every = cfg.surrogate.adapt_every
        if every and (state.generation + 1) % every == 0:
            adapt = surrogate.adapt(state.surrogate["rows"], cfg.surrogate.adapt_steps, cfg.surrogate.adapt_lr,
                                    seed=gseed)
            state.surrogate["weights"] = surrogate.state()
    # The mean replaces the incumbent only if it beats it on the very same trials.
    if mean_score > inc_score:
        state.incumbent, state.incumbent_score = mean.copy(), mean_score
    else:
        state.incumbent_score = inc_score
    pop_success = float(pop_scores.mean())
    prev = state.curriculum
    state.curriculum = update(prev, pop_success, cfg.curriculum)
    wall = time.perf_counter() - t0
    state.generation += 1
    names = [train.objects[i].name for i in objs]
    trial_log = trial_columns(designs, names, res)
    trials = int(res.layout.world_count)
    if at_D is not None:
        extra = trial_columns(designs[-2:], names, at_D)
        extra["design_index"] += len(designs)  # the batch's last design stays the incumbent
        trial_log = {k: np.concatenate([v, extra[k]]) for k, v in trial_log.items()}
        trials += int(at_D.layout.world_count)
    return {
        "generation": state.generation, "d": prev.d, "p": prev.p, "next_d": state.curriculum.d,
        "next_p": state.curriculum.p, "best": float(pop_scores.max()), "mean": pop_success,
        "cma_mean": mean_score, "incumbent": state.incumbent_score,
        "grasp_mean": float(res.grasp[:-2].mean()), "shake_mean": float(res.shake[:-2].mean()),
        "incumbent_at": D if at_D is not None else d,
        "sigma": float(es.sigma), "nonfinite": int(res.nonfinite.sum()) + (int(at_D.nonfinite.sum()) if at_D is not None else 0),
        "trials": trials, "trials_per_s": trials / wall, "wall_s": wall,
        **({"screened_out": int(len(pop) - len(chosen))} if surrogate is not None else {}),
        **({"adapt": adapt} if adapt is not None else {}),
    }, trial_log


def _merge_rows(old: dict | None, designs: np.ndarray, space: DesignSpace, objects: list, res) -> dict:
    from .surrogate import merge_rows, trial_rows

    return merge_rows(old, trial_rows(designs, space, objects, res), ADAPT_ROWS)


def trial_columns(designs: np.ndarray, object_names: list[str], res) -> dict:
    """One row per simulated trial of a batch, as columns (the trial log format, docs/gen.md)."""
    D, O, T = res.layout.shape
    d_i, o_i, t_i = (a.ravel() for a in np.meshgrid(np.arange(D), np.arange(O), np.arange(T), indexing="ij"))
    sc = res.scenario
    return {
        "design": designs[d_i].astype(np.float32),
        "design_index": d_i.astype(np.int32),
        "object_name": np.asarray(object_names)[o_i],
        "trial": t_i.astype(np.int32),
        "position": sc.position[o_i, t_i].astype(np.float32),
        "quat": sc.quat[o_i, t_i].astype(np.float32),
        "grasp_z": sc.grasp_z[o_i, t_i].astype(np.float32),
        "difficulty": sc.difficulty[o_i, t_i].astype(np.float32),
        "grasp": res.grasp[d_i, o_i, t_i],
        "shake": res.shake[d_i, o_i, t_i],
    }


def logged_incumbent(path: Path) -> np.ndarray:
    """The incumbent a generation started with, from its trial log: the batch's last design (float32)."""
    with np.load(path, allow_pickle=False) as z:
        index = z["design_index"]
        return z["design"][index == index.max()][0]


def write_trial_log(path: Path, columns: dict) -> None:
    import io

    buf = io.BytesIO()
    np.savez_compressed(buf, **columns)
    atomic_write_bytes(path, buf.getvalue())


def _write_checkpoint(path: Path, state: RunState) -> None:
    atomic_write_bytes(path, pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))


def _truncate_generations(path: Path, generations: int) -> None:
    """Drop lines written after the checkpoint (a run killed between the two writes)."""
    if not path.is_file():
        return
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()][:generations]
    atomic_write_text(path, "".join(ln + "\n" for ln in lines))


def select_final(cfg: DesignRunConfig, state: RunState, train, preset: Preset, space: DesignSpace,
                 progress: Callable[[int, int], None] | None = None) -> RunState:
    """Incumbent against the final CMA-ES mean on every training object at d = D (fresh seed).

    The winner's score here becomes the incumbent's recorded score (``best_design.json``), so runs of
    either method record their design's training score at D: until 2026-12-15 an incumbent that won kept
    its last generation's score, which a curriculum run measured at its current d < D (0.938 at d = 0.63
    for a design that scored 0.800 here), flattering the curriculum in any comparison of recorded scores.
    """
    mean = np.clip(np.asarray(state.es.mean), 0.0, 1.0)
    seed = generation_seed(cfg.seed, 10**6)
    with _executor(cfg, train, preset) as ex:
        req = BatchRequest(np.stack([state.incumbent, mean]), tuple(range(len(train))),
                           cfg.search.trials_per_object, cfg.curriculum.target, seed, space)
        res = evaluate_with_progress(ex, req, progress)
    s_inc, s_mean = res.score.mean(axis=(1, 2))
    state = copy.deepcopy(state)
    if s_mean > s_inc:
        state.incumbent = mean
    state.incumbent_score = float(max(s_inc, s_mean))
    state.history[-1]["selected"] = "cma_mean" if s_mean > s_inc else "incumbent"
    state.history[-1]["validation"] = {"incumbent": float(s_inc), "cma_mean": float(s_mean)}
    log.info("final selection on %d training objects at D: incumbent %.3f, CMA mean %.3f", len(train), s_inc, s_mean)
    return state


def _executor(cfg: DesignRunConfig, objects, preset: Preset):
    return make_executor(objects.objects, preset, cfg.workers, device=cfg.device, kind=cfg.executor,
                         address=cfg.ray_address)


def heldout_comparison(cfg: DesignRunConfig, u: np.ndarray, test, preset: Preset, space: DesignSpace,
                       trials_per_object: int, seed: int, progress: Callable[[int, int], None] | None = None,
                       held_out: str | None = None) -> dict:
    """Neutral and design u on the same held-out trials (test objects, seed, d = D).

    ``held_out`` says what the trials are (``objects.parts.held_out_kind``: other objects, or new poses of
    the same parts); recorded as "held_out" when given.

    Besides each design's success table, ``gain`` is the paired difference design - neutral per trial
    (mean and 95% interval): both see the same poses and shakes, so it is tighter than comparing the
    two intervals. Every interval resamples the test objects (``stats.success_table``, ``stats.paired_gain``):
    a set's objects are its sample, not its trials.
    """
    D = cfg.curriculum.target
    designs = np.stack([space.neutral, np.asarray(u, dtype=np.float64)])
    with _executor(cfg, test, preset) as ex:
        req = BatchRequest(designs, tuple(range(len(test))), trials_per_object, D, seed, space)
        res = evaluate_with_progress(ex, req, progress)
    method = cfg.method_name()
    return {
        "dataset": cfg.dataset, "method": method, "difficulty": D, "seed": seed,
        **({"held_out": held_out} if held_out is not None else {}),
        "test_objects": len(test), "trials_per_object": trials_per_object,
        "neutral": success_table(res.score[0], res.grasp[0], res.shake[0]),
        method: success_table(res.score[1], res.grasp[1], res.shake[1]),
        "gain": paired_gain(res.score[1], res.score[0]),
        "nonfinite": {"neutral": int(res.nonfinite[0].sum()), method: int(res.nonfinite[1].sum())},
        "hold_penetration_mm": {
            name: _p95(res.hold_penetration[k][res.grasp[k]]) for k, name in enumerate(("neutral", method))
        },
    }


def _p95(depth: np.ndarray) -> float | None:
    """95th percentile of contact depths [m] in mm, None if there are none."""
    return float(np.percentile(depth, 95) * 1000.0) if depth.size else None


def reevaluate(out: str | Path, trials_per_object: int, *, seed_offset: int | None = None,
               workers: int | None = None, device: str | None = None,
               progress: Callable[[int, int], None] | None = None) -> dict:
    """Held-out comparison of a finished run's best design with more trials per object.

    The trials are new: the seed is the run seed + ``seed_offset`` (by default the run's evaluation
    offset + the trial count, so it differs from the run's own evaluation). Written, and reused when
    present, as ``OUT/heldout_tN.json`` (``heldout_tN_sOFFSET.json`` with a seed offset given); the
    search and ``summary.json`` are untouched. A run made under another protocol version is refused.
    ``workers`` and ``device`` replace the run's own; ``progress(done, total)`` reports trials.
    """
    from ..gripper.io import load_design

    out = Path(out)
    check_positive_int("trials per object", trials_per_object)
    for name in (CONFIG, SUMMARY, BEST_DESIGN):
        if not (out / name).is_file():
            raise FileNotFoundError(f"{out} is not a finished design run: no {name}")
    cfg = load_run_config(out, "its design was searched under other physics; start a new design run instead")
    path = out / (f"heldout_t{trials_per_object}.json" if seed_offset is None
                  else f"heldout_t{trials_per_object}_s{seed_offset}.json")
    if path.is_file():
        return json.loads(path.read_text())
    if workers is not None:
        cfg = dataclass_replace(cfg, workers=workers)
    if device is not None:
        cfg = dataclass_replace(cfg, device=device)
    u, space = load_design(out)
    train, test = run_objects(cfg)
    result = heldout_comparison(cfg, u, test, cfg.protocol(), space, trials_per_object,
                                heldout_seed(cfg, trials_per_object, seed_offset), progress=progress,
                                held_out=held_out_kind(train, test))
    result["gripper"] = get_gripper(cfg.gripper).describe()
    result.update(provenance.record(space))
    write_json(path, result)
    return result


def _plots(out: Path, history: list[dict]) -> None:
    if not history:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = [r["generation"] for r in history]
    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=110)
    ax.plot(g, [r["best"] for r in history], label="best of population")
    ax.plot(g, [r["mean"] for r in history], label="population mean")
    ax.plot(g, [r["cma_mean"] for r in history], label="CMA-ES mean")
    ax.plot(g, [r["incumbent"] for r in history], label="incumbent (re-evaluated)")
    ax.set_xlabel("generation")
    ax.set_ylabel("success (score) at current d")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "fitness.png")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=110)
    ax.plot(g, [r["d"] for r in history], label="difficulty d [m/s]")
    ax.plot(g, [r["p"] for r in history], label="target success p")
    ax.set_xlabel("generation")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "curriculum.png")
    plt.close(fig)


__all__ = ["BUDGETS", "DesignRunConfig", "SearchConfig", "EvalConfig", "run_design"]
