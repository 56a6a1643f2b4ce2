"""Printable fingers: the simulated field turned into watertight solids with manifold3d, and checked.

Frame of every exported finger, in millimetres (documented in docs/export.md):
    x  the finger's closing direction: +x points at the object (and the other finger);
    y  along the pad's width, so that (x, y, z) is right-handed;
    z  up, toward the palm. z = 0 is the top of the finger body, where a 'top' mount's plate sits (its
       upper face is the mounting face); the fingertip is at z = -60. The neutral inner face is the plane
       x = +10; the back face x = -10 (the mounting face of a 'back' mount). A 'boss' mount is a block on
       the body's top and back whose front face (+x) is the mounting face.
The left finger (at -x in the gripper) maps to the gripper by a translation; the right finger's frame
is the gripper's rotated 180 degrees about z, so its pad coordinate is v = -y.

The finger body is the neutral box whose inner face is the field h(v, w) of ``gripper.design.field``
(the very function the simulation's field table is built from), sampled on a 0.5 mm grid and closed into
a watertight heightfield solid; manifold3d unions it with the mount's plate or boss and cuts the holes.
A design of the warped space takes every vertex of that solid through its warp (``gripper.design.deform``,
the map the simulation uses); the warp is one to one and affine along x, so the solid stays watertight and
its side walls exact, and it leaves the top and the mounts' faces where they are.
How each vendor's frame maps to this one is in ``MOUNTS`` and docs/export.md ("Mounts").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from manifold3d import CrossSection, Manifold, Mesh

from ..gripper.design import (BEND_RANGE, FINGER_HEIGHT, FINGER_THICKNESS, FINGER_WIDTH, H_MAX, SIDE_RANGE, DesignSpace,
                              deform, field, warp_profiles)

MM = 1000.0
BODY_BACK_MM = -FINGER_THICKNESS * MM / 2
INNER_FACE_MM = FINGER_THICKNESS * MM / 2


@dataclass(frozen=True)
class MountPreset:
    """How a finger meets the gripper: the face that lies on the gripper's part, and its holes.

    All lengths in mm, in the finger frame above. Three kinds of face:
    - ``"top"``: a plate on the finger's top (z = 0 to ``thickness``); its upper face z = ``thickness`` lies on
      the gripper's carriage and the holes go through the plate along z.
    - ``"back"``: no plate; the finger's back face x = -10 lies on the vendor's finger and the holes are
      blind, ``thickness`` deep into the body along +x, for screws driven from the vendor's side.
    - ``"boss"``: a block standing on the body's top, ``thickness`` deep along x behind its front face
      x = ``plane`` (which faces +x and lies on the vendor's part, Franka's carrier tongue), over ``outline``
      and down the body's back face to z = ``BOSS_ROOT_MM``; its top edge at the face is chamfered
      ``BOSS_CHAMFER_MM`` (clear of the root fillet of the vendor's part). Below z = ``flange_z`` it widens to
      the body's width, ``BOSS_FLANGE_SETBACK_MM`` behind the face, so that the counterbores keep thick walls.
      The holes go through the block along x, each counterbored (``counterbore``) from the block's back, where
      the screw heads sit; the screws go into the vendor's tapped holes.
    """

    name: str
    description: str
    face: str
    """'top', 'back' or 'boss' (above)."""
    outline: tuple[tuple[float, float], tuple[float, float]]
    """The face's extent [mm]: ((x0, x1), (y0, y1)) of a 'top' plate; ((y0, y1), (z0, z1)) of the region of
    the back face that the vendor's part covers, or of a boss's front face (z0 = 0, the body's top)."""
    thickness: float
    """'top': plate thickness along z [mm]; 'back': depth of the blind holes along +x [mm]; 'boss': the
    block's depth behind its face along -x [mm]."""
    holes: tuple[tuple[float, float], ...]
    """Hole centres [mm] in the face's two coordinates, as in ``outline``."""
    hole_diameters: tuple[float, ...]
    """Diameter of each hole [mm]: 3.4 is an M3 clearance hole, 2.5 the M3 tap drill."""
    reference: str = ""
    """The measured vendor interface this mount reproduces, ``assets/mounts/<reference>.json``; empty: none."""
    verified: bool = False
    """Whether the face and every hole match measured vendor CAD (or, for wgripper's own plate, its
    drawing); tests/export/test_mounts.py measures the exported solid against ``reference``."""
    plane: float = 0.0
    """'boss': x of the front (mounting) face [mm]."""
    counterbore: tuple[float, float] = ()
    """'boss': (diameter, depth) [mm] of the counterbore of every hole, from the block's back."""
    flange_z: float | None = None
    """'boss': below this z [mm] the block is as wide as the body; None: never."""

    def __post_init__(self) -> None:
        if self.face not in ("top", "back", "boss"):
            raise ValueError(f"mount {self.name}: face must be 'top', 'back' or 'boss', got {self.face!r}")
        if len(self.holes) != len(self.hole_diameters):
            raise ValueError(f"mount {self.name}: {len(self.holes)} holes but {len(self.hole_diameters)} diameters")
        if self.face == "boss" and not BODY_BACK_MM < self.plane < 0.0:
            raise ValueError(f"mount {self.name}: a boss's face must lie within the body's back half, "
                             f"{BODY_BACK_MM} < plane < 0, got {self.plane}")

    def boss_back(self) -> float:
        """x of a boss's back face, where the screw heads sit [mm]."""
        return self.plane - self.thickness


BOSS_ROOT_MM = -10.0
"""A boss continues down the body's back face to this z [mm], so that it is joined to the body over 40 x 10 mm
(and not only along the 1.5 mm strip of the body's top that lies behind Franka's tongue face)."""
BOSS_CHAMFER_MM = 0.5
"""Chamfer [mm] on a boss's top front edge: Franka's tongue has a 1 mm fillet at its root, which a 0.5 mm
45-degree chamfer clears by 0.2 mm."""
BOSS_FLANGE_SETBACK_MM = 0.5
"""How far a boss's wide flange stands behind the mounting face [mm], so that only the face meets the vendor."""


MOUNTS: dict[str, MountPreset] = {
    "generic-plate": MountPreset(
        "generic-plate", "wgripper's own plate: 2 x M3 through holes 24 mm apart, 20 mm behind the pad",
        face="top", outline=((-30.0, 10.0), (-20.0, 20.0)), thickness=6.0, holes=((-20.0, -12.0), (-20.0, 12.0)),
        hole_diameters=(3.4, 3.4), verified=True,
    ),
    # assets/mounts/franka-hand.json: the upright tongue of the carrier that moves with Franka's finger, where
    # the stock finger body bolts on (franka_ros 0.2.2's full-resolution leftfinger.STL), in our frame
    # x = 10 - y_v, y = -x_v, z = 20 - z_v. Our boss replaces the stock finger body behind the tongue: its
    # front face x = -8.5 (the tongue face y_v = 18.5) is 21 mm wide, from the body's top (1 mm below the
    # tongue's tip) to the tongue's root fillet; 8 mm deep as the stock body; 2 x M4 through it at y = +-6,
    # z = 8 (the tongue's M4 tapped holes) with the stock body's 4.3 mm holes and 7.3 x 3 mm counterbores
    # from the back. Above z = 11 it is only the tongue's width, to run in the hand housing's 22.98 mm slot.
    "franka-hand": MountPreset(
        "franka-hand", "Franka Hand finger carrier: the boss bolts to the carrier's upright tongue where the stock "
        "finger body did (21 x 15 mm face, measured from Franka's full-resolution CAD mesh), with 2 x M4 socket "
        "screws from the back (4.3 mm holes 12 mm apart, 7.3 mm counterbores 3 mm deep, as the stock finger)",
        face="boss", outline=((-10.5, 10.5), (0.0, 15.0)), thickness=8.0, holes=((-6.0, 8.0), (6.0, 8.0)),
        hole_diameters=(4.3, 4.3), reference="franka-hand", verified=True, plane=-8.5, counterbore=(7.3, 3.0),
        flange_z=11.0,
    ),
    # assets/mounts/robotiq-2f85-pad.json: the 2F-85 inner finger's pad seat (ros-industrial/robotiq's
    # robotiq_arg2f_85_inner_finger.dae), in our frame x = -y_v - 28.9, y = -x_v, z = 13.515 - z_v. The stock
    # pad is held by two M3 screws from the back of the inner finger (3.4 mm holes, 6.5 mm counterbores); here
    # they tap into 2.5 mm holes. The middle 3.0 mm hole is matched with a 3.0 mm one.
    "robotiq-2f85-pad": MountPreset(
        "robotiq-2f85-pad", "Robotiq 2F-85 fingertip position: the finger's back face replaces the pad on the inner "
        "finger's pad seat (14 x 31 mm, measured from Robotiq's CAD mesh); 2 x M3 screws from the inner finger's "
        "back into 2.5 mm tap holes 16 mm apart, and a 3.0 mm hole between them",
        face="back", outline=((-7.0, 7.0), (-31.0, 0.0)), thickness=8.0,
        holes=((0.0, -22.5), (0.0, -14.5), (0.0, -6.5)), hole_diameters=(2.5, 3.0, 2.5),
        reference="robotiq-2f85-pad", verified=True,
    ),
}


def pad_surface_mm(control: np.ndarray, finger: int, resolution_mm: float = 0.5, warp: np.ndarray | None = None):
    """One finger's inner face and back on a grid of its own frame [mm]: (Y, Z, X, X_back), each [ny, nz]. For a
    relief finger Y, Z are the regular pad grid and X_back the plane x = -10; a warped finger (``warp`` [m],
    shape [2, WARP_SIZE]) takes the grid's points through its warp (Y and both X move, Z stays)."""
    Y, Z, X = pad_field_mm(control, finger, resolution_mm)
    back = np.full_like(X, BODY_BACK_MM)
    if warp is None or not np.any(warp[finger]):
        return Y, Z, X, back
    mirror = 1.0 if finger == 0 else -1.0
    v, w = mirror * Y / MM, (Z + FINGER_HEIGHT * MM / 2) / MM
    a, v2, _ = deform(warp[finger], (X - INNER_FACE_MM) / MM, v, w)
    bend = warp_profiles(warp[finger], w)[2]
    return mirror * v2 * MM, Z, INNER_FACE_MM + a * MM, back + bend * MM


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


def heightfield_solid(Y: np.ndarray, Z: np.ndarray, X: np.ndarray, back: float | np.ndarray = BODY_BACK_MM
                      ) -> trimesh.Trimesh:
    """Closed solid between the back x = back (a plane, or a surface on the same grid) and the surface
    x = X(y, z) over a grid (regular, or a warped one whose rows stay ordered)."""
    ny, nz = X.shape
    idx = np.arange(ny * nz).reshape(ny, nz)
    front = np.stack([X.ravel(), Y.ravel(), Z.ravel()], 1)
    rear = np.stack([np.broadcast_to(back, X.shape).ravel(), Y.ravel(), Z.ravel()], 1)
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


def mount_plate(mount: MountPreset) -> Manifold | None:
    """The plate of a 'top' mount, without its holes; None for a 'back' mount (no plate)."""
    if mount.face != "top":
        return None
    (x0, x1), (y0, y1) = mount.outline
    return Manifold.cube((x1 - x0, y1 - y0, mount.thickness)).translate((x0, y0, 0.0))


def mount_boss(mount: MountPreset) -> Manifold | None:
    """The block of a 'boss' mount, without its holes (``MountPreset``); None for other mounts."""
    if mount.face != "boss":
        return None
    (y0, y1), (_, z1) = mount.outline
    x0, x1, c = mount.boss_back(), mount.plane, BOSS_CHAMFER_MM
    # Its profile in (x, z), extruded along y: rotating by 90 degrees about x takes (x, z, w) to (x, -w, z).
    profile = CrossSection([[(x0, BOSS_ROOT_MM), (x1, BOSS_ROOT_MM), (x1, z1), (x1 - c, z1 + c), (x0, z1 + c)]])
    boss = Manifold.extrude(profile, y1 - y0).rotate((90.0, 0.0, 0.0)).translate((0.0, y1, 0.0))
    if mount.flange_z is not None:
        x1f = x1 - BOSS_FLANGE_SETBACK_MM
        boss = boss + Manifold.cube((x1f - x0, FINGER_WIDTH * MM, mount.flange_z - BOSS_ROOT_MM)).translate(
            (x0, -FINGER_WIDTH * MM / 2, BOSS_ROOT_MM))
    return boss


def mount_holes(mount: MountPreset) -> Manifold | None:
    """The mount's holes as one solid to subtract: through the plate along z, blind into the back along +x,
    or through a boss along x with a counterbore from its back."""
    holes = None
    for (a, b), d in zip(mount.holes, mount.hole_diameters):
        if mount.face == "top":
            hole = Manifold.cylinder(mount.thickness * 3, d / 2, d / 2, 32).translate((a, b, -mount.thickness))
        elif mount.face == "boss":  # along +x from 1 mm behind the block to 1 mm in front of its face
            back = mount.boss_back()
            hole = Manifold.cylinder(mount.thickness + 2.0, d / 2, d / 2, 32).rotate((0.0, 90.0, 0.0))
            hole = hole.translate((back - 1.0, a, b))
            if mount.counterbore:
                cd, depth = mount.counterbore
                bore = Manifold.cylinder(depth + 1.0, cd / 2, cd / 2, 48).rotate((0.0, 90.0, 0.0))
                hole = hole + bore.translate((back - 1.0, a, b))
        else:  # along +x from 1 mm behind the back face to ``thickness`` into the body
            hole = Manifold.cylinder(mount.thickness + 1.0, d / 2, d / 2, 32).rotate((0.0, 90.0, 0.0))
            hole = hole.translate((BODY_BACK_MM - 1.0, a, b))
        holes = hole if holes is None else holes + hole
    return holes


def finger_solid(control: np.ndarray, finger: int, mount: MountPreset, resolution_mm: float = 0.5,
                 warp: np.ndarray | None = None) -> trimesh.Trimesh:
    """One finger (0 left, 1 right) with its mount, in mm in the finger frame (``warp``: a warped design's, [m],
    shape [2, WARP_SIZE])."""
    Y, Z, X, back = pad_surface_mm(control, finger, resolution_mm, warp)
    solid = to_manifold(heightfield_solid(Y, Z, X, back))
    plate = mount_plate(mount)
    if plate is not None:
        # A slab 0.25 mm into both the body and the plate, so that the union is one solid and not two that
        # touch on a face. It ends at x = 0, which the pad never comes behind (h >= H_MIN = -10 mm).
        (x0, x1), (y0, y1) = mount.outline
        bx0, bx1 = max(BODY_BACK_MM, x0), min(0.0, x1)
        by0, by1 = max(-FINGER_WIDTH * MM / 2, y0), min(FINGER_WIDTH * MM / 2, y1)
        solid = solid + plate + Manifold.cube((bx1 - bx0, by1 - by0, 0.5)).translate((bx0, by0, -0.25))
    boss = mount_boss(mount)
    if boss is not None:
        solid = solid + boss
    holes = mount_holes(mount)
    if holes is not None:
        solid = solid - holes
    return to_trimesh(solid)


def build_fingers(u: np.ndarray, space: DesignSpace, mount: MountPreset, resolution_mm: float = 0.5):
    """Both finger solids of design ``u``: (left, right, control [2, 5, 5] m); a warped design's warp is
    ``space.to_warp(u)``."""
    control = space.to_control(u)
    warp = space.to_warp(u) if space.warped else None
    return (finger_solid(control, 0, mount, resolution_mm, warp), finger_solid(control, 1, mount, resolution_mm, warp),
            control)


def envelope(mount: MountPreset, warped: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) corners of the design envelope of one finger with this mount [mm]; ``warped``: of the
    warped space, whose sides reach SIDE_RANGE further out and whose tip bends BEND_RANGE further in."""
    side = SIDE_RANGE[1] * MM if warped else 0.0
    lo = np.array([BODY_BACK_MM, -FINGER_WIDTH * MM / 2 - side, -FINGER_HEIGHT * MM])
    hi = np.array([INNER_FACE_MM + (H_MAX + (BEND_RANGE[1] if warped else 0.0)) * MM, FINGER_WIDTH * MM / 2 + side,
                   0.0])
    if mount.face == "top":
        (x0, x1), (y0, y1) = mount.outline
        lo = np.minimum(lo, [x0, y0, 0.0])
        hi = np.maximum(hi, [x1, y1, mount.thickness])
    elif mount.face == "boss":
        (y0, y1), (_, z1) = mount.outline
        lo = np.minimum(lo, [mount.boss_back(), y0, BOSS_ROOT_MM])
        hi = np.maximum(hi, [mount.plane, y1, z1 + BOSS_CHAMFER_MM])
    return lo, hi
