"""The automated curriculum of Alet et al., section 3.2: regulate the difficulty d to hold a target success p.

Each generation the population's mean success s at the current d is observed, then

    p <- min(p + p_step, p_max)     if d == D and s >= p                     (raise the target at D)
    p <- max(p - p_step, p_start)   if d == 0 and s <  p                     (back off an unreachable target)
    d <- clip(d + clip(gain * (s - p), -max_step, +max_step), 0, D)          (proportional controller)

Starting from p = 0 the controller raises d whenever anything succeeds, so d climbs to D; from then on
each time the population meets the target at D the target rises, the controller lowers d until the
population succeeds at p again, and the search keeps arriving at D with more success until it cannot
improve. The back-off rule is ours: when success does not fall with d (under PROTOCOL v2 tall boxes
failed the pinch-centre test even without shaking) a raised target can be out of reach at d = 0, and
without it the controller would park d at 0 for the rest of the run. With ``enabled = False`` the difficulty stays at
D (plain ES, the paper's ablation).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CurriculumConfig:
    """Gains and limits of the difficulty controller."""

    enabled: bool = True
    """False: fixed d = target (plain ES)."""
    target: float = 1.0
    """D: the difficulty the design is for [m/s]."""
    start: float = 0.0
    """Initial difficulty [m/s]."""
    gain: float = 1.0
    """Change of d per unit of (success - target success) [m/s]."""
    max_step: float = 0.2
    """Largest change of d in one generation [m/s]."""
    p_start: float = 0.0
    """Initial target success."""
    p_step: float = 0.05
    """Raise of the target success each time it is met at D."""
    p_max: float = 0.95
    """Highest target success."""

    def __post_init__(self) -> None:
        for name in ("target", "gain", "max_step", "p_step"):
            v = getattr(self, name)
            if not v > 0:
                raise ValueError(f"curriculum.{name} must be > 0, got {v!r}")
        if not 0 <= self.start <= self.target:
            raise ValueError(f"curriculum.start must be in [0, target={self.target}], got {self.start!r}")
        if not 0 <= self.p_start <= self.p_max <= 1:
            raise ValueError(f"curriculum needs 0 <= p_start <= p_max <= 1, got {self.p_start}, {self.p_max}")


@dataclass
class CurriculumState:
    """The controller's state: current difficulty and target success."""

    d: float
    p: float

    @classmethod
    def initial(cls, cfg: CurriculumConfig) -> CurriculumState:
        return cls(d=cfg.start if cfg.enabled else cfg.target, p=cfg.p_start)


def update(state: CurriculumState, success: float, cfg: CurriculumConfig) -> CurriculumState:
    """The next generation's (d, p) after observing the population's mean success at state.d."""
    if not cfg.enabled:
        return CurriculumState(d=cfg.target, p=state.p)
    at_target = state.d >= cfg.target - 1e-9
    p = state.p
    if at_target and success >= state.p:
        p = min(state.p + cfg.p_step, cfg.p_max)
    elif state.d <= 1e-9 and success < state.p:
        p = max(state.p - cfg.p_step, cfg.p_start)
    step = max(-cfg.max_step, min(cfg.max_step, cfg.gain * (success - p)))
    d = max(0.0, min(cfg.target, state.d + step))
    return CurriculumState(d=d, p=p)
