"""Printable fingers: the simulated field turned into watertight solids with manifold3d, and checked.

Frame of every exported finger, in millimetres (documented in docs/export.md):
    x  the finger's closing direction: +x points at the object (and the other finger);
    y  along the pad's width, so that (x, y, z) is right-handed;
    z  up, toward the palm. z = 0 is the mounting face (the top of the finger body); the fingertip is at
       z = -60. The neutral inner face is the plane x = +10; the back face is x = -10.
The left finger (at -x in the gripper) maps to the gripper by a translation; the right finger's frame
is the gripper's rotated 180 degrees about z, so its pad coordinate is v = -y.

The finger body is the neutral box whose inner face is the field h(v, w) of ``gripper.design.field``
(the very function the simulation's field table is built from), sampled on a 0.5 mm grid and closed into
a watertight heightfield solid; manifold3d unions it with the mount and cuts the bolt holes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from manifold3d import Manifold, Mesh

from ..gripper.design import FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, H_MAX, DesignSpace, field

MM = 1000.0
BODY_BACK_MM = -FINGER_THICKNESS * MM / 2
INNER_FACE_MM = FINGER_THICKNESS * MM / 2


@dataclass(frozen=True)
class MountPreset:
    """A mounting plate on top of the finger: a flange behind the finger with through bolt holes.

    All lengths in mm, in the finger frame above.
    """

    name: str
    description: str
    plate_x: tuple[float, float]
    """Plate extent along x [mm] (the flange reaches behind the finger, away from the object)."""
    plate_y: float
    """Plate width along y [mm]."""
    thickness: float
    """Plate thickness along z [mm]."""
    holes: tuple[tuple[float, float], ...]
    """Bolt hole centres (x, y) [mm]."""
    hole_diameter: float
    """Clearance diameter [mm] (3.4 for M3, 4.5 for M4)."""
    verified: bool = False
    """Whether the dimensions were checked against the gripper maker's drawing."""


MOUNTS: dict[str, MountPreset] = {
    "generic-plate": MountPreset(
        "generic-plate", "wgripper's own plate: 2 x M3 through holes 24 mm apart, 20 mm behind the pad",
        plate_x=(-30.0, 10.0), plate_y=40.0, thickness=6.0, holes=((-20.0, -12.0), (-20.0, 12.0)),
        hole_diameter=3.4, verified=True,
    ),
    "franka-hand": MountPreset(
        "franka-hand", "nominal plate for the Franka Hand finger carriage (2 x M3): dimensions not checked "
        "against Franka's drawing; measure your carriage before printing",
        plate_x=(-28.0, 10.0), plate_y=22.0, thickness=6.0, holes=((-18.0, -6.0), (-18.0, 6.0)),
        hole_diameter=3.4,
    ),
    "robotiq-2f85-pad": MountPreset(
        "robotiq-2f85-pad", "nominal plate for a Robotiq 2F-85 fingertip position (2 x M4): dimensions not "
        "checked against Robotiq's drawing; measure before printing",
        plate_x=(-32.0, 10.0), plate_y=27.0, thickness=7.0, holes=((-22.0, -7.5), (-22.0, 7.5)),
        hole_diameter=4.5,
    ),
}


def pad_field_mm(control: np.ndarray, finger: int, resolution_mm: float = 0.5):
    """Inner-face x [mm] of one finger on a (y, z) grid of its own frame; returns (Y, Z, X), each [ny, nz]."""
    ny = int(round(FINGER_WIDTH * MM / resolution_mm)) + 1
    nz = int(round(FINGER_HEIGHT * MM / resolution_mm)) + 1
    y = np.linspace(-FINGER_WIDTH * MM / 2, FINGER_WIDTH * MM / 2, ny)
    z = np.linspace(-FINGER_HEIGHT * MM, 0.0, nz)
    Y, Z = np.meshgrid(y, z, indexing="ij")
    v = (Y if finger == 0 else -Y) / MM
    w = (Z + FINGER_HEIGHT * MM / 2) / MM
    h, _, _ = field(control[finger], v, w)
    return Y, Z, INNER_FACE_MM + h * MM


def heightfield_solid(Y: np.ndarray, Z: np.ndarray, X: np.ndarray, back: float = BODY_BACK_MM) -> trimesh.Trimesh:
    """Closed solid between the plane x = back and the surface x = X(y, z) over a rectangular grid."""
    ny, nz = X.shape
    idx = np.arange(ny * nz).reshape(ny, nz)
    front = np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1)
    rear = np.stack([np.full(ny * nz, back), Y.ravel(), Z.ravel()], 1)
    verts = np.concatenate([front, rear])
    off = ny * nz
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[:-1, 1:].ravel(), idx[1:, 1:].ravel()
    faces = [np.stack([a, b, d], 1), np.stack([a, d, c], 1)]  # front, normal +x
    faces += [np.stack([a, d, b], 1) + off, np.stack([a, c, d], 1) + off]  # back, normal -x
    ring = np.concatenate([idx[:, 0], idx[-1, 1:], idx[-2::-1, -1], idx[0, -2:0:-1]])
    r0, r1 = ring, np.roll(ring, -1)
    faces += [np.stack([r0, r0 + off, r1], 1), np.stack([r1, r0 + off, r1 + off], 1)]
    mesh = trimesh.Trimesh(verts, np.concatenate(faces), process=True)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def to_manifold(mesh: trimesh.Trimesh) -> Manifold:
    m = Manifold(Mesh(vert_properties=np.asarray(mesh.vertices, np.float32), tri_verts=np.asarray(mesh.faces, np.uint32)))
    if m.status().name != "NoError":
        raise ValueError(f"finger body is not a valid manifold: {m.status().name}")
    return m


def to_trimesh(m: Manifold) -> trimesh.Trimesh:
    mesh = m.to_mesh()
    return trimesh.Trimesh(np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts), process=True)


def mount_solid(mount: MountPreset) -> Manifold:
    x0, x1 = mount.plate_x
    plate = Manifold.cube((x1 - x0, mount.plate_y, mount.thickness)).translate((x0, -mount.plate_y / 2, 0.0))
    for hx, hy in mount.holes:
        hole = Manifold.cylinder(mount.thickness * 3, mount.hole_diameter / 2, mount.hole_diameter / 2, 32)
        plate = plate - hole.translate((hx, hy, -mount.thickness))
    return plate


def finger_solid(control: np.ndarray, finger: int, mount: MountPreset, resolution_mm: float = 0.5) -> trimesh.Trimesh:
    """One finger (0 left, 1 right) with its mount, in mm in the finger frame."""
    Y, Z, X = pad_field_mm(control, finger, resolution_mm)
    # Overlap the body 0.5 mm into the plate so the union is one solid, not two touching ones.
    body = to_manifold(heightfield_solid(Y, Z + 0.0, X))
    body = body + Manifold.cube((FINGER_THICKNESS * MM, FINGER_WIDTH * MM, 0.5)).translate(
        (BODY_BACK_MM, -FINGER_WIDTH * MM / 2, -0.25))
    return to_trimesh(body + mount_solid(mount))


def build_fingers(u: np.ndarray, space: DesignSpace, mount: MountPreset, resolution_mm: float = 0.5):
    """Both finger solids of design ``u``: (left, right, control [2, 5, 5] m)."""
    control = space.to_control(u)
    return finger_solid(control, 0, mount, resolution_mm), finger_solid(control, 1, mount, resolution_mm), control


def envelope(mount: MountPreset) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) corners of the design envelope of one finger with this mount [mm]."""
    lo = np.array([min(BODY_BACK_MM, mount.plate_x[0]), -max(FINGER_WIDTH * MM, mount.plate_y) / 2, -FINGER_HEIGHT * MM])
    hi = np.array([max(INNER_FACE_MM + H_MAX * MM, mount.plate_x[1]), max(FINGER_WIDTH * MM, mount.plate_y) / 2,
                   mount.thickness])
    return lo, hi
