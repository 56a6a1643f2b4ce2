import os

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")


def pytest_report_header(config):
    """Which wgripper is under test: CI tests the installed wheel, a developer the source tree."""
    import wgripper

    return f"wgripper imported from {os.path.dirname(wgripper.__file__)}"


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
