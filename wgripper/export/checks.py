"""Printability and fidelity checks run on every export; each returns value, limit, pass and where."""

from __future__ import annotations

import numpy as np
import trimesh
from manifold3d import Manifold

from ..gripper.design import FINGER_HEIGHT, FINGER_WIDTH, H_MIN, field, undeform
from .fingers import INNER_FACE_MM, MM, MountPreset, envelope, pad_surface_mm, to_manifold

MIN_WALL_MM = 1.5
H_MIN_MM = H_MIN * 1000
MAX_DEVIATION_MM = 0.5


class ExportCheckError(ValueError):
    """An exported finger failed a check; the message names the check, the finger and where."""


def _check(value, limit, passed: bool, where=None, **extra) -> dict:
    out = {"value": value, "limit": limit, "pass": bool(passed)}
    if where is not None:
        out["where_mm"] = [round(float(x), 3) for x in where]
    out.update(extra)
    return out


RIM_BAND_MM = 1.0
"""Samples this close to the pad's rim (where the field meets the finger's side walls) are not wall samples."""


def reference_mm(pts: np.ndarray, finger: int, warp: np.ndarray | None = None) -> np.ndarray:
    """Points [k, 3] of a finger's frame [mm] in the relief finger's frame: taken back through the warp of a
    warped design (``warp`` [m], shape [2, WARP_SIZE]); unchanged for a relief finger."""
    if warp is None or not np.any(warp[finger]):
        return pts
    mirror = 1.0 if finger == 0 else -1.0
    a, v, _ = undeform(warp[finger], (pts[:, 0] - INNER_FACE_MM) / MM, mirror * pts[:, 1] / MM,
                       (pts[:, 2] + FINGER_HEIGHT * MM / 2) / MM)
    return np.stack([INNER_FACE_MM + a * MM, mirror * v * MM, pts[:, 2]], 1)


def _near_pad_rim(pts: np.ndarray, finger: int = 0, warp: np.ndarray | None = None) -> np.ndarray:
    """True for points within RIM_BAND_MM of the lines where the pad surface meets the side walls (measured in
    the relief finger's frame for a warped design)."""
    pts = reference_mm(pts, finger, warp)
    half_w = FINGER_WIDTH * MM / 2
    tip = -FINGER_HEIGHT * MM
    in_front = pts[:, 0] > INNER_FACE_MM + H_MIN_MM - RIM_BAND_MM  # where the pad surface can be
    near_side = np.abs(np.abs(pts[:, 1]) - half_w) < RIM_BAND_MM
    near_tip = np.abs(pts[:, 2] - tip) < RIM_BAND_MM
    near_top = np.abs(pts[:, 2]) < RIM_BAND_MM
    return in_front & (near_side | near_tip | near_top)


def rim_angle_deg(control: np.ndarray, finger: int, warp: np.ndarray | None = None) -> float:
    """Sharpest angle [deg] between the pad surface and a side wall or the tip (90 = square edge)."""
    Y, Z, X, _ = pad_surface_mm(control, finger, 0.5, warp)
    dxdy = np.gradient(X, axis=0) / np.gradient(Y, axis=0)
    dxdz = np.gradient(X, Z[0], axis=1)
    # Interior angle at the rim: 90 deg minus the slope angle where the surface rises toward the edge.
    ang = [90 - np.degrees(np.arctan(np.maximum(dxdy[-1], 0))), 90 - np.degrees(np.arctan(np.maximum(-dxdy[0], 0))),
           90 - np.degrees(np.arctan(np.maximum(-dxdz[:, 0], 0)))]
    return float(min(a.min() for a in ang))


def wall_thickness(mesh: trimesh.Trimesh, samples: int = 1500, seed: int = 0, finger: int = 0,
                   warp: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """Smallest wall thickness [mm]: from surface samples, the distance along the inward normal to the
    opposite wall. Returns (thickness, the sample point where it is smallest).

    Only hits on an opposing face (normals within 25 degrees of antiparallel) measure a wall: a ray cast
    just inside an edge where two faces meet at an angle leaves through the neighbouring face after a
    fraction of a millimetre, which measures the edge's sharpness, not a wall. Sharp rims are reported
    separately (``rim_angle_deg``).
    """
    pts, face = trimesh.sample.sample_surface(mesh, samples, seed=seed)
    keep = ~_near_pad_rim(pts, finger, warp)
    pts, face = pts[keep], face[keep]
    normals = mesh.face_normals[face]
    origins = pts - normals * 1e-3
    locs, ray_idx, tri = mesh.ray.intersects_location(origins, -normals, multiple_hits=False)
    opposite = np.einsum("ij,ij->i", mesh.face_normals[tri], normals[ray_idx]) < -0.9
    locs, ray_idx = locs[opposite], ray_idx[opposite]
    if len(ray_idx) == 0:
        return float("inf"), pts[0]
    dist = np.linalg.norm(locs - origins[ray_idx], axis=1)
    k = int(np.argmin(dist))
    return float(dist[k]), pts[ray_idx[k]]


def inner_surface_deviation(mesh: trimesh.Trimesh, control: np.ndarray, finger: int, samples: int = 4000,
                            seed: int = 0, warp: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """Largest |x_mesh - x_field| [mm] over samples of the exported inner (pad) surface (of a warped design,
    in the relief finger's frame: the warp moves the field's x by the bend, and v)."""
    n = mesh.face_normals
    c = reference_mm(mesh.triangles_center, finger, warp)
    pad = (n[:, 0] > 0.3) & (c[:, 0] > INNER_FACE_MM - 10.5) & (c[:, 2] < -0.5) & (np.abs(c[:, 1]) < FINGER_WIDTH * MM / 2)
    if not pad.any():
        return float("inf"), np.zeros(3)
    sub = mesh.submesh([np.nonzero(pad)[0]], append=True)
    pts, _ = trimesh.sample.sample_surface(sub, samples, seed=seed)
    pts = reference_mm(pts, finger, warp)
    v = (pts[:, 1] if finger == 0 else -pts[:, 1]) / MM
    w = (pts[:, 2] + FINGER_HEIGHT * MM / 2) / MM
    h, _, _ = field(control[finger], v, w)
    dev = np.abs(pts[:, 0] - (INNER_FACE_MM + h * MM))
    k = int(np.argmax(dev))
    return float(dev[k]), pts[k]


def closed_pose_overlap(left: trimesh.Trimesh, right: trimesh.Trimesh, control: np.ndarray,
                        warp: np.ndarray | None = None) -> dict:
    """Close the fingers until their inner faces first touch; the solids must then not overlap.

    Returns the gap at first contact (closing travel the protrusions use) and the overlap volume.
    """
    # Along each row of z, the right finger's reach at the left's gripper-frame y (the right finger's frame is turned
    # 180 degrees about z, so its y is the gripper's -y; a warped finger's grid is its own).
    YL, _, XL, _ = pad_surface_mm(control, 0, 0.5, warp)
    YR, _, XR, _ = pad_surface_mm(control, 1, 0.5, warp)
    touch_gap = -np.inf
    for j in range(XL.shape[1]):
        yl, yr = YL[:, j], -YR[::-1, j]
        pl, pr = XL[:, j] - INNER_FACE_MM, XR[::-1, j] - INNER_FACE_MM
        # The sum of two piecewise-linear reaches peaks at a node of one of them: try both fingers' nodes.
        ys = np.concatenate([yl, yr])
        ys = ys[(ys >= max(yl[0], yr[0])) & (ys <= min(yl[-1], yr[-1]))]
        if len(ys):
            touch_gap = max(touch_gap, float((np.interp(ys, yl, pl) + np.interp(ys, yr, pr)).max()))
    gap = max(touch_gap, 0.0) + 0.05
    L = to_manifold(left).translate((-INNER_FACE_MM - gap / 2, 0.0, 0.0))
    R = to_manifold(right).rotate((0.0, 0.0, 180.0)).translate((INNER_FACE_MM + gap / 2, 0.0, 0.0))
    overlap = float((L ^ R).volume())
    return {"touch_gap_mm": touch_gap, "overlap_mm3": overlap}


def run_checks(left: trimesh.Trimesh, right: trimesh.Trimesh, control: np.ndarray, mount: MountPreset,
               warp: np.ndarray | None = None) -> dict:
    """All checks for both fingers: {'left': {...}, 'right': {...}, 'assembly': {...}, 'pass': bool} (``warp``: a
    warped design's [m], shape [2, WARP_SIZE])."""
    lo, hi = envelope(mount, warped=warp is not None)
    report: dict = {}
    for finger, (name, mesh) in enumerate((("left", left), ("right", right))):
        parts = mesh.split(only_watertight=False)
        thick, where_t = wall_thickness(mesh, finger=finger, warp=warp)
        dev, where_d = inner_surface_deviation(mesh, control, finger, warp=warp)
        v = mesh.vertices
        outside = np.maximum(lo - v, 0).max(1) + np.maximum(v - hi, 0).max(1)
        k = int(np.argmax(outside))
        report[name] = {
            "watertight_manifold": _check(bool(mesh.is_watertight and mesh.is_winding_consistent), True,
                                          mesh.is_watertight and mesh.is_winding_consistent and mesh.is_volume),
            "one_body": _check(len(parts), 1, len(parts) == 1),
            "volume_mm3": _check(float(mesh.volume), "> 0", mesh.volume > 0),
            "min_wall_mm": _check(thick, MIN_WALL_MM, thick >= MIN_WALL_MM, where_t, rim_band_mm=RIM_BAND_MM,
                                  sharpest_rim_angle_deg=rim_angle_deg(control, finger, warp)),
            "inside_envelope_mm": _check(float(outside[k]), 1e-3, outside[k] <= 1e-3, v[k],
                                         envelope_mm=[lo.tolist(), hi.tolist()]),
            "inner_surface_deviation_mm": _check(dev, MAX_DEVIATION_MM, dev <= MAX_DEVIATION_MM, where_d),
        }
    closed = closed_pose_overlap(left, right, control, warp)
    report["assembly"] = {
        "closed_overlap_mm3": _check(closed["overlap_mm3"], 1e-2, closed["overlap_mm3"] <= 1e-2,
                                     touch_gap_mm=closed["touch_gap_mm"]),
    }
    report["pass"] = all(c["pass"] for part in ("left", "right", "assembly") for c in report[part].values())
    return report


def failures(report: dict) -> list[str]:
    """Human-readable lines for each failed check."""
    out = []
    for part in ("left", "right", "assembly"):
        for name, c in report[part].items():
            if not c["pass"]:
                where = f" at {c['where_mm']} mm" if "where_mm" in c else ""
                out.append(f"{part} finger: {name} = {c['value']} (limit {c['limit']}){where}")
    return out


__all__ = ["ExportCheckError", "run_checks", "failures", "Manifold"]
