"""The automated curriculum of Alet et al., section 3.2: regulate the difficulty d to hold a target success p.

Each generation the population's mean success s at the current d is observed, then

    p <- min(p + p_step, p_max)     if d == D and s >= p                     (raise the target at D)
    p <- max(p - p_step, p_start)   if d == 0 and s <  p                     (back off an unreachable target)
    p <- max(p - p_step, p_start)   if d < D for p_patience generations      (a target D cannot reach)
    d <- clip(d + clip(gain * (s - p), -max_step, +max_step), 0, D)          (proportional controller)

Starting from p = 0 the controller raises d whenever anything succeeds, so d climbs to D; from then on
each time the population meets the target at D the target rises, the controller lowers d until the
population succeeds at p again, and the search keeps arriving at D with more success until it cannot
improve. The two back-off rules are ours. When success does not fall with d (under PROTOCOL v2 tall boxes
failed the pinch-centre test even without shaking) a raised target can be out of reach at d = 0, and
without the first rule the controller would park d at 0 for the rest of the run. The second is the paper's "until,
at some point, we cannot increase it further": the target rises by p_step each generation it is met at D, so it
overshoots what the search can reach at D, and the controller then holds d where success is p, below D. Measured
under contact v3.5 (adversarial, seed 0, before the rule): p reached 0.90 at generation 24, and the remaining 56 of
80 generations ran at d = 0.58-0.95, never at D again, searching for a gentler shake than the design is for. So
a target that has kept d below D for p_patience generations is lowered a step, and the search returns to D with
the highest success it can hold there. With ``enabled = False`` the difficulty stays at D (plain ES, the paper's
ablation).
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
    p_patience: int = 5
    """Generations in a row below D after which the target success is lowered by p_step (0: never, the
    controller before 2026-12-24)."""
    judge_at_target: bool = True
    """Below D, the CMA mean challenges the incumbent on the generation's objects and poses shaken at D
    (False: at d, as before 2026-12-24)."""

    def __post_init__(self) -> None:
        for name in ("target", "gain", "max_step", "p_step"):
            v = getattr(self, name)
            if not v > 0:
                raise ValueError(f"curriculum.{name} must be > 0, got {v!r}")
        if not 0 <= self.start <= self.target:
            raise ValueError(f"curriculum.start must be in [0, target={self.target}], got {self.start!r}")
        if not 0 <= self.p_start <= self.p_max <= 1:
            raise ValueError(f"curriculum needs 0 <= p_start <= p_max <= 1, got {self.p_start}, {self.p_max}")
        if not (isinstance(self.p_patience, int) and not isinstance(self.p_patience, bool) and self.p_patience >= 0):
            raise ValueError(f"curriculum.p_patience must be an integer >= 0, got {self.p_patience!r}")


BEFORE_2026_12_24 = {"p_patience": 0, "judge_at_target": False}
"""The fields' values for a run recorded before they existed: its config.toml lacks them."""


@dataclass
class CurriculumState:
    """The controller's state: current difficulty, target success, and generations in a row spent below D."""

    d: float
    p: float
    below: int = 0

    @classmethod
    def initial(cls, cfg: CurriculumConfig) -> CurriculumState:
        return cls(d=cfg.start if cfg.enabled else cfg.target, p=cfg.p_start)


def update(state: CurriculumState, success: float, cfg: CurriculumConfig) -> CurriculumState:
    """The next generation's (d, p) after observing the population's mean success at state.d."""
    if not cfg.enabled:
        return CurriculumState(d=cfg.target, p=state.p)
    at_target = state.d >= cfg.target - 1e-9
    below = 0 if at_target else state.below + 1
    p = state.p
    if at_target and success >= state.p:
        p = min(state.p + cfg.p_step, cfg.p_max)
    elif state.d <= 1e-9 and success < state.p:
        p = max(state.p - cfg.p_step, cfg.p_start)
    elif cfg.p_patience and below >= cfg.p_patience and state.p > cfg.p_start:
        p, below = max(state.p - cfg.p_step, cfg.p_start), 0
    step = max(-cfg.max_step, min(cfg.max_step, cfg.gain * (success - p)))
    d = max(0.0, min(cfg.target, state.d + step))
    return CurriculumState(d=d, p=p, below=below)
