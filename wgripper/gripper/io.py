"""Reading and writing design vectors: JSON files, or the best design of a run directory.

A design file records the protocol version and the design space it was made under
(``wgripper.provenance``); one without them was made under PROTOCOL v1, with the ``mirrored`` flag only.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import provenance
from ..config import PROTOCOL_VERSION
from ..util import write_json
from .design import DesignSpace

BEST_DESIGN = "best_design.json"


def save_design(path: str | Path, u: np.ndarray, space: DesignSpace, **meta) -> None:
    """Write a design vector with its space and the protocol version, atomically."""
    write_json(path, {"design": np.asarray(u, dtype=float).tolist(), "mirrored": space.mirrored,
                      **provenance.record(space), **meta})


def design_protocol_version(spec: str | Path) -> int:
    """The PROTOCOL version a design was made under: the current one for 'neutral' (the flat finger is
    the same under every version), else the ``protocol_version`` of the run's config.toml or of the
    design file (1 where it is not recorded)."""
    if str(spec) == "neutral":
        return PROTOCOL_VERSION
    path = Path(spec)
    if path.is_dir():
        return provenance.run_version(path)
    return provenance.version_of(_read(path), str(path))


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
    data = _read(path)
    if "design_space" in data:
        space = DesignSpace.from_description(data["design_space"], f"design file {path}: design_space")
        if "mirrored" in data and bool(data["mirrored"]) != space.mirrored:
            raise ValueError(f"design file {path}: mirrored = {data['mirrored']!r} contradicts its design_space")
    else:
        space = DesignSpace(mirrored=bool(data.get("mirrored", False)))
    return space.validate(data["design"], f"design in {path}"), space


def _read(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"design file {path} is not valid JSON: {exc}") from exc
    if not isinstance(data, dict) or "design" not in data:
        raise ValueError(f"design file {path}: expected an object with a 'design' list")
    return data
