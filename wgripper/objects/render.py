"""Pictures of object sets: a PNG grid of the meshes in their first resting pose."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .datasets import ObjectSet


def render_grid(objects: ObjectSet, path: str | Path, columns: int = 10, max_faces: int = 1500) -> Path:
    """Draw every object (shaded, resting pose 0) in a grid; test-split objects get an orange title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    n = len(objects)
    cols = min(columns, n)
    rows = int(np.ceil(n / cols))
    fig = plt.figure(figsize=(1.6 * cols, 1.7 * rows), dpi=90)
    light = np.array([0.4, -0.5, 0.75])
    light /= np.linalg.norm(light)
    for k, (obj, split) in enumerate(zip(objects.objects, objects.split)):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        v = obj.vertices @ obj.poses[0].T
        v[:, 2] -= v[:, 2].min()
        faces = obj.faces
        if len(faces) > max_faces:
            faces = faces[np.linspace(0, len(faces) - 1, max_faces).astype(int)]
        tri = v[faces]
        nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True) + 1e-12
        shade = 0.35 + 0.65 * np.clip(nrm @ light, 0, 1)
        colour = np.array([0.35, 0.55, 0.85]) if split == "train" else np.array([0.95, 0.6, 0.25])
        ax.add_collection3d(Poly3DCollection(tri, facecolors=shade[:, None] * colour, edgecolor="none"))
        r = np.abs(v).max()
        ax.set_xlim(-r, r)
        ax.set_ylim(-r, r)
        ax.set_zlim(0, 2 * r)
        ax.set_box_aspect((1, 1, 1))
        ax.set_axis_off()
        ax.set_title(obj.name.split("/")[-1], fontsize=6, color="black" if split == "train" else "darkorange")
    fig.suptitle(f"{objects.name}: {n} objects (blue train, orange test)", fontsize=9)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path
