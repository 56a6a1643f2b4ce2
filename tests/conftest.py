import os

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(scope="session", autouse=True)
def _warp():
    import warp as wp

    from wgripper.util import quiet_warp

    quiet_warp()
    wp.init()
    yield


@pytest.fixture(scope="session")
def bench():
    from wgripper.objects.datasets import bench_objects

    return bench_objects()


@pytest.fixture
def rng():
    return np.random.default_rng(0)
