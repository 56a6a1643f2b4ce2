"""Evaluating batches on a Ray cluster: warm actors, objects shipped once, dead workers replaced.

Each actor holds an ``InProcessExecutor`` (compiled Warp kernels, cached simulators, the object set)
for its whole life. The object set goes into Ray's object store once (``ray.put``) and every actor
receives it by reference; per batch only the request (design vectors with their design space, object
indices, seeds) travels, so mirrored and two-finger designs run alike.
A batch is split by objects exactly as in ``ProcessExecutor``, so results are bit-identical to the
other executors. If an actor dies mid-batch (node lost, process killed), its chunk is re-run on a
freshly started actor; the trial randomness depends only on (seed, object, trial), so the merged
result is the one a fault-free run gives.
"""

from __future__ import annotations

import logging

from ..config import Preset
from ..objects.mesh import PreparedObject
from .executor import BatchRequest, merge_by_objects, split_by_objects
from .trials import TrialResult

log = logging.getLogger(__name__)


class _SimActor:
    """Body of a Ray actor: one warm in-process executor."""

    def __init__(self, objects: list[PreparedObject], preset: Preset, device: str | None) -> None:
        from ..util import quiet_warp
        from .executor import InProcessExecutor

        quiet_warp()
        self.executor = InProcessExecutor(objects, preset, device)

    def pid(self) -> int:
        import os

        return os.getpid()

    def run(self, req: BatchRequest) -> TrialResult:
        return self.executor.evaluate(req)


class RayExecutor:
    """``workers`` Ray actors (one CPU each, or one GPU each with ``gpus_per_worker``)."""

    def __init__(
        self,
        objects: list[PreparedObject],
        preset: Preset,
        workers: int,
        *,
        address: str | None = None,
        device: str | None = None,
        gpus_per_worker: float = 0.0,
        max_retries: int = 3,
    ) -> None:
        import ray

        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self._started_ray = False
        if not ray.is_initialized():
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
            self._started_ray = True
        self.ray = ray
        self.workers = workers
        self.device = device
        self.preset = preset
        self.max_retries = max_retries
        self._objects_ref = ray.put(objects)
        self._actor_cls = ray.remote(num_cpus=1, num_gpus=gpus_per_worker)(_SimActor)
        self.actors = [self._new_actor() for _ in range(workers)]
        self.restarts = 0

    def _new_actor(self):
        return self._actor_cls.remote(self._objects_ref, self.preset, self.device)

    def evaluate(self, req: BatchRequest) -> TrialResult:
        ray = self.ray
        reqs = split_by_objects(req, self.workers)
        pending = {k: self.actors[k].run.remote(r) for k, r in enumerate(reqs)}
        results: dict[int, TrialResult] = {}
        tries = dict.fromkeys(pending, 0)
        while pending:
            k, ref = next(iter(pending.items()))
            try:
                results[k] = ray.get(ref)
                del pending[k]
            except (ray.exceptions.RayActorError, ray.exceptions.WorkerCrashedError,
                    ray.exceptions.ActorDiedError) as exc:
                tries[k] += 1
                if tries[k] > self.max_retries:
                    raise RuntimeError(f"chunk {k} failed {tries[k]} times on Ray workers: {exc}") from exc
                log.warning("Ray worker for chunk %d died (%s); restarting it and re-running the chunk",
                            k, type(exc).__name__)
                self.actors[k] = self._new_actor()
                self.restarts += 1
                pending[k] = self.actors[k].run.remote(reqs[k])
        return merge_by_objects([results[k] for k in range(len(reqs))])

    def actor_pids(self) -> list[int]:
        return self.ray.get([a.pid.remote() for a in self.actors])

    def close(self, terminate: bool = False) -> None:
        for a in self.actors:
            self.ray.kill(a)
        self.actors = []
        if self._started_ray:
            self.ray.shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
