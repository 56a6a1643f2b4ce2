"""Evaluating batches of trials in this process or across worker processes.

Warp's CPU kernels run on one core per process, so a batch is split by objects across worker
processes, each holding the object set and its compiled kernels and simulators for the life of the
pool. The trial randomness depends on (seed, object name, trial) only, so a split batch gives exactly
the labels of the unsplit one.
"""

from __future__ import annotations

import dataclasses
import logging
import multiprocessing as mp
import os
from dataclasses import dataclass

import numpy as np

from ..config import Preset
from ..gripper.design import DesignSpace
from ..objects.mesh import PreparedObject
from .layout import WorldLayout
from .scenario import Scenario
from .trials import TrialResult, run_trials

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BatchRequest:
    """One batch: designs x chosen objects x trials."""

    designs: np.ndarray
    """Normalised design vectors, shape [design_count, design_space.size]."""
    object_indices: tuple[int, ...]
    """Indices into the executor's object list."""
    trials: int
    """Trials per (design, object)."""
    difficulty: float
    """Peak shake speed d [m/s]."""
    seed: int
    """Seed of the trial randomness."""
    design_space: DesignSpace = DesignSpace()
    """The space the design vectors live in (mirrored designs have 25 entries, two-finger ones 50)."""


def split_by_objects(req: BatchRequest, parts: int) -> list[BatchRequest]:
    """The batch cut into up to ``parts`` requests over disjoint, consecutive object chunks."""
    chunks = [c for c in np.array_split(np.asarray(req.object_indices), parts) if len(c)]
    return [dataclasses.replace(req, object_indices=tuple(int(i) for i in c)) for c in chunks]


class InProcessExecutor:
    """Runs every batch in this process."""

    def __init__(self, objects: list[PreparedObject], preset: Preset, device: str | None = None) -> None:
        from ..util import quiet_warp

        quiet_warp()  # before run_trials first touches Warp (library use without the CLI)
        self.objects = objects
        self.preset = preset
        self.device = device
        self.workers = 1

    def evaluate(self, req: BatchRequest) -> TrialResult:
        objs = [self.objects[i] for i in req.object_indices]
        return run_trials(req.designs, objs, req.trials, req.difficulty, self.preset, seed=req.seed,
                          design_space=req.design_space, device=self.device)

    def close(self, terminate: bool = False) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_WORKER: dict = {}


def _worker_init(objects: list[PreparedObject], preset: Preset, device: str | None) -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and ends the pool
    from ..util import quiet_warp

    quiet_warp()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    _WORKER["exec"] = InProcessExecutor(objects, preset, device)


def _worker_run(req: BatchRequest) -> TrialResult:
    return _WORKER["exec"].evaluate(req)


class ProcessExecutor:
    """Splits each batch by objects over ``workers`` processes (spawned once, kept warm)."""

    def __init__(
        self, objects: list[PreparedObject], preset: Preset, workers: int, device: str | None = None
    ) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.objects = objects
        self.preset = preset
        self.workers = workers
        ctx = mp.get_context("spawn")
        self.pool = ctx.Pool(workers, initializer=_worker_init, initargs=(objects, preset, device))

    def evaluate(self, req: BatchRequest) -> TrialResult:
        parts = self.pool.map(_worker_run, split_by_objects(req, self.workers))
        return merge_by_objects(parts)

    def close(self, terminate: bool = False) -> None:
        if terminate:
            self.pool.terminate()
        else:
            self.pool.close()
        self.pool.join()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


EXECUTORS = ("auto", "inprocess", "process", "ray")


def make_executor(
    objects: list[PreparedObject], preset: Preset, workers: int = 1, device: str | None = None,
    kind: str = "auto", address: str | None = None,
):
    """An executor: 'inprocess', 'process' (local worker processes), 'ray' (a Ray cluster; ``address``
    joins an existing one, e.g. 'auto', else a local one is started), or 'auto' (in-process for one
    worker, else processes)."""
    if kind not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {kind!r}")
    if kind == "ray":
        from .ray_executor import RayExecutor

        return RayExecutor(objects, preset, workers, address=address or None, device=device)
    if kind == "inprocess" or (kind == "auto" and workers <= 1):
        return InProcessExecutor(objects, preset, device)
    return ProcessExecutor(objects, preset, workers, device)


def merge_by_objects(parts: list[TrialResult]) -> TrialResult:
    """Concatenate results of the same designs over disjoint object chunks (axis 1)."""
    if len(parts) == 1:
        return parts[0]
    cat = lambda name: np.concatenate([getattr(p, name) for p in parts], axis=1)  # noqa: E731
    scen = Scenario(**{
        f: np.concatenate([getattr(p.scenario, f) for p in parts], axis=0)
        for f in Scenario.__dataclass_fields__
    })
    first = parts[0].layout
    layout = WorldLayout(first.design_count, sum(p.layout.object_count for p in parts), first.trial_count)
    return TrialResult(
        layout=layout, grasp=cat("grasp"), shake=cat("shake"), score=cat("score"),
        final_position=cat("final_position"), final_quat=cat("final_quat"),
        max_penetration=cat("max_penetration"), hold_penetration=cat("hold_penetration"),
        nonfinite=cat("nonfinite"), scenario=scen,
        wall_time=max(p.wall_time for p in parts), info=dict(parts[0].info, workers=len(parts)),
    )


def evaluate_with_progress(executor, req: BatchRequest, progress=None, worlds_per_worker: int = 256) -> TrialResult:
    """``executor.evaluate(req)`` run as consecutive chunks of objects, so that a caller can show progress.

    Each chunk holds about ``worlds_per_worker`` worlds per worker; ``progress(done, total)`` is called
    with trial counts after every chunk. The result is the unchunked one (the trial randomness depends on
    the seed, object and trial only), except ``wall_time``, which is the sum over the chunks.
    """
    per_object = len(req.designs) * req.trials
    total = per_object * len(req.object_indices)
    workers = max(1, int(getattr(executor, "workers", 1)))
    step = max(workers, -(-worlds_per_worker * workers // per_object))
    idx = req.object_indices
    parts, done = [], 0
    if progress is not None:
        progress(0, total)
    for start in range(0, len(idx), step):
        part = executor.evaluate(dataclasses.replace(req, object_indices=tuple(idx[start:start + step])))
        parts.append(part)
        done += part.layout.world_count
        if progress is not None:
            progress(done, total)
    merged = merge_by_objects(parts)
    return dataclasses.replace(merged, wall_time=sum(p.wall_time for p in parts))
