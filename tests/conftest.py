import os

import numpy as np
import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")


def _cuda_devices() -> tuple[list[str], list[str]]:
    """Warp CUDA devices to test on (``cuda:0`` where Warp finds one), and those torch can use as well."""
    import warp as wp

    from wgripper.util import quiet_warp

    quiet_warp()  # no CUDA warning on a machine without a driver
    if not wp.is_cuda_available():
        return [], []
    import torch

    return ["cuda:0"], (["cuda:0"] if torch.cuda.is_available() else [])


_WARP_CUDA, _TORCH_CUDA = _cuda_devices()
DEVICES = ["cpu", *_WARP_CUDA]
"""Devices of the tests that simulate or launch Warp kernels, as Warp's own tests do: always the CPU, plus
``cuda:0`` when Warp finds a GPU."""
TORCH_DEVICES = ["cpu", *_TORCH_CUDA]
"""Devices of the tests that launch Warp kernels on torch tensors: ``cuda:0`` only when torch (a CUDA build)
can use it too."""


@pytest.fixture(scope="session", params=DEVICES)
def device(request) -> str:
    """Each Warp device of ``DEVICES`` in turn."""
    return request.param


@pytest.fixture(scope="session", params=TORCH_DEVICES)
def torch_device(request) -> str:
    """Each device of ``TORCH_DEVICES`` in turn."""
    return request.param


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
