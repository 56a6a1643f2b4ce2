"""Batched grasp trials: designs x objects x trials as worlds of one Newton model.

Newton owns the object bodies (one free rigid body per world: mass, inertia, gravity, integration by
``SolverSemiImplicit``). The design-dependent finger contact and the floor contact are our Warp kernels
(``wgripper.kernels.finger_contact``), which write into Newton's ``state.body_f``; the hand and the
force-bounded, coupled finger slide run in ``wgripper.kernels.hand_schedule``. A new population changes
only per-world arrays, so the model is built once per world count and reused; the whole step sequence
is captured into a graph (on the CPU too) and replayed without Python per step.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
import warp as wp

from ..config import Preset, SimConfig, TrialConfig, get_preset
from ..gripper.design import FINGER_DROP, DesignSpace
from ..objects.mesh import PreparedObject
from .layout import WorldLayout
from .scenario import Scenario, make_scenario

log = logging.getLogger(__name__)

TRIAL_DURATION = 3.0
"""Simulated length of one trial [s]."""
CPU_CHUNK_WORLDS = 64
"""Worlds simulated together on the CPU (larger batches run as consecutive chunks)."""


@dataclass
class TrialResult:
    """Outcome of a batch; per-trial arrays have shape [design_count, object_count, trial_count]."""

    layout: WorldLayout
    grasp: np.ndarray
    """Grasp held at t = 2.0 s, bool."""
    shake: np.ndarray
    """Grasp survived the shake (t = 3.0 s), bool."""
    score: np.ndarray
    """(grasp + shake) / 2, float."""
    final_position: np.ndarray
    """Object centre of mass at the end [m], [..., 3]."""
    final_quat: np.ndarray
    """Object orientation at the end (x, y, z, w), [..., 4]."""
    max_penetration: np.ndarray
    """Deepest contact over the trial [m]."""
    nonfinite: np.ndarray
    """The world produced a non-finite state, bool."""
    scenario: Scenario
    """Initial conditions (shared by all designs), arrays [object_count, trial_count, ...]."""
    wall_time: float = 0.0
    """Seconds spent simulating (excluding set-up)."""
    info: dict = field(default_factory=dict)

    @property
    def trials_per_s(self) -> float:
        return self.layout.world_count / self.wall_time if self.wall_time > 0 else float("nan")

    def summary(self) -> dict:
        """Mean score, grasp and shake over all trials, per design: lists of length design_count."""
        axes = (1, 2)
        return {
            "score": self.score.mean(axis=axes).tolist(),
            "grasp": self.grasp.mean(axis=axes).tolist(),
            "shake": self.shake.mean(axis=axes).tolist(),
        }


class TrialSimulator:
    """A Newton model of ``world_count`` object bodies plus the buffers of our kernels, reused per batch."""

    def __init__(self, world_count: int, sim: SimConfig, device: str | None = None) -> None:
        import newton

        from ..kernels import finger_contact, finger_field, hand_schedule

        self._fc, self._ff, self._hs = finger_contact, finger_field, hand_schedule
        self.world_count = world_count
        self.sim = sim
        self.device = wp.get_device(device)
        builder = newton.ModelBuilder(gravity=(0.0, 0.0, -9.81))
        world = newton.ModelBuilder(gravity=(0.0, 0.0, -9.81))
        # A free body without a joint: SemiImplicit integrates it in maximal coordinates, and no joint
        # kernel runs per step (a free joint would cost ~35% of Newton's step for nothing).
        world.add_link(
            xform=wp.transform((0.0, 0.0, 0.0), wp.quat_identity()), mass=0.1, inertia=wp.mat33(np.eye(3) * 1e-4)
        )
        builder.replicate(world, world_count)
        self.model = builder.finalize(device=self.device)
        self.solver = newton.solvers.SolverSemiImplicit(self.model, angular_damping=sim.angular_damping)
        self.states = (self.model.state(), self.model.state())
        self.control = self.model.control()
        n = world_count
        with wp.ScopedDevice(self.device):
            z = lambda dtype=float: wp.zeros(n, dtype=dtype)  # noqa: E731
            self.world_object, self.world_design = z(int), z(int)
            self.world_mu, self.world_grip, self.world_contact_scale = z(), z(), z()
            self.world_hover_z, self.world_grasp_z, self.world_difficulty = z(), z(), z()
            self.hand_pos, self.hand_vel = z(wp.vec3), z(wp.vec3)
            self.slide, self.slide_vel, self.finger_force = z(), z(), z()
            self.step_index, self.rest_z = z(int), z()
            self.grasp, self.shake, self.nonfinite = z(int), z(int), z(int)
            self.penetration = z()
        self._point_capacity = 0

    # ------------------------------------------------------------------------------------------------------
    def load(
        self,
        world_design: np.ndarray,
        world_object: np.ndarray,
        world_trial: np.ndarray,
        objects: list[PreparedObject],
        control: np.ndarray,
        scenario: Scenario,
        trial: TrialConfig,
    ) -> None:
        """Write one batch's per-world arrays (no model rebuild).

        world_design / world_object / world_trial: indices of each world, shape [world_count], int.
        control: control heights [m] of every design, shape [design_count, 2, 5, 5].
        """
        if len(world_design) != self.world_count:
            raise ValueError(f"simulator holds {self.world_count} worlds, batch has {len(world_design)}")
        d_idx, o_idx, t_idx = world_design, world_object, world_trial
        dev = self.device
        counts = np.array([len(o.points) for o in objects], dtype=np.int32)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int32)
        self.object_point_start = wp.array(starts, dtype=int, device=dev)
        self.object_point_count = wp.array(counts, dtype=int, device=dev)
        self.object_radius = wp.array([o.radius for o in objects], dtype=float, device=dev)
        self.point_position = wp.array(np.concatenate([o.points for o in objects]), dtype=wp.vec3, device=dev)
        self.point_weight = wp.array(np.concatenate([o.point_weight for o in objects]), dtype=float, device=dev)
        self.design_control = wp.array(control.astype(np.float32), dtype=float, device=dev)
        self.field_table = wp.zeros(
            (len(control), 2, self._ff.TABLE_NV, self._ff.TABLE_NW), dtype=wp.vec3, device=dev
        )
        self._ff.launch_tabulate(self.design_control, self.field_table)
        cap = int(counts.max())
        if cap != self._point_capacity:
            self.stick = tuple(wp.zeros((self.world_count, cap, self._fc.STICK_SLOTS), dtype=wp.vec3, device=dev) for _ in range(2))
            self._point_capacity = cap
        else:
            for s in self.stick:
                s.zero_()

        per_trial = lambda a: a[o_idx, t_idx]  # noqa: E731
        mass = per_trial(scenario.mass)
        inertia = np.stack([objects[o].inertia_per_mass for o in o_idx]) * mass[:, None, None]
        m = self.model
        m.body_mass.assign(mass.astype(np.float32))
        m.body_inv_mass.assign((1.0 / mass).astype(np.float32))
        m.body_inertia.assign(inertia.astype(np.float32))
        m.body_inv_inertia.assign(np.linalg.inv(inertia).astype(np.float32))
        m.body_com.zero_()

        q0 = np.concatenate([per_trial(scenario.position), per_trial(scenario.quat)], axis=1).astype(np.float32)
        for s in self.states:
            s.body_q.assign(q0)
            s.body_qd.zero_()
            s.body_f.zero_()
        self.world_object.assign(o_idx)
        self.world_design.assign(d_idx)
        self.world_mu.fill_(trial.mu)
        weight_sum = np.array([float(o.point_weight.sum()) for o in objects])[o_idx]
        self.world_contact_scale.assign(
            np.minimum(1.0, self.sim.max_stiffness_per_mass * mass / weight_sum).astype(np.float32)
        )
        self.world_grip.fill_(trial.grip_force)
        self.world_hover_z.assign(per_trial(scenario.hover_z).astype(np.float32))
        self.world_grasp_z.assign(per_trial(scenario.grasp_z).astype(np.float32))
        self.world_difficulty.assign(per_trial(scenario.difficulty).astype(np.float32))
        hand0 = np.zeros((self.world_count, 3), dtype=np.float32)
        hand0[:, 2] = per_trial(scenario.hover_z)
        self.hand_pos.assign(hand0)
        for a in (self.hand_vel, self.slide, self.slide_vel, self.finger_force, self.step_index, self.rest_z,
                  self.grasp, self.shake, self.nonfinite, self.penetration):
            a.zero_()
        self.trial = trial

    # ------------------------------------------------------------------------------------------------------
    def _step(self, a: int, trial: TrialConfig) -> None:
        """One step from state a to state 1 - a: contact, Newton integration, schedule."""
        sim, fc, hs = self.sim, self._fc, self._hs
        s_in, s_out = self.states[a], self.states[1 - a]
        wp.launch(
            fc.eval_finger_contact,
            dim=fc.contact_launch_dim(self.world_count, self._point_capacity),
            inputs=[
                s_in.body_q, s_in.body_qd, self.world_object, self.world_design, self.world_mu, self.world_contact_scale,
                self.object_point_start, self.object_point_count, self.object_radius,
                self.point_position, self.point_weight, self.field_table,
                self.hand_pos, self.hand_vel, self.slide, self.slide_vel, self.stick[a],
                sim.contact_ke, sim.contact_kd, sim.contact_kt, sim.contact_kt_damp, trial.torsion_length, sim.dt,
            ],
            outputs=[self.stick[1 - a], s_in.body_f, self.finger_force, self.penetration],
            device=self.device,
        )
        self.solver.step(s_in, s_out, self.control, None, sim.dt)
        wp.launch(
            hs.advance_schedule,
            dim=self.world_count,
            inputs=[
                s_out.body_q, self.world_hover_z, self.world_grasp_z, self.world_difficulty, self.world_grip,
                self.finger_force, sim.dt, trial.lift_height, trial.shake_amplitude, trial.max_slide,
                trial.close_time, 2.0 * trial.finger_mass * sim.finger_inertia_scale, sim.drive_kp,
                sim.drive_kd, trial.grasp_margin, trial.shake_radius, FINGER_DROP,
            ],
            outputs=[
                self.step_index, self.slide, self.slide_vel, self.rest_z, self.hand_pos, self.hand_vel,
                self.grasp, self.shake, self.nonfinite, self.finger_force, s_out.body_f,
            ],
            device=self.device,
        )

    def advance(self, steps: int) -> int:
        """Take ``steps`` steps of the loaded batch from its start, without graph capture; returns the index
        (0 or 1) of the state that holds the result."""
        for i in range(steps):
            self._step(i % 2, self.trial)
        return steps % 2

    @property
    def point_capacity(self) -> int:
        """Surface points per world the contact buffers hold (the largest object of the loaded batch)."""
        return self._point_capacity

    def run(self, capture: bool = True, progress=None) -> float:
        """Simulate the loaded batch to the end of the trial; returns wall seconds."""
        steps = int(round(TRIAL_DURATION / self.sim.dt))
        if steps % 2:
            raise ValueError(f"dt={self.sim.dt} gives an odd step count {steps}; choose dt dividing 1.5 ms steps")
        trial = self.trial
        t0 = time.perf_counter()
        if capture:
            # Record the two-step cycle once (state 0 -> 1 -> 0) and replay it.
            self._step(0, trial)
            self._step(1, trial)
            with wp.ScopedCapture(device=self.device, force_module_load=False) as cap:
                self._step(0, trial)
                self._step(1, trial)
            for i in range(steps // 2 - 1):
                wp.capture_launch(cap.graph)
                if progress is not None and i % 50 == 0:
                    progress(2 * (i + 2), steps)
        else:
            self.advance(steps)
        wp.synchronize_device(self.device)
        return time.perf_counter() - t0


_SIMULATORS: dict[tuple, TrialSimulator] = {}


def get_simulator(world_count: int, sim: SimConfig, device: str | None = None) -> TrialSimulator:
    """A cached simulator for this world count, config and device (models are built once)."""
    key = (world_count, sim, str(wp.get_device(device)))
    if key not in _SIMULATORS:
        if len(_SIMULATORS) > 4:
            _SIMULATORS.pop(next(iter(_SIMULATORS)))
        _SIMULATORS[key] = TrialSimulator(world_count, sim, device)
    return _SIMULATORS[key]


def run_trials(
    designs: np.ndarray,
    objects: list[PreparedObject],
    trials: int,
    difficulty: float = 0.0,
    preset: str | Preset = "design",
    *,
    seed: int = 0,
    design_space: DesignSpace | None = None,
    device: str | None = None,
    capture: bool = True,
    scenario: Scenario | None = None,
) -> TrialResult:
    """Run ``designs x objects x trials`` grasp trials as one batch of worlds.

    Args:
        designs: normalised design vectors, shape [design_count, n] (or [n]), values in [0, 1].
        objects: prepared objects (``wgripper.objects``).
        trials: trials per (design, object); trial t of object o has the same pose for every design.
        difficulty: peak shake speed d [m/s] (ignored by presets that fix d per trial, like `bench`).
        preset: a preset name or a ``Preset`` (physics and numerics).
        seed: seed of the trial randomness (poses, yaw, offsets, masses).
        device: Warp device, e.g. "cpu" or "cuda:0".
        scenario: the initial conditions to use instead of drawing them from ``seed`` (arrays of shape
            [len(objects), trials, ...], e.g. a drawn scenario with perturbed poses).
    """
    space = design_space or DesignSpace()
    designs = space.validate(np.atleast_2d(designs), "designs")
    if not objects:
        raise ValueError("objects must not be empty")
    if not isinstance(trials, (int, np.integer)) or trials < 1:
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    if not (np.isfinite(difficulty) and 0.0 <= difficulty <= 10.0):
        raise ValueError(f"difficulty must be in [0, 10] m/s, got {difficulty!r}")
    p = get_preset(preset)
    layout = WorldLayout(len(designs), len(objects), int(trials))
    if scenario is None:
        scenario = make_scenario(objects, layout.trial_count, p.trial, difficulty, seed)
    elif scenario.position.shape != (len(objects), layout.trial_count, 3):
        raise ValueError(f"scenario has shape {scenario.position.shape[:2]}, expected ({len(objects)}, {trials})")
    control = space.to_control(designs)
    d_idx, o_idx, t_idx = layout.decode()
    dev = wp.get_device(device)
    # On the CPU the per-step state of a few hundred worlds no longer fits in cache; consecutive chunks
    # of worlds, each simulated to the end, run ~25% faster than one sweep over all (see docs/benchmarks.md).
    chunk = layout.world_count if dev.is_cuda else min(layout.world_count, CPU_CHUNK_WORLDS)
    out = {k: [] for k in ("q", "grasp", "shake", "nonfinite", "pen")}
    wall = 0.0
    for start in range(0, layout.world_count, chunk):
        sel = slice(start, min(start + chunk, layout.world_count))
        sim = get_simulator(sel.stop - sel.start, p.sim, device)
        sim.load(d_idx[sel], o_idx[sel], t_idx[sel], objects, control, scenario, p.trial)
        wall += sim.run(capture=capture)
        # On the CPU .numpy() is a view of Warp's memory, which the next chunk on this simulator
        # overwrites: copy.
        out["q"].append(sim.states[0].body_q.numpy().copy())
        out["grasp"].append(sim.grasp.numpy().copy())
        out["shake"].append(sim.shake.numpy().copy())
        out["nonfinite"].append(sim.nonfinite.numpy().copy())
        out["pen"].append(sim.penetration.numpy().copy())
    cat = {k: np.concatenate(v) for k, v in out.items()}
    q = cat["q"]
    grasp = layout.unflatten(cat["grasp"].astype(bool))
    shake = layout.unflatten(cat["shake"].astype(bool))
    nonfinite = layout.unflatten(cat["nonfinite"].astype(bool))
    if nonfinite.any():
        log.warning("%d of %d worlds went non-finite; they count as failures", nonfinite.sum(), nonfinite.size)
        grasp &= ~nonfinite
        shake &= ~nonfinite
    return TrialResult(
        layout=layout,
        grasp=grasp,
        shake=shake,
        score=(grasp.astype(float) + shake.astype(float)) / 2.0,
        final_position=layout.unflatten(q[:, :3]),
        final_quat=layout.unflatten(q[:, 3:]),
        max_penetration=layout.unflatten(cat["pen"]),
        nonfinite=nonfinite,
        scenario=scenario,
        wall_time=wall,
        info={"preset": p.name, "difficulty": difficulty, "seed": seed, "device": str(sim.device)},
    )
