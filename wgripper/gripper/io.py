"""Reading and writing design vectors: JSON files, or the best design of a run directory."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..util import write_json
from .design import DesignSpace

BEST_DESIGN = "best_design.json"


def save_design(path: str | Path, u: np.ndarray, space: DesignSpace, **meta) -> None:
    """Write a design vector with its space, atomically."""
    write_json(path, {"design": np.asarray(u, dtype=float).tolist(), "mirrored": space.mirrored, **meta})


def load_design(spec: str | Path) -> tuple[np.ndarray, DesignSpace]:
    """'neutral', a design JSON file, or a run directory (its best design). Validated."""
    if str(spec) == "neutral":
        space = DesignSpace()
        return space.neutral, space
    path = Path(spec)
    if path.is_dir():
        path = path / BEST_DESIGN
    if not path.is_file():
        raise FileNotFoundError(f"design {spec!s}: expected 'neutral', a design .json file or a run directory with {BEST_DESIGN}")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"design file {path} is not valid JSON: {exc}") from exc
    if not isinstance(data, dict) or "design" not in data:
        raise ValueError(f"design file {path}: expected an object with a 'design' list")
    space = DesignSpace(mirrored=bool(data.get("mirrored", False)))
    return space.validate(data["design"], f"design in {path}"), space
