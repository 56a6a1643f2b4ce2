"""wgripper: automatic design of parallel-jaw gripper fingers (Alet et al.), on Warp and Newton."""

__version__ = "0.1.0"
