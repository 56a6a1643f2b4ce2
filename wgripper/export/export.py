"""Writing a design's fingers to printable files, with the check report and two pictures: ``fingers.png``
(the simulated fields, the paper's Figure 3) and ``solids.png`` (the written solids with their mount, read
back from the files)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..gripper.design import FINGER_HEIGHT, DesignSpace, field, pad_grid
from ..util import atomic_write_bytes, write_json
from .checks import ExportCheckError, failures, run_checks
from .fingers import MOUNTS, build_fingers
from .solids import render_solids

log = logging.getLogger(__name__)

FORMATS = ("stl", "3mf", "glb", "obj", "ply")


def export_design(
    u: np.ndarray,
    space: DesignSpace,
    out: str | Path,
    *,
    formats: tuple[str, ...] = ("stl",),
    mount: str = "generic-plate",
    force: bool = False,
    name: str = "design",
) -> dict:
    """Build, check and write both fingers of design ``u``, ``fingers.png`` and ``solids.png``; returns the
    check report.

    A failed check raises ExportCheckError naming the check and where, unless ``force``; the report
    (checks.json) is written either way so the failure can be inspected.
    """
    u = space.validate(u, "design")
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise ValueError(f"unknown format(s) {bad}; expected some of {FORMATS}")
    if mount not in MOUNTS:
        raise ValueError(f"unknown mount {mount!r}; expected one of {sorted(MOUNTS)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    m = MOUNTS[mount]
    left, right, control = build_fingers(u, space, m)
    warp = space.to_warp(u) if space.warped else None
    report = run_checks(left, right, control, m, warp)
    report.update({"design": u.tolist(), "mirrored": space.mirrored, "design_space": space.describe(), "mount": m.name,
                   "mount_description": m.description, "mount_verified": m.verified, "mount_face": m.face,
                   "mount_reference": m.reference, "units": "mm",
                   "frame": "x: closing direction (toward the object), y: pad width, z: up; z=0 top of the body; "
                            "mounting face: the plate's top (mount_face 'top'), the back face x=-10 ('back') or a boss's "
                            "front face ('boss')"})
    write_json(out / "checks.json", report)
    if not report["pass"] and not force:
        raise ExportCheckError("export checks failed (see " + str(out / "checks.json") + "):\n  " + "\n  ".join(failures(report)))
    for fmt in formats:
        for side, mesh in (("left", left), ("right", right)):
            atomic_write_bytes(out / f"{name}_{side}.{fmt}", mesh.export(file_type=fmt))
    render_comparison(control, space, out / "fingers.png", warp)
    render_solids(out, out / "solids.png", name=name,
                  title=f"{name}: exported solids with the {m.name} mount, read back from the files (mm)")
    return report


def render_comparison(control: np.ndarray, space: DesignSpace, path: str | Path, warp: np.ndarray | None = None
                      ) -> Path:
    """The paper's Figure 3: neutral and designed fingers side by side from two views, and h in colour. A warped
    design (``warp`` [m], [2, WARP_SIZE]) is drawn warped: its inner face and back where the warp puts them, its
    outline in the difference map."""
    from .fingers import MM, pad_surface_mm

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    V, W = pad_grid(0.001)
    neutral = space.to_control(space.neutral)
    fig = plt.figure(figsize=(11, 6.2), dpi=100)
    titles = ("left", "right")
    for finger in range(2):
        h = field(control[finger], V, W)[0] * 1000
        h0 = field(neutral[finger], V, W)[0] * 1000
        # The drawn surfaces: in the finger's own (v, w) coordinates, x = 10 + h; a warped finger's where its warp
        # puts them (pad_surface_mm's grid is in the exported frame, whose y is -v for the right finger).
        mirror = 1.0 if finger == 0 else -1.0
        Yd, Zd, Xd, Bd = pad_surface_mm(control, finger, 1.0, warp)
        Vd, Wd = mirror * Yd, Zd + FINGER_HEIGHT * MM / 2
        for col, (hh, label) in enumerate(((h0, "neutral"), (h, "designed"))):
            ax = fig.add_subplot(2, 4, finger * 4 + col + 1, projection="3d")
            if label == "designed":
                ax.plot_surface(Vd, Wd, Xd, cmap="viridis", vmin=-10, vmax=40, linewidth=0)
                ax.plot_surface(Vd, Wd, Bd, color="0.7", linewidth=0, alpha=0.5)
            else:
                ax.plot_surface(V * 1000, W * 1000, 10 + hh, cmap="viridis", vmin=-10, vmax=40, linewidth=0)
                ax.plot_surface(V * 1000, W * 1000, np.full_like(hh, -10.0), color="0.7", linewidth=0, alpha=0.5)
            ax.set_title(f"{titles[finger]} {label}: 3/4 view", fontsize=8)
            ax.view_init(elev=20, azim=-60)
            ax.set_xlabel("y [mm]", fontsize=6)
            ax.set_ylabel("z [mm]", fontsize=6)
            ax.set_zlabel("x [mm]", fontsize=6)
            ax.tick_params(labelsize=5)
        ax = fig.add_subplot(2, 4, finger * 4 + 3)
        ax.plot(Xd[Xd.shape[0] // 2], Wd[0], label="designed, pad centre line")
        ax.plot(10 + h0[h.shape[0] // 2], W[0] * 1000, "--", label="neutral")
        ax.set_title(f"{titles[finger]}: side view (profile at y = 0)", fontsize=8)
        ax.set_xlabel("inner face x [mm]", fontsize=7)
        ax.set_ylabel("finger-local z [mm]", fontsize=7)
        ax.legend(fontsize=6)
        ax.tick_params(labelsize=6)
        ax = fig.add_subplot(2, 4, finger * 4 + 4)
        im = ax.imshow((h - h0).T, origin="lower", extent=(-20, 20, -30, 30), cmap="RdBu_r", vmin=-25, vmax=25)
        if warp is not None:  # the warped pad's outline over the relief map (the map itself is in v, w)
            ax.plot(Vd[0], Wd[0], "k-", lw=0.8)
            ax.plot(Vd[-1], Wd[-1], "k-", lw=0.8)
            ax.set_xlim(-40, 40)
        ax.set_title(f"{titles[finger]}: relief designed - neutral [mm]" + (", warped outline" if warp is not None else ""),
                     fontsize=8)
        ax.set_xlabel("y [mm]", fontsize=7)
        ax.set_ylabel("z [mm]", fontsize=7)
        ax.tick_params(labelsize=6)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


__all__ = ["ExportCheckError", "FORMATS", "export_design", "render_comparison"]
