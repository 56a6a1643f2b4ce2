"""Shared helpers: Warp starts quietly, device names are checked."""

import subprocess
import sys

import pytest

from wgripper.util import _cuda_driver_loadable, check_device


def test_quiet_warp_prints_no_cuda_warning_without_a_driver():
    if _cuda_driver_loadable():
        pytest.skip("an NVIDIA driver is present: Warp has no warning to print")
    code = "from wgripper.util import quiet_warp; quiet_warp(); quiet_warp(); import warp; print(warp.get_device())"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "cpu" in done.stdout and "CUDA" not in done.stderr


def test_quiet_warp_keeps_stderr_working_afterwards():
    code = ("import sys; from wgripper.util import quiet_warp; quiet_warp(); "
            "print('after', file=sys.stderr); sys.stderr.flush()")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "after" in done.stderr


@pytest.mark.parametrize("name", ["cpu", "cuda", "cuda:0", "cuda:12"])
def test_device_names(name):
    check_device("device", name)


@pytest.mark.parametrize("name", ["gpu", "cuda:", "CPU", "cuda:x", ""])
def test_bad_device_names_are_refused(name):
    with pytest.raises(ValueError, match="device must be"):
        check_device("device", name)
