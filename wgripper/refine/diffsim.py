"""Short-horizon differentiable simulation: d(slip surrogate) / d(design) through ``wp.Tape``.

A trial is simulated as usual (``TrialSimulator``, no gradient) up to the start of a window, e.g. the
start of the shake (t = 2.0 s); from there ``horizon`` steps are recorded on a ``wp.Tape`` with one
set of arrays per step (states, stick springs, slide, hand), so the adjoint of every kernel sees the
values of its own step: the field tabulation of the design, our contact kernel, Newton's
SemiImplicit integration, the implicit contact step and the force-bounded slide and hand: the one step
function of ``TrialSimulator.step``. The surrogate of failure is the slip,
the mean squared displacement [mm^2] of the object's centre of mass relative to the pinch over the
window, over the worlds that hold the object when the window starts. The gradient is truncated at the
window start (the state there is taken as given): that is what "short horizon" means, and it is also
the reason to use one: with explicit integration and stick-slip friction the adjoint grows with the
horizon (``scripts/gradient_report.py`` measures where it explodes).

``SlipSurrogate`` wraps it as a ``torch.autograd.Function`` of the control heights: the control
tensor is handed to Warp with ``wp.from_torch`` and the gradient comes back with ``wp.to_torch``, no
copies, so the same optimiser can use this gradient or the GEN's.
"""

from __future__ import annotations

import contextlib

import numpy as np
import torch
import warp as wp

from ..config import Preset, get_preset
from ..gripper.design import FINGER_DROP, DesignSpace
from ..sim.scenario import make_scenario
from ..sim.trials import TrialSimulator

WINDOWS = {"close": 0.70, "lift": 1.10, "shake": 2.00}
"""Window starts [s] (kernels.hand_schedule: CLOSE_START, LIFT_START, SHAKE_START)."""


@wp.kernel
def slip_loss(
    q0: wp.array[wp.transform],
    hand0: wp.array[wp.vec3],
    q1: wp.array[wp.transform],
    hand1: wp.array[wp.vec3],
    weight: wp.array[float],
    finger_drop: float,
    loss: wp.array[float],
):
    """loss += weight * |(com1 - pinch1) - (com0 - pinch0)|^2 in mm^2."""
    w = wp.tid()
    drop = wp.vec3(0.0, 0.0, finger_drop)
    r0 = wp.transform_get_translation(q0[w]) - (hand0[w] - drop)
    r1 = wp.transform_get_translation(q1[w]) - (hand1[w] - drop)
    d = (r1 - r0) * 1000.0
    wp.atomic_add(loss, 0, weight[w] * wp.dot(d, d))


class ShortHorizonSim:
    """Trials of one design on fixed (object, pose) scenarios, with a differentiable window."""

    def __init__(self, objects, trials: int, difficulty: float, preset: str | Preset = "design", seed: int = 0,
                 window: str = "shake", horizon: int = 100, device: str | None = None) -> None:
        if window not in WINDOWS:
            raise ValueError(f"window must be one of {sorted(WINDOWS)}, got {window!r}")
        if not isinstance(horizon, int) or horizon < 1:
            raise ValueError(f"horizon must be a positive integer of steps, got {horizon!r}")
        self.preset = get_preset(preset)
        self.objects = list(objects)
        self.trials = trials
        self.scenario = make_scenario(self.objects, trials, self.preset.trial, difficulty, seed)
        self.world_count = len(self.objects) * trials
        self.o_idx = np.repeat(np.arange(len(self.objects)), trials)
        self.t_idx = np.tile(np.arange(trials), len(self.objects))
        self.sim = TrialSimulator(self.world_count, self.preset.sim, device)
        self.dt = self.preset.sim.dt
        self.start_step = int(round(WINDOWS[window] / self.dt))
        self.horizon = horizon
        self.window = window

    def run(self, control: wp.array, with_grad: bool = True, prefix: np.ndarray | None = None,
            warp: wp.array | None = None, warp_prefix: np.ndarray | None = None
            ) -> tuple[float, wp.Tape | None, wp.array]:
        """Slip surrogate of design ``control`` ([1, 2, 5, 5] Warp array, metres); with its tape and loss.

        prefix: control heights [1, 2, 5, 5] to simulate up to the window start with (default: the
        same design). Holding it fixed makes the truncated gradient checkable by finite differences.
        warp: a warped design's warp ([1, 2, WARP_SIZE] Warp array, metres; None: a relief design), taped like
        ``control``; warp_prefix: the warp to simulate up to the window start with (default: ``warp``). At
        exactly zero warp the warp is skipped (``finger_field.warp_at``), and so is its gradient.
        """
        from ..kernels import finger_field as ff
        from ..sim.trials import ContactSums, StepBuffers

        sim = self.sim
        W = self.world_count
        dev = sim.device
        if warp_prefix is None and warp is not None:
            warp_prefix = warp.numpy()
        sim.load(np.zeros(W, dtype=np.int64), self.o_idx, self.t_idx, self.objects,
                 control.numpy() if prefix is None else prefix, self.scenario, self.preset.trial, warp_prefix)
        a = sim.advance(self.start_step)
        cap = sim.point_capacity
        H = self.horizon
        rg = with_grad
        states = [sim.model.state(requires_grad=rg) for _ in range(H + 1)]
        wp.copy(states[0].body_q, sim.states[a].body_q)
        wp.copy(states[0].body_qd, sim.states[a].body_qd)
        buffers = [StepBuffers.zeros(W, cap, sim.finger_sample_count, dev, requires_grad=rg) for _ in range(H + 1)]
        buffers[0].assign(sim.buffers[a])
        sums = [ContactSums.zeros(W, dev, requires_grad=rg) for _ in range(H)]
        # The shake window counts the worlds whose grasp held (the label is set at t = 2.0 s, the window
        # start): the others have nothing to slip from. Earlier windows count every world.
        held = sim.grasp.numpy().astype(bool) if self.window == "shake" else np.ones(W, dtype=bool)
        weight = wp.array((held / max(1, held.sum())).astype(np.float32), dtype=float, device=dev)
        loss = wp.zeros(1, dtype=float, device=dev, requires_grad=rg)
        table = wp.zeros(sim.field_table.shape, dtype=wp.vec3, device=dev, requires_grad=rg)
        tape = wp.Tape() if rg else None
        with tape if rg else contextlib.nullcontext():
            ff.launch_tabulate(control, table)
            sim.place_finger_samples(table, warp)
            for k in range(H):
                # The same step function as the captured forward pass, with one buffer set per step.
                sim.step(states[k], states[k + 1], buffers[k], buffers[k + 1], sums[k], field_table=table,
                         differentiable=True, design_warp=warp)
            wp.launch(slip_loss, dim=W, inputs=[states[0].body_q, buffers[0].hand, states[H].body_q,
                                                buffers[H].hand, weight, FINGER_DROP], outputs=[loss], device=dev)
        self._keep = (states, buffers, sums, table)  # alive for backward
        self.held = int(held.sum())
        return float(loss.numpy()[0]), tape, loss


class SlipSurrogate(torch.autograd.Function):
    """(control [1, 2, 5, 5], warp [1, 2, WARP_SIZE] or None) (torch, metres) -> slip surrogate [mm^2] (torch
    scalar); backward via wp.Tape, to both."""

    @staticmethod
    def forward(ctx, control: torch.Tensor, model: ShortHorizonSim, warp: torch.Tensor | None = None) -> torch.Tensor:
        wp.init()
        ctx.control = wp.from_torch(control.detach().float().contiguous(), dtype=wp.float32, requires_grad=True)
        ctx.warp = (None if warp is None else
                    wp.from_torch(warp.detach().float().contiguous(), dtype=wp.float32, requires_grad=True))
        value, ctx.tape, ctx.loss = model.run(ctx.control, with_grad=True, warp=ctx.warp)
        return torch.tensor(value, dtype=control.dtype)

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor):
        ctx.tape.backward(loss=ctx.loss)
        grad = wp.to_torch(ctx.control.grad).clone() * grad_out
        grad_warp = None if ctx.warp is None else wp.to_torch(ctx.warp.grad).clone() * grad_out
        ctx.tape.zero()
        return grad, None, grad_warp


class DiffSimObjective:
    """Minus the slip surrogate of ``ShortHorizonSim`` as a refinement objective (higher is better)."""

    name = "diffsim"

    def __init__(self, model: ShortHorizonSim, space: DesignSpace | None = None) -> None:
        self.model = model
        self.space = space or DesignSpace()
        if self.space.warped:
            # The kernels' own adjoints in the warp are exact (tests/kernels/test_finger_warp.py), but the
            # objective is discontinuous in the side offsets: a sample that came in through the fingertip keeps the
            # tip's depth up to the finger's side, which the warp moves (tests/refine/test_diffsim.py, an expected
            # failure). A warped design is refused rather than refined along a gradient that misses those jumps.
            raise ValueError("the short-horizon diff-sim objective does not support the warped design space: the "
                             "contact is discontinuous in the warp's side offsets, so its taped gradient misses what "
                             "finite differences see (use the GEN objective, or a relief design)")

    def value_and_grad(self, u: np.ndarray) -> tuple[float, np.ndarray, int]:
        x = torch.tensor(u, dtype=torch.float32, requires_grad=True)
        warp = self.space.to_warp(x[None]) if self.space.warped else None
        slip = SlipSurrogate.apply(self.space.to_control(x[None]), self.model, warp)
        (-slip).backward()
        return -float(slip.detach()), x.grad.numpy().astype(np.float64), self.model.world_count
