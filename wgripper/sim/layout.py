"""The one map between (design, object, trial) and the simulation's world index.

Nobody else decodes ``world``: ask a ``WorldLayout``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WorldLayout:
    """Worlds ordered design-major, then object, then trial: world = (design * O + object) * T + trial."""

    design_count: int
    object_count: int
    trial_count: int

    def __post_init__(self) -> None:
        for name in ("design_count", "object_count", "trial_count"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")

    @property
    def world_count(self) -> int:
        """Number of worlds."""
        return self.design_count * self.object_count * self.trial_count

    @property
    def shape(self) -> tuple[int, int, int]:
        """(design_count, object_count, trial_count)."""
        return (self.design_count, self.object_count, self.trial_count)

    def world(self, design: int, obj: int, trial: int) -> int:
        """World index of one (design, object, trial)."""
        return (design * self.object_count + obj) * self.trial_count + trial

    def decode(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(design, object, trial) of every world, each shape [world_count], int32."""
        d, o, t = np.unravel_index(np.arange(self.world_count), self.shape)
        return d.astype(np.int32), o.astype(np.int32), t.astype(np.int32)

    def unflatten(self, per_world: np.ndarray) -> np.ndarray:
        """Reshape a per-world array [world_count, ...] to [design_count, object_count, trial_count, ...]."""
        return per_world.reshape(*self.shape, *per_world.shape[1:])
