"""The three executors agree bit for bit, and the Ray executor survives a worker killed mid-batch."""

import os
import signal
import threading

import numpy as np
import pytest

from wgripper.config import get_preset
from wgripper.gripper.design import DesignSpace
from wgripper.sim.executor import BatchRequest, make_executor

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def request_and_objects(bench):
    rng = np.random.default_rng(0)
    designs = np.stack([DesignSpace().neutral, rng.uniform(0.2, 0.6, 50)])
    return BatchRequest(designs, (0, 1, 2, 3), 2, 0.5, 17), bench.objects


def _run(kind, workers, req, objects):
    with make_executor(objects, get_preset("bench"), workers, kind=kind) as ex:
        return ex.evaluate(req)


def test_three_executors_are_bit_identical(request_and_objects):
    req, objects = request_and_objects
    base = _run("inprocess", 1, req, objects)
    for kind in ("process", "ray"):
        other = _run(kind, 2, req, objects)
        np.testing.assert_array_equal(other.final_position, base.final_position)
        np.testing.assert_array_equal(other.grasp, base.grasp)
        np.testing.assert_array_equal(other.shake, base.shake)


def test_ray_worker_killed_mid_batch_is_rerun(request_and_objects):
    small, objects = request_and_objects
    # 2 designs x 2 objects x 16 trials = 64 worlds per actor: about half a second of simulation.
    req = BatchRequest(small.designs, small.object_indices, 16, small.difficulty, small.seed)
    clean = _run("inprocess", 1, req, objects)
    with make_executor(objects, get_preset("bench"), 2, kind="ray") as ex:
        ex.evaluate(req)  # warm: kernels compiled and simulators built in both actors
        victim = ex.actor_pids()[1]
        threading.Timer(0.1, lambda: os.kill(victim, signal.SIGKILL)).start()
        during = ex.evaluate(req)  # the kill lands while this batch runs
        after = ex.evaluate(req)  # and if it landed late, this batch meets the dead actor
        assert ex.restarts >= 1
    for res in (during, after):
        np.testing.assert_array_equal(res.final_position, clean.final_position)
        np.testing.assert_array_equal(res.shake, clean.shake)
