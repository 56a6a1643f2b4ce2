"""The finger design space: the one map from a design vector to the shape of both fingers.

A design vector ``u`` lives in [0, 1]^n (what CMA-ES searches). It maps to control heights ``c`` [m] of a
5 x 5 tensor-product Bernstein (Bezier) patch per finger, and the patch is the displacement field
h(v, w) of the finger's inner face along the closing axis, positive toward the object (docs/protocol.md,
"Designed finger"). v is the finger-local coordinate along y (the pad's width), w along z (its height),
both measured from the finger centre.

Bernstein weights are non-negative and sum to one, so h stays inside [min c, max c]: the bounds
[-1.0, +2.5] cm on the control heights are the bounds on the field, and the finger is always at least
2 cm - 1 cm = 1 cm thick (the protocol asks 5 mm).

The same formula is written three times on purpose, for three consumers, and tests hold them equal:
``field`` here (NumPy or torch, for point clouds, the learned model and mesh export) and
``kernels.finger_field.finger_height`` (Warp, for contact).
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb
from typing import Any

import numpy as np

# Neutral finger and gripper geometry [m] (docs/protocol.md, "Gripper").
FINGER_THICKNESS = 0.02
"""Neutral finger extent along x [m]."""
FINGER_WIDTH = 0.04
"""Finger extent along y [m]; v runs over [-FINGER_WIDTH/2, FINGER_WIDTH/2]."""
FINGER_HEIGHT = 0.06
"""Finger extent along z [m]; w runs over [-FINGER_HEIGHT/2, FINGER_HEIGHT/2]."""
OPEN_GAP = 0.10
"""Distance between the neutral inner faces, fully open [m]."""
FINGER_DROP = 0.04
"""Finger centre below the palm centre [m]."""
PALM_SIZE = (0.16, 0.06, 0.02)
"""Palm box extents (x, y, z) [m]."""
PALM_MASS = 0.5
"""Palm mass [kg]."""

H_MIN = -0.010
"""Lowest control height [m] (into the finger)."""
H_MAX = 0.025
"""Highest control height [m] (toward the object)."""
MIN_THICKNESS = 0.005
"""Protocol minimum finger thickness [m]; guaranteed by FINGER_THICKNESS + H_MIN."""

GRID_V = 5
"""Control points along v (y)."""
GRID_W = 5
"""Control points along w (z)."""

FINGERS = ("left", "right")
"""Finger order everywhere: 0 is the finger at -x (its inner face looks along +x), 1 the one at +x."""

DESIGN_SPACE_KIND = "bernstein-heightfield"
"""Name of this design space in the records of runs, datasets and models (``DesignSpace.describe``)."""


@dataclass(frozen=True)
class DesignSpace:
    """Map between a normalised design vector and the control heights of both fingers."""

    mirrored: bool = False
    """If True both fingers share one field (n = 25), else each has its own (n = 50)."""

    @property
    def size(self) -> int:
        """Length n of a design vector."""
        return GRID_V * GRID_W * (1 if self.mirrored else 2)

    @property
    def neutral(self) -> np.ndarray:
        """The flat finger: every control height 0, shape [n], float64."""
        return np.full(self.size, (0.0 - H_MIN) / (H_MAX - H_MIN))

    def describe(self) -> dict[str, Any]:
        """The space as runs, GEN datasets and models record it (JSON- and TOML-ready)."""
        return {"kind": DESIGN_SPACE_KIND, "grid": [GRID_V, GRID_W], "mirrored": self.mirrored,
                "h_range_m": [H_MIN, H_MAX]}

    @classmethod
    def from_description(cls, desc: Any, source: str = "design space") -> DesignSpace:
        """The space a record describes, refusing one this code does not implement (another kind, grid
        or height range: its design vectors would mean other fingers here)."""
        if not isinstance(desc, dict):
            raise ValueError(f"{source}: expected a table with kind, grid, mirrored and h_range_m, got {desc!r}")
        space = cls(mirrored=desc.get("mirrored", False))
        if not isinstance(space.mirrored, bool):
            raise ValueError(f"{source}: mirrored must be true or false, got {space.mirrored!r}")
        want = space.describe()
        for key in ("kind", "grid", "h_range_m"):
            got = desc.get(key)
            same = (got == want[key] if key != "h_range_m" else isinstance(got, (list, tuple)) and len(got) == 2
                    and np.allclose(np.asarray(got, dtype=float), want[key], rtol=0, atol=1e-12))
            if not same:
                raise ValueError(f"{source}: {key} = {got!r}, but this wgripper implements {key} = {want[key]!r}; "
                                 "the design vectors of another design space do not describe these fingers")
        return space

    def expand(self, u: Any) -> np.ndarray:
        """Design vector(s) [..., n] as vectors of the two-finger space [..., 50]: a mirrored design's
        one field is used for both fingers (the same fingers as ``to_control`` gives)."""
        arr = self.validate(u)
        return np.concatenate([arr, arr], axis=-1) if self.mirrored else arr

    def validate(self, u: Any, name: str = "design") -> np.ndarray:
        """``u`` as a float64 array [n] or [k, n], refusing NaN, out-of-bounds values and wrong lengths."""
        arr = np.asarray(u, dtype=np.float64)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.size:
            raise ValueError(
                f"{name} must have length {self.size} ({'mirrored' if self.mirrored else 'two'} fingers x "
                f"{GRID_V}x{GRID_W} control points), got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0].tolist()
            raise ValueError(f"{name} has a non-finite entry at index {bad}")
        if np.any(arr < -1e-9) or np.any(arr > 1 + 1e-9):
            i = np.argwhere((arr < -1e-9) | (arr > 1 + 1e-9))[0].tolist()
            raise ValueError(f"{name} entries must lie in [0, 1], got {arr[tuple(i)]:.6g} at index {i}")
        return np.clip(arr, 0.0, 1.0)

    def to_control(self, u: Any) -> Any:
        """Control heights [m], shape [..., 2, GRID_V, GRID_W]. ``u`` is NumPy or torch, shape [..., n].

        Torch inputs stay torch (differentiable); NumPy inputs are validated first.
        """
        if _is_torch(u):
            c = H_MIN + (H_MAX - H_MIN) * u
            c = c.reshape(*u.shape[:-1], -1, GRID_V, GRID_W)
            if self.mirrored:
                c = c.expand(*u.shape[:-1], 2, GRID_V, GRID_W)
            return c
        arr = self.validate(u)
        c = (H_MIN + (H_MAX - H_MIN) * arr).reshape(*arr.shape[:-1], -1, GRID_V, GRID_W)
        if self.mirrored:
            c = np.broadcast_to(c, (*arr.shape[:-1], 2, GRID_V, GRID_W)).copy()
        return c


def _is_torch(x: Any) -> bool:
    return type(x).__module__.startswith("torch")


def _bernstein(n: int, t: Any, xp: Any) -> tuple[Any, Any]:
    """Bernstein basis of degree n and its derivative in t; each of shape [..., n + 1]."""
    terms = [comb(n, i) * t**i * (1 - t) ** (n - i) for i in range(n + 1)]
    lower = [comb(n - 1, i) * t**i * (1 - t) ** (n - 1 - i) for i in range(n)]
    dterms = [n * ((lower[i - 1] if i > 0 else 0 * t) - (lower[i] if i < n else 0 * t)) for i in range(n + 1)]
    return xp.stack(terms, -1), xp.stack(dterms, -1)


def field(control: Any, v: Any, w: Any) -> tuple[Any, Any, Any]:
    """The inner-face displacement h and its slopes at finger-local points.

    Args:
        control: control heights [m], shape [GRID_V, GRID_W] (one finger), NumPy or torch.
        v: finger-local y [m], any shape; clamped to the pad.
        w: finger-local z [m], same shape as v; clamped to the pad.

    Returns:
        (h [m], dh/dv [1], dh/dw [1]), each of v's shape.
    """
    xp = _namespace(control)
    tv = xp.clip(v / FINGER_WIDTH + 0.5, 0.0, 1.0)
    tw = xp.clip(w / FINGER_HEIGHT + 0.5, 0.0, 1.0)
    bv, dbv = _bernstein(GRID_V - 1, tv, xp)
    bw, dbw = _bernstein(GRID_W - 1, tw, xp)
    h = xp.einsum("...i,ij,...j->...", bv, control, bw)
    hv = xp.einsum("...i,ij,...j->...", dbv, control, bw) / FINGER_WIDTH
    hw = xp.einsum("...i,ij,...j->...", bv, control, dbw) / FINGER_HEIGHT
    return h, hv, hw


def _namespace(x: Any) -> Any:
    if _is_torch(x):
        import torch

        return _TorchNS(torch)
    return np


class _TorchNS:
    """The few NumPy names ``field`` uses, on torch."""

    def __init__(self, torch: Any) -> None:
        self._t = torch

    def clip(self, x: Any, lo: float, hi: float) -> Any:
        return self._t.clamp(x, lo, hi)

    def stack(self, xs: list, axis: int) -> Any:
        return self._t.stack(xs, axis)

    def einsum(self, eq: str, *ops: Any) -> Any:
        return self._t.einsum(eq, *ops)


def pad_grid(resolution: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    """Finger-local (v, w) sample grid over the pad [m], each of shape [nv, nw], float64."""
    nv = int(round(FINGER_WIDTH / resolution)) + 1
    nw = int(round(FINGER_HEIGHT / resolution)) + 1
    v = np.linspace(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, nv)
    w = np.linspace(-FINGER_HEIGHT / 2, FINGER_HEIGHT / 2, nw)
    return np.meshgrid(v, w, indexing="ij")


def inner_face_x(finger: int, h: Any, gap: float = OPEN_GAP) -> Any:
    """World-frame x [m] of a finger's inner surface relative to the hand axis, for displacement h [m]."""
    sign = -1.0 if finger == 0 else 1.0
    return sign * (gap / 2 - h)
