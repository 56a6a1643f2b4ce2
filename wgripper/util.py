"""Small shared helpers: atomic file writes, JSON, device names, a quiet Warp start-up."""

from __future__ import annotations

import functools
import json
import os
import re
import sys
import tempfile
from pathlib import Path
from typing import Any


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so a reader never sees a partial file (temp file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Text version of ``atomic_write_bytes``."""
    atomic_write_bytes(path, text.encode())


def write_json(path: str | Path, obj: Any) -> None:
    """Atomically write ``obj`` as indented JSON."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False, default=_json_default) + "\n")


def _json_default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def check_device(name: str, device: str) -> None:
    """Refuse anything but a Warp device name ('cpu', 'cuda' or 'cuda:N'), naming the option or field."""
    if not isinstance(device, str) or not re.fullmatch(r"cpu|cuda(:\d+)?", device):
        raise ValueError(f"{name} must be 'cpu', 'cuda' or 'cuda:N', got {device!r}")


def quiet_warp() -> None:
    """Initialise Warp without its start-up noise: per-module load messages are kept at warnings and above,
    and on a machine without an NVIDIA driver the native "Warp CUDA warning: Could not find or load the
    NVIDIA CUDA driver" is not printed.

    That warning is written by Warp's C library straight to file descriptor 2 while ``wp.init()`` looks
    for ``libcuda`` (``native/cuda_util.cpp``); no Warp setting turns it off. So when the driver library
    cannot be loaded here, stderr is pointed at /dev/null for the length of ``wp.init()`` only; a failed
    initialisation still raises its Python error afterwards. Call this before anything else touches Warp
    in a process: every entry point (CLI, scripts, worker processes, Ray actors) does. Idempotent.
    """
    import warp as wp

    wp.config.log_level = 30
    if _cuda_driver_loadable():
        wp.init()
        return
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            wp.init()
    finally:
        os.dup2(saved, 2)
        os.close(saved)


@functools.cache
def _cuda_driver_loadable() -> bool:
    """Whether the NVIDIA driver library loads, tried by the names Warp tries (libcuda.so, libcuda.so.1)."""
    import ctypes

    for name in ("libcuda.so", "libcuda.so.1"):
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False
