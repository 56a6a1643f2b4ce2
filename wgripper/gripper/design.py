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

**The warped space** (``DesignSpace(warped=True)``, kind ``"warped-heightfield"``, session 25) adds a deformation
of the whole finger solid to the relief: 8 more values per finger move the solid's two sides outward or inward
and bend its lower part toward the object, as profiles along the finger's height (``warp_profiles``), so a
finger can widen, taper, lean sideways or curl its tip in, beside the relief of its inner face. The map
(``deform``) takes a point (a, v, w) of the relief finger (a along the closing axis toward the object, from the
neutral inner face; v, w the pad coordinates) to

    (a + b(w),  v (1 + sigma(w)) + mu(w),  w),    sigma = (l + r) / FINGER_WIDTH,  mu = (r - l) / 2,

where l(w) and r(w) are how far the sides at v = -W/2 and v = +W/2 move outward and b(w) the bend. Its
Jacobian's determinant is 1 + sigma >= 0.75, so the map is one to one and its inverse explicit (``undeform``):
the warped solid is watertight whenever the relief finger is. The finger's top (w = H/2) does not move, and
the bend vanishes with its slope above w = BEND_TOP, so every mount's face and holes stay where they are. The
warp's Warp twin is ``kernels.finger_field.finger_warp``; the zero warp is the relief finger exactly, so the
warped space contains the relief space (a warped design with zero warp gives the relief design's labels).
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
WARPED_SPACE_KIND = "warped-heightfield"
"""Name of the warped space (the relief plus a deformation of the whole finger solid)."""

WARP_SIDE = 3
"""Free controls of each side's outward offset along the height (a cubic Bernstein profile whose fourth control,
at the finger's top, is 0)."""
WARP_BEND = 2
"""Free controls of the bend toward the object (a cubic Bernstein profile over [-H/2, BEND_TOP] whose two upper
controls are 0, so the bend and its slope vanish at BEND_TOP)."""
WARP_SIZE = 2 * WARP_SIDE + WARP_BEND
"""Warp values per finger: the -v side's offsets (tip first), the +v side's, the bend's."""
SIDE_RANGE = (-0.005, 0.015)
"""Bounds on each side's outward offset [m]: the pad is 3 to 7 cm wide."""
BEND_RANGE = (0.0, 0.015)
"""Bounds on the bend toward the object [m] (never away: the back face stays in front of the mount plane)."""
BEND_TOP = -0.002
"""Finger-local w [m] above which the finger does not bend (the lower 28 mm of the finger bend; a 'back' mount's
seat covers the upper 31 mm of the back face)."""


@dataclass(frozen=True)
class DesignSpace:
    """Map between a normalised design vector and the control heights of both fingers."""

    mirrored: bool = False
    """If True both fingers share one field (and one warp), else each has its own."""
    warped: bool = False
    """If True each finger's solid is also warped (``deform``): WARP_SIZE more values per finger."""

    @property
    def fingers(self) -> int:
        """Fingers with values of their own: 1 if mirrored, else 2."""
        return 1 if self.mirrored else 2

    @property
    def field_size(self) -> int:
        """Values of the relief (the first ones of a design vector): 25 a finger."""
        return GRID_V * GRID_W * self.fingers

    @property
    def size(self) -> int:
        """Length n of a design vector: the relief's values, then (warped) the warp's."""
        return self.field_size + (WARP_SIZE * self.fingers if self.warped else 0)

    @property
    def neutral(self) -> np.ndarray:
        """The flat finger: every control height 0 and no warp, shape [n], float64."""
        return np.concatenate([np.full(self.field_size, (0.0 - H_MIN) / (H_MAX - H_MIN)),
                               np.tile(_WARP_NEUTRAL, self.fingers if self.warped else 0)])

    def describe(self) -> dict[str, Any]:
        """The space as runs, GEN datasets and models record it (JSON- and TOML-ready)."""
        desc = {"kind": WARPED_SPACE_KIND if self.warped else DESIGN_SPACE_KIND, "grid": [GRID_V, GRID_W],
                "mirrored": self.mirrored, "h_range_m": [H_MIN, H_MAX]}
        if self.warped:
            desc["warp"] = {"side_controls": WARP_SIDE, "bend_controls": WARP_BEND, "side_range_m": list(SIDE_RANGE),
                            "bend_range_m": list(BEND_RANGE), "bend_top_m": BEND_TOP}
        return desc

    @classmethod
    def from_description(cls, desc: Any, source: str = "design space") -> DesignSpace:
        """The space a record describes, refusing one this code does not implement (another kind, grid
        or height range: its design vectors would mean other fingers here)."""
        if not isinstance(desc, dict):
            raise ValueError(f"{source}: expected a table with kind, grid, mirrored and h_range_m, got {desc!r}")
        kind = desc.get("kind")
        if kind not in (DESIGN_SPACE_KIND, WARPED_SPACE_KIND):
            raise ValueError(f"{source}: kind = {kind!r}, but this wgripper implements {DESIGN_SPACE_KIND!r} and "
                             f"{WARPED_SPACE_KIND!r}; the design vectors of another design space do not describe "
                             "these fingers")
        space = cls(mirrored=desc.get("mirrored", False), warped=kind == WARPED_SPACE_KIND)
        if not isinstance(space.mirrored, bool):
            raise ValueError(f"{source}: mirrored must be true or false, got {space.mirrored!r}")
        want = space.describe()
        for key in ("grid", "h_range_m", *(("warp",) if space.warped else ())):
            got = desc.get(key)
            same = (got == want[key] if key == "grid" else _numbers_equal(got, want[key]))
            if not same:
                raise ValueError(f"{source}: {key} = {got!r}, but this wgripper implements {key} = {want[key]!r}; "
                                 "the design vectors of another design space do not describe these fingers")
        return space

    def expand(self, u: Any) -> np.ndarray:
        """Design vector(s) [..., n] as vectors of the two-finger space of the same kind: a mirrored
        design's one field (and warp) is used for both fingers (the same fingers as ``to_control`` and
        ``to_warp`` give)."""
        arr = self.validate(u)
        if not self.mirrored:
            return arr
        f = arr[..., :self.field_size]
        parts = [f, f]
        if self.warped:
            g = arr[..., self.field_size:]
            parts += [g, g]
        return np.concatenate(parts, axis=-1)

    def validate(self, u: Any, name: str = "design") -> np.ndarray:
        """``u`` as a float64 array [n] or [k, n], refusing NaN, out-of-bounds values and wrong lengths."""
        arr = np.asarray(u, dtype=np.float64)
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.size:
            warp = f" + {WARP_SIZE} warp values" if self.warped else ""
            raise ValueError(
                f"{name} must have length {self.size} ({'mirrored' if self.mirrored else 'two'} fingers x "
                f"({GRID_V}x{GRID_W} control points{warp})), got shape {arr.shape}"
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
            c = H_MIN + (H_MAX - H_MIN) * u[..., :self.field_size]
            c = c.reshape(*u.shape[:-1], -1, GRID_V, GRID_W)
            if self.mirrored:
                c = c.expand(*u.shape[:-1], 2, GRID_V, GRID_W)
            return c
        arr = self.validate(u)
        c = (H_MIN + (H_MAX - H_MIN) * arr[..., :self.field_size]).reshape(*arr.shape[:-1], -1, GRID_V, GRID_W)
        if self.mirrored:
            c = np.broadcast_to(c, (*arr.shape[:-1], 2, GRID_V, GRID_W)).copy()
        return c

    def to_warp(self, u: Any) -> Any:
        """Warp values [m] of both fingers, shape [..., 2, WARP_SIZE] (``warp_profiles`` reads them); zeros for
        a space that is not warped. ``u`` is NumPy or torch, shape [..., n]; torch stays torch."""
        if _is_torch(u):
            import torch

            if not self.warped:
                return torch.zeros(*u.shape[:-1], 2, WARP_SIZE, dtype=u.dtype, device=u.device)
            g = u[..., self.field_size:].reshape(*u.shape[:-1], -1, WARP_SIZE)
            g = torch.as_tensor(_WARP_LO, dtype=u.dtype) + torch.as_tensor(_WARP_SPAN, dtype=u.dtype) * g
            return g.expand(*u.shape[:-1], 2, WARP_SIZE) if self.mirrored else g
        arr = self.validate(u)
        if not self.warped:
            return np.zeros((*arr.shape[:-1], 2, WARP_SIZE))
        g = _WARP_LO + _WARP_SPAN * arr[..., self.field_size:].reshape(*arr.shape[:-1], -1, WARP_SIZE)
        if self.mirrored:
            g = np.broadcast_to(g, (*arr.shape[:-1], 2, WARP_SIZE)).copy()
        return g


_WARP_LO = np.array([SIDE_RANGE[0]] * (2 * WARP_SIDE) + [BEND_RANGE[0]] * WARP_BEND)
_WARP_SPAN = np.array([SIDE_RANGE[1] - SIDE_RANGE[0]] * (2 * WARP_SIDE) + [BEND_RANGE[1] - BEND_RANGE[0]] * WARP_BEND)
_WARP_NEUTRAL = (0.0 - _WARP_LO) / _WARP_SPAN
"""Normalised warp values of no warp: 0.25 for a side offset, 0 for the bend."""


def _numbers_equal(got: Any, want: Any) -> bool:
    """Whether a recorded number, list or table equals this code's (to 1e-12)."""
    if isinstance(want, dict):
        return isinstance(got, dict) and got.keys() == want.keys() and all(_numbers_equal(got[k], want[k]) for k in want)
    if isinstance(want, list):
        return (isinstance(got, (list, tuple)) and len(got) == len(want)
                and all(_numbers_equal(a, b) for a, b in zip(got, want)))
    return isinstance(got, (int, float)) and not isinstance(got, bool) and abs(float(got) - want) <= 1e-12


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


def warp_profiles(warp: Any, w: Any) -> tuple[Any, Any, Any, Any, Any, Any]:
    """One finger's warp along its height: (l, r, b, dl/dw, dr/dw, db/dw) at finger-local w [m].

    Args:
        warp: the finger's warp values [m], shape [WARP_SIZE] (``DesignSpace.to_warp(u)[finger]``), NumPy or
            torch: the -v side's outward offsets at the tip, a third and two thirds up, then the +v side's,
            then the bend's two controls (tip first). A batch [..., WARP_SIZE] pairs with w [..., S].
        w: finger-local z [m], any shape (a batch's: [..., S]); clamped to the finger.

    l, r: outward offsets [m] of the sides at v = -W/2 and v = +W/2; b: bend toward the object [m].
    """
    xp = _namespace(warp)
    t = xp.clip(w / FINGER_HEIGHT + 0.5, 0.0, 1.0)
    basis, dbasis = _bernstein(3, t, xp)
    span_b = BEND_TOP + FINGER_HEIGHT / 2
    tb = xp.clip((w + FINGER_HEIGHT / 2) / span_b, 0.0, 1.0)
    bend, dbend = _bernstein(3, tb, xp)
    k = WARP_SIDE

    def control(i):
        return warp[i] if warp.ndim == 1 else warp[..., i][..., None]

    def profile(first, bas, dbas, n, span):
        value = sum(bas[..., i] * control(first + i) for i in range(n))
        slope = sum(dbas[..., i] * control(first + i) for i in range(n)) / span
        return value, slope

    lv, ls = profile(0, basis, dbasis, k, FINGER_HEIGHT)
    rv, rs = profile(k, basis, dbasis, k, FINGER_HEIGHT)
    bv, bs = profile(2 * k, bend, dbend, WARP_BEND, span_b)
    inside = (w + FINGER_HEIGHT / 2 >= 0.0) & (w <= BEND_TOP)  # the clamp's slope is 0 outside
    return lv, rv, bv, ls, rs, bs * inside


def deform(warp: Any, a: Any, v: Any, w: Any) -> tuple[Any, Any, Any]:
    """The warp of finger-local point(s) (a, v, w) [m] of the relief finger: (a', v', w') [m] (module doc)."""
    lv, rv, bv, *_ = warp_profiles(warp, w)
    return a + bv, v * (1.0 + (lv + rv) / FINGER_WIDTH) + (rv - lv) / 2.0, w


def undeform(warp: Any, a: Any, v: Any, w: Any) -> tuple[Any, Any, Any]:
    """The inverse of ``deform``: the relief finger's point (a, v, w) [m] that the warp takes to (a, v, w)."""
    lv, rv, bv, *_ = warp_profiles(warp, w)
    return a - bv, (v - (rv - lv) / 2.0) / (1.0 + (lv + rv) / FINGER_WIDTH), w


def deform_normal(warp: Any, v: Any, w: Any, n: Any) -> Any:
    """The warped solid's outward normal (unnormalised, J^-T n) where the relief finger's normal is n [..., 3]
    (a, v, w components) at reference (v, w); its length is the factor by which the warp shrinks distances
    along the normal (the warped depth is the relief depth over it)."""
    lv, rv, bv, ls, rs, bs = warp_profiles(warp, w)
    xp = _namespace(n)
    m_a = n[..., 0]
    m_v = n[..., 1] / (1.0 + (lv + rv) / FINGER_WIDTH)
    m_w = n[..., 2] - bs * m_a - (v * (ls + rs) / FINGER_WIDTH + (rs - ls) / 2.0) * m_v
    return xp.stack([m_a, m_v, m_w], -1)
