"""What an artefact records about how it was made: the protocol version and the design space.

Every design run (``config.toml``, ``summary.json``, ``best_design.json``), GEN dataset (``meta.json``) and
GEN model (``model.json``, ``train_state.pt``) records

    protocol_version   wgripper.config.PROTOCOL_VERSION when it was made (docs/protocol.md)
    design_space       DesignSpace.describe(), e.g. {"kind": "bernstein-heightfield", "grid": [5, 5],
                       "mirrored": false, "h_range_m": [-0.01, 0.025]}
    contact_revision   wgripper.config.CONTACT_REVISION, e.g. "3.5" (recorded, not checked: the
                       revisions within a version are numerics, and a run says which it was made with)

An artefact without ``protocol_version`` was made before versions were recorded, under PROTOCOL v1.
Labels, scores and models of one version are not evidence about another (the contact, the hand and the
placement differ), so resuming, training on, refining or evaluating an artefact of another version is
refused with ``require_current``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .config import CONTACT_REVISION, PROTOCOL_VERSION

UNRECORDED_VERSION = 1
"""Version of an artefact that records none: everything made before versions were recorded was v1."""


def record(space) -> dict[str, Any]:
    """The fields an artefact made now records: {"protocol_version": ..., "design_space": {...},
    "contact_revision": ...}."""
    return {"protocol_version": PROTOCOL_VERSION, "design_space": space.describe(),
            "contact_revision": CONTACT_REVISION}


def version_of(data: Any, source: str) -> int:
    """The ``protocol_version`` recorded in ``data`` (a dict read from JSON or TOML), 1 if absent."""
    if not isinstance(data, dict) or "protocol_version" not in data:
        return UNRECORDED_VERSION
    v = data["protocol_version"]
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise ValueError(f"{source}: protocol_version must be a positive integer, got {v!r}")
    return v


def run_version(run: str | Path) -> int:
    """The protocol version of a design-run directory: its config.toml's, else its best_design.json's."""
    import json

    from .config import read_toml

    run = Path(run)
    if (run / "config.toml").is_file():
        return version_of(read_toml(run / "config.toml"), str(run / "config.toml"))
    if (run / "best_design.json").is_file():
        try:
            data = json.loads((run / "best_design.json").read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{run / 'best_design.json'} is not valid JSON: {exc}") from exc
        return version_of(data, str(run / "best_design.json"))
    return UNRECORDED_VERSION


def run_contact_revision(run: str | Path) -> str | None:
    """The contact revision a design run recorded in its config.toml, None if it records none."""
    from .config import read_toml

    path = Path(run) / "config.toml"
    if not path.is_file():
        return None
    value = read_toml(path).get("contact_revision")
    return None if value is None else str(value)


def require_current(version: int, what: str, todo: str) -> None:
    """Refuse an artefact of another protocol version, naming both versions and what to do instead."""
    if version != PROTOCOL_VERSION:
        raise ValueError(
            f"{what} was made under PROTOCOL v{version}, but this wgripper implements PROTOCOL "
            f"v{PROTOCOL_VERSION} (docs/protocol.md); {todo}"
        )
