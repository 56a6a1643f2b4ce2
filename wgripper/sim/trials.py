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
from ..gripper.design import FINGER_DROP, WARP_SIZE, DesignSpace
from ..objects.mesh import PreparedObject
from .geometry import (chunk_spheres, chunked_samples, edge_chunks, edge_mask, finger_edge_kinds, finger_reach,
                       finger_half_width, finger_template, object_edge_mask, object_edges, object_sdf,
                       slide_limit)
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
    """Deepest finger or palm contact over the trial [m]."""
    hold_penetration: np.ndarray
    """Deepest finger or palm contact during the hold, 1.85-2.0 s [m] (docs/protocol.md, "Contact")."""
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


@dataclass
class StepBuffers:
    """The per-world state our kernels carry from step to step, besides Newton's ``State``.

    The captured forward pass alternates two sets; the taped path (``wgripper.refine.diffsim``) uses one
    set per step, so the adjoint of every kernel sees its own step's values.
    """

    step: wp.array
    """Steps taken, shape [world_count], int."""
    slide: wp.array
    """Each finger's travel toward the centre [m], shape [world_count]."""
    slide_vel: wp.array
    """Slide velocity [m/s], shape [world_count]."""
    hand: wp.array
    """Palm centre [m], shape [world_count], vec3."""
    hand_vel: wp.array
    """Palm velocity [m/s], shape [world_count], vec3."""
    stick: wp.array
    """Tangential stick displacement [m] per (world, sample, pair), shape [world_count, capacity, 4], vec3."""
    twist: wp.array
    """Torsional twist [rad] per (world, sample, pair), shape [world_count, capacity, 4]."""
    finger_stick: wp.array
    """Stick displacement [m] per (world, finger, finger-surface sample), shape [world_count, 2, S], vec3."""
    finger_twist: wp.array
    """Torsional twist [rad] per (world, finger, finger-surface sample), shape [world_count, 2, S]."""
    stamp: wp.array
    """Step at which each object sample's stick was last written, shape [world_count, capacity], int."""
    finger_stamp: wp.array
    """The same per finger-surface sample, shape [world_count, 2, S], int."""
    face: wp.array
    """The finger face each object sample is inside of, per (world, sample, finger) (``finger_contact.
    FACE_*``, -1 none), shape [world_count, capacity, 2], int: a contact keeps the face it came in through."""

    finger_entry_n: wp.array
    """The object's outward normal (object frame) where each finger-surface sample entered it, kept while
    it stays inside (``finger_contact.finger_push``), shape [world_count, 2, S], vec3."""
    finger_entry_p: wp.array
    """The surface point (object frame) [m] where it entered, the same shape."""
    cone: wp.array
    """Each touching pair's normal force [N] as the implicit step resolved it at the previous step, the
    bound of its friction (``finger_contact.pair_force``), shape [world_count, NORMAL_SLOTS]."""

    FIELDS = ("step", "slide", "slide_vel", "hand", "hand_vel", "stick", "twist", "finger_stick", "finger_twist",
              "stamp", "finger_stamp", "face", "finger_entry_n", "finger_entry_p", "cone")
    UNSET = {"stamp": -2, "finger_stamp": -2, "face": -1}
    """Start values of the fields that do not start at zero: stamps older than any step, no face."""

    @staticmethod
    def zeros(world_count: int, capacity: int, finger_samples: int, device, requires_grad: bool = False
              ) -> StepBuffers:
        from ..kernels.finger_contact import NORMAL_SLOTS, PAIRS

        def z(shape, dtype=float):
            return wp.zeros(shape, dtype=dtype, device=device, requires_grad=requires_grad)

        n = world_count
        return StepBuffers(
            step=wp.zeros(n, dtype=int, device=device), slide=z(n), slide_vel=z(n), hand=z(n, wp.vec3),
            hand_vel=z(n, wp.vec3), stick=z((n, capacity, PAIRS), wp.vec3), twist=z((n, capacity, PAIRS)),
            finger_stick=z((n, 2, finger_samples), wp.vec3), finger_twist=z((n, 2, finger_samples)),
            stamp=wp.full((n, capacity), StepBuffers.UNSET["stamp"], dtype=int, device=device),
            finger_stamp=wp.full((n, 2, finger_samples), StepBuffers.UNSET["finger_stamp"], dtype=int, device=device),
            face=wp.full((n, capacity, 2), StepBuffers.UNSET["face"], dtype=int, device=device),
            finger_entry_n=wp.zeros((n, 2, finger_samples), dtype=wp.vec3, device=device),
            finger_entry_p=wp.zeros((n, 2, finger_samples), dtype=wp.vec3, device=device),
            cone=z((n, NORMAL_SLOTS)),
        )

    def assign(self, other: StepBuffers) -> None:
        """Copy ``other``'s values into these arrays."""
        for name in self.FIELDS:
            wp.copy(getattr(self, name), getattr(other, name))


@dataclass
class ContactSums:
    """Per-step accumulators of the contact kernels, zeroed at the start of every step."""

    wrench: wp.array
    """Contact wrench on the object (force [N], torque [N m]), shape [world_count], spatial_vector."""
    finger_force: wp.array
    """Contact force on the coupled slide [N], shape [world_count]."""
    hand_force: wp.array
    """Contact force on fingers and palm [N], shape [world_count], vec3."""
    implicit_mat: wp.array
    """Implicit-step blocks (linear, linear-angular, angular) [kg, kg m, kg m^2], shape [world_count, 3], mat33."""
    implicit_vec: wp.array
    """Implicit-step slide couplings (linear, angular), shape [world_count, 2], vec3."""
    implicit_slide: wp.array
    """Implicit-step slide weight [kg], shape [world_count]."""
    hand_implicit: wp.array
    """Implicit weight of the hand per axis [kg], shape [world_count], vec3."""
    slide_dv: wp.array
    """The slide's velocity change over the step [m/s], shape [world_count]."""
    normal: wp.array
    """Each touching pair's explicit normal force [N] and the slide part of its implicit row [N s/m]
    (``finger_contact.add_normal``), shape [world_count, NORMAL_SLOTS], vec2."""
    normal_row: wp.array
    """The object part of each pair's implicit normal row [N s/m, N s], shape [world_count,
    NORMAL_SLOTS], spatial_vector."""
    floor_mat: wp.array
    """The floor's share of ``implicit_mat``, shape [world_count, 3], mat33."""
    floor_wrench: wp.array
    """The floor's share of ``wrench``, shape [world_count], spatial_vector."""
    pair_sum: wp.array
    """Taped path: S_p of the object samples' pairs (left, right, floor, palm) [m], shape [world_count], vec4."""
    finger_sum: wp.array
    """Taped path: S_p of each finger's surface samples [m], shape [world_count, 2]."""
    pair_patch: wp.array
    """Taped path: patch moments of the object samples' pairs (``finger_contact.patch_moment``), shape
    [world_count, 4], vec4."""
    finger_patch: wp.array
    """Taped path: patch moments of each finger's surface samples, shape [world_count, 2], vec4."""

    @staticmethod
    def zeros(world_count: int, device, requires_grad: bool = False) -> ContactSums:
        from ..kernels.finger_contact import NORMAL_SLOTS

        def z(dtype, shape=world_count):
            return wp.zeros(shape, dtype=dtype, device=device, requires_grad=requires_grad)

        n = world_count
        return ContactSums(
            z(wp.spatial_vector), z(float), z(wp.vec3), z(wp.mat33, (n, 3)), z(wp.vec3, (n, 2)),
            z(float), z(wp.vec3), z(float), z(wp.vec2, (n, NORMAL_SLOTS)), z(wp.spatial_vector, (n, NORMAL_SLOTS)),
            z(wp.mat33, (n, 3)), z(wp.spatial_vector), z(wp.vec4), z(float, (n, 2)), z(wp.vec4, (n, 4)), z(wp.vec4, (n, 2)),
        )


class TrialSimulator:
    """A Newton model of ``world_count`` object bodies plus the buffers of our kernels, reused per batch."""

    def __init__(self, world_count: int, sim: SimConfig, device: str | None = None) -> None:
        import newton

        from ..kernels import contact_solve, finger_contact, finger_field, finger_surface, hand_schedule

        self._fc, self._ff, self._hs, self._cs = finger_contact, finger_field, hand_schedule, contact_solve
        self._fs = finger_surface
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
            self.world_mu, self.world_grip = z(), z()
            self.world_stiffness, self.world_damping, self.world_slide_limit = z(), z(), z()
            self.world_finger_reach, self.world_finger_half_width = z(), z()
            self.world_hover_z, self.world_grasp_z, self.world_difficulty = z(), z(), z()
            self.rest_z, self.grip_offset, self.grip_quat, self.turn_dot = z(), z(wp.vec3), z(wp.quat), z()
            self.grasp, self.shake, self.nonfinite = z(int), z(int), z(int)
            self.penetration, self.hold_penetration = z(), z()
        self.sums = ContactSums.zeros(n, self.device)
        face, param, area = finger_template(finger_contact.FINGER_TILE, finger_contact.FINGER_GROUP,
                                            self.sim.finger_sample_spacing)
        self.finger_template = (
            wp.array(face, dtype=int, device=self.device),
            wp.array(param.astype(np.float32), dtype=wp.vec2, device=self.device),
            wp.array(area.astype(np.float32), dtype=float, device=self.device),
        )
        kinds = finger_edge_kinds(face, param)
        self.finger_template_edge = wp.array(kinds, dtype=int, device=self.device)
        self.finger_edge_samples = wp.array(np.flatnonzero(kinds).astype(np.int32), dtype=int, device=self.device)
        # Which tiles and groups of the template hold an edge sample: only they get the crossings' culling margin.
        tile_edge = (kinds.reshape(-1, finger_contact.FINGER_TILE) != 0).any(1)
        self.finger_tile_edge = wp.array(tile_edge.astype(np.int32), dtype=int, device=self.device)
        self.finger_group_edge = wp.array(tile_edge.reshape(-1, finger_contact.FINGER_GROUP).any(1).astype(np.int32),
                                          dtype=int, device=self.device)
        self.finger_sample_count = len(face)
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
        warp: np.ndarray | None = None,
    ) -> None:
        """Write one batch's per-world arrays (no model rebuild).

        world_design / world_object / world_trial: indices of each world, shape [world_count], int.
        control: control heights [m] of every design, shape [design_count, 2, 5, 5].
        warp: warp values [m] of every design (``DesignSpace.to_warp``), shape [design_count, 2, WARP_SIZE], or
            None for relief fingers (the kernels then skip the warp).
        """
        if len(world_design) != self.world_count:
            raise ValueError(f"simulator holds {self.world_count} worlds, batch has {len(world_design)}")
        d_idx, o_idx, t_idx = world_design, world_object, world_trial
        dev = self.device
        chunk = self._fc.POINTS_PER_THREAD
        parts = [chunked_samples(o, chunk) for o in objects]
        counts = np.array([len(p[0]) for p in parts], dtype=np.int32)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int32)
        chunks = np.array([len(p[3]) for p in parts], dtype=np.int32)
        chunk_starts = np.concatenate([[0], np.cumsum(chunks)[:-1]]).astype(np.int32)
        cat = lambda k, dtype: wp.array(np.concatenate([p[k] for p in parts]).astype(np.float32), dtype=dtype, device=dev)  # noqa: E731
        self.object_point_start = wp.array(starts, dtype=int, device=dev)
        self.object_point_count = wp.array(counts, dtype=int, device=dev)
        self.object_chunk_start = wp.array(chunk_starts, dtype=int, device=dev)
        self.object_radius = wp.array(np.array([o.radius for o in objects], dtype=np.float32), dtype=float, device=dev)
        self.point_position, self.point_weight, self.point_normal = cat(0, wp.vec3), cat(1, float), cat(2, wp.vec3)
        self.chunk_center, self.chunk_radius = cat(3, wp.vec3), cat(4, float)
        self.chunk_feature = wp.array(np.concatenate([p[5] for p in parts]), dtype=int, device=dev)
        self.design_control = wp.array(control.astype(np.float32), dtype=float, device=dev)
        self.field_table = wp.zeros(
            (len(control), 2, self._ff.TABLE_NV, self._ff.TABLE_NW), dtype=wp.vec3, device=dev
        )
        self._ff.launch_tabulate(self.design_control, self.field_table)
        if warp is not None and np.shape(warp) != (len(control), 2, WARP_SIZE):
            raise ValueError(f"warp must have shape ({len(control)}, 2, {WARP_SIZE}) [m], got {np.shape(warp)}")
        self.design_warp = wp.array(np.zeros((0, 2, WARP_SIZE)) if warp is None else warp, dtype=float, device=dev)
        self.place_finger_samples(self.field_table)
        # Bounding spheres of the finger samples' tiles and groups (finger frame) for culling; no gradient.
        pts = self.finger_sample.numpy()
        shape = (len(control), 2, -1)

        def spheres(size: int) -> tuple[wp.array, wp.array]:
            runs = [chunk_spheres(pts[d, f], size) for d in range(len(control)) for f in range(2)]
            return (wp.array(np.stack([c for c, _ in runs]).reshape(*shape, 3).astype(np.float32), dtype=wp.vec3,
                             device=dev),
                    wp.array(np.stack([r for _, r in runs]).reshape(shape).astype(np.float32), dtype=float, device=dev))

        self.finger_chunk_center, self.finger_chunk_radius = spheres(self._fc.FINGER_TILE)
        self.finger_group_center, self.finger_group_radius = spheres(self._fc.FINGER_TILE * self._fc.FINGER_GROUP)
        # The objects' convex sharp edges, for the edge-crossing contact (none when it is off).
        edges = [object_edges(o) if self.sim.edge_crossings else tuple(np.zeros((0, 3)) for _ in range(4))
                 for o in objects]
        e_start, e_count, *e_arrays, e_centre, e_radius = edge_chunks(edges, self._fc.EDGE_CHUNK)
        self.object_edge_start = wp.array(e_start, dtype=int, device=dev)
        self.object_edge_count = wp.array(e_count, dtype=int, device=dev)
        self.edge_a, self.edge_b, self.edge_n1, self.edge_n2 = (
            wp.array(x.astype(np.float32), dtype=wp.vec3, device=dev) for x in e_arrays)
        self.edge_chunk_center = wp.array(e_centre.astype(np.float32), dtype=wp.vec3, device=dev)
        self.edge_chunk_radius = wp.array(e_radius.astype(np.float32), dtype=float, device=dev)
        masks = [object_edge_mask(o, self._fc.EDGE_REACH) if self.sim.edge_crossings else edge_mask(e, 0.0)
                 for o, e in zip(objects, edges)]
        m_sizes = np.array([len(m[3]) for m in masks])
        self.edge_mask_origin = wp.array(np.array([[*m[0], m[1]] for m in masks], np.float32), dtype=wp.vec4,
                                         device=dev)
        self.edge_mask_dims = wp.array(np.stack([m[2] for m in masks]).astype(np.int32), dtype=wp.vec3i, device=dev)
        self.edge_mask_start = wp.array(np.concatenate([[0], np.cumsum(m_sizes)[:-1]]).astype(np.int32), dtype=int,
                                        device=dev)
        self.edge_mask = wp.array(np.concatenate([m[3] for m in masks]).astype(np.int32), dtype=int, device=dev)
        sdfs = [object_sdf(o, cells=self.sim.sdf_cells, spacing=self.sim.sdf_spacing) for o in objects]
        sizes = np.array([len(g[3]) for g in sdfs])
        self.object_sdf_start = wp.array(np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int32), dtype=int,
                                         device=dev)
        self.object_sdf_origin = wp.array(np.stack([g[0] for g in sdfs]), dtype=wp.vec3, device=dev)
        self.object_sdf_spacing = wp.array(np.array([g[1] for g in sdfs], dtype=np.float32), dtype=float, device=dev)
        self.object_sdf_dims = wp.array(np.stack([g[2] for g in sdfs]).astype(np.int32), dtype=wp.vec3i, device=dev)
        self.sdf = wp.array(np.concatenate([g[3] for g in sdfs]).astype(np.float32), dtype=float, device=dev)
        cap = int(counts.max())
        if cap != self._point_capacity:
            self.buffers = tuple(
                StepBuffers.zeros(self.world_count, cap, self.finger_sample_count, dev) for _ in range(2)
            )
            self._point_capacity = cap
        for b in self.buffers:
            for name in StepBuffers.FIELDS:
                if name in StepBuffers.UNSET:
                    getattr(b, name).fill_(StepBuffers.UNSET[name])
                elif name != "hand":
                    getattr(b, name).zero_()
        self.contact_index = wp.zeros((self.world_count, cap), dtype=int, device=dev)
        shape = (self.world_count, 2, self.finger_sample_count)
        self.finger_contact_index = wp.zeros(shape, dtype=int, device=dev)
        self.finger_contact_depth = wp.zeros(shape, dtype=float, device=dev)
        self.finger_contact_normal = wp.zeros(shape, dtype=wp.vec3, device=dev)
        self.finger_contact_point = wp.zeros(shape, dtype=wp.vec3, device=dev)
        self.finger_crossing = wp.full(shape, -1, dtype=int, device=dev)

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
        sim = self.sim
        stiffness = np.full(self.world_count, sim.contact_stiffness)
        self.world_stiffness.assign(stiffness.astype(np.float32))
        self.world_damping.assign((2.0 * sim.contact_damping_ratio * np.sqrt(stiffness * mass)).astype(np.float32))
        self.world_slide_limit.assign(slide_limit(control, trial.max_slide, warp)[d_idx].astype(np.float32))
        self.world_finger_reach.assign(finger_reach(control, warp)[d_idx].astype(np.float32))
        self.world_finger_half_width.assign(finger_half_width(warp, len(control))[d_idx].astype(np.float32))
        self.world_grip.fill_(trial.grip_force)
        self.world_hover_z.assign(per_trial(scenario.hover_z).astype(np.float32))
        self.world_grasp_z.assign(per_trial(scenario.grasp_z).astype(np.float32))
        self.world_difficulty.assign(per_trial(scenario.difficulty).astype(np.float32))
        hand0 = np.zeros((self.world_count, 3), dtype=np.float32)
        hand0[:, 2] = per_trial(scenario.hover_z)
        for b in self.buffers:
            b.hand.assign(hand0)
        for a in (self.rest_z, self.grip_offset, self.grip_quat, self.turn_dot, self.grasp, self.shake, self.nonfinite,
                  self.penetration, self.hold_penetration):
            a.zero_()
        self.trial = trial

    def place_finger_samples(self, field_table: wp.array, design_warp: wp.array | None = None) -> None:
        """Finger-frame surface samples of every design from its field table and warp (``design_warp``, by default
        the loaded batch's; differentiable on a tape)."""
        fs = self._fs
        design_warp = self.design_warp if design_warp is None else design_warp
        D = field_table.shape[0]
        rg = field_table.requires_grad
        S = self.finger_sample_count
        self.finger_sample = wp.zeros((D, 2, S), dtype=wp.vec3, device=self.device, requires_grad=rg)
        self.finger_normal = wp.zeros((D, 2, S), dtype=wp.vec3, device=self.device)
        self.finger_weight = wp.zeros((D, 2, S), dtype=float, device=self.device, requires_grad=rg)
        wp.launch(fs.place_finger_samples, dim=(D, 2, S), inputs=[field_table, design_warp, *self.finger_template],
                  outputs=[self.finger_sample, self.finger_normal, self.finger_weight], device=self.device)
        # The finger edges through its edge samples (``edge_crossing``; the design gradient flows through the
        # samples' positions, not these directions).
        z = lambda dtype: wp.zeros((D, 2, S), dtype=dtype, device=self.device)  # noqa: E731
        self.finger_edge_t, self.finger_edge_m1, self.finger_edge_m2 = z(wp.vec3), z(wp.vec3), z(wp.vec3)
        self.finger_edge_range = z(wp.vec2)
        reach = min(0.5 * self.sim.finger_sample_spacing, float(self._fc.EDGE_CULL))
        wp.launch(fs.place_finger_edges, dim=(D, 2, S),
                  inputs=[field_table, design_warp, self.finger_template_edge, self.finger_sample, reach],
                  outputs=[self.finger_edge_t, self.finger_edge_m1, self.finger_edge_m2, self.finger_edge_range],
                  device=self.device)

    # ------------------------------------------------------------------------------------------------------
    def step(self, state_in, state_out, buf_in: StepBuffers, buf_out: StepBuffers, sums: ContactSums,
             field_table: wp.array | None = None, differentiable: bool = False, design_warp: wp.array | None = None
             ) -> None:
        """One step: contact (two passes), the implicit contact solve, Newton integration, then the hand,
        slide and labels.

        The one step function of both paths: ``run`` captures it with alternating buffers, and the
        differentiable short-horizon simulation records it on a ``wp.Tape`` with a buffer set per step
        (``field_table`` and ``design_warp`` then are the taped table and warp of the design being
        differentiated; by default the loaded batch's). ``differentiable``
        launches the contact kernels' one-sample-a-thread variants, whose adjoint Warp computes exactly,
        and leaves the accumulators unzeroed (a fresh set each step; zeroing on the tape would zero
        their adjoints).
        """
        sim, trial, fc, hs, cs = self.sim, self.trial, self._fc, self._hs, self._cs
        table = self.field_table if field_table is None else field_table
        warp = self.design_warp if design_warp is None else design_warp
        W, dev = self.world_count, self.device
        contact_out = [sums.wrench, sums.finger_force, sums.hand_force, sums.implicit_mat, sums.implicit_vec,
                       sums.implicit_slide, sums.hand_implicit, sums.normal, sums.normal_row, sums.floor_mat,
                       sums.floor_wrench, self.penetration, self.hold_penetration]
        sdf_in = [self.object_sdf_start, self.object_sdf_origin, self.object_sdf_spacing, self.object_sdf_dims,
                  self.sdf, self.finger_sample, self.finger_weight, self.finger_normal, self.finger_edge_t,
                  self.finger_edge_m1, self.finger_edge_m2, self.finger_edge_range, self.edge_a, self.edge_b,
                  self.edge_n1, self.edge_n2]
        # What the edge-crossing search reads besides (the fast kernel and ``find_edge_crossings``).
        search_in = [self.object_edge_start, self.object_edge_count, self.edge_chunk_center, self.edge_chunk_radius,
                     self.edge_mask_origin, self.edge_mask_dims, self.edge_mask_start, self.edge_mask,
                     self.finger_template_edge]
        # Friction, torsion, hardening and step: the same scalars close every contact kernel's inputs.
        friction = [sim.friction_ratio, trial.torsion_length, sim.patch_torsion, sim.hardening_depth,
                    sim.hardening_ratio, sim.dt]
        if differentiable:
            self._taped_contact(state_in, buf_in, buf_out, sums, table, warp, sdf_in, search_in, contact_out, friction)
        else:
            # Every per-step accumulator; the last two, the penetration maxima, run over the whole trial.
            wp.launch(fc.clear_accumulators, dim=W, outputs=contact_out[:-2], device=dev)
            wp.launch(
                fc.eval_object_samples, dim=W,
                inputs=[state_in.body_q, state_in.body_qd, self.world_object, self.world_design, self.world_mu,
                        self.world_stiffness, self.world_damping, self.world_finger_reach,
                        self.world_finger_half_width, buf_in.step,
                        self.object_point_start, self.object_point_count, self.object_chunk_start,
                        self.chunk_center, self.chunk_radius, self.chunk_feature, self.point_position,
                        self.point_weight,
                        self.point_normal, table, warp, buf_in.hand, buf_in.hand_vel, buf_in.slide, buf_in.slide_vel,
                        buf_in.stick, buf_in.twist, buf_in.stamp, buf_in.face, buf_in.cone, *friction,
                        self.contact_index],
                outputs=[buf_out.stick, buf_out.twist, buf_out.stamp, buf_out.face, *contact_out],
                device=dev,
            )
            wp.launch(
                fc.eval_finger_samples, dim=(W, 2),
                inputs=[state_in.body_q, state_in.body_qd, self.world_object, self.world_design, self.world_mu,
                        self.world_stiffness, self.world_damping, buf_in.step, self.object_radius, *sdf_in,
                        *search_in, self.finger_chunk_center, self.finger_chunk_radius, self.finger_group_center,
                        self.finger_group_radius, self.finger_tile_edge, self.finger_group_edge, buf_in.hand,
                        buf_in.hand_vel, buf_in.slide, buf_in.slide_vel, buf_in.finger_stick, buf_in.finger_twist,
                        buf_in.finger_stamp, buf_in.finger_entry_n, buf_in.finger_entry_p, buf_in.cone, *friction,
                        self.finger_contact_index, self.finger_contact_depth, self.finger_contact_normal,
                        self.finger_contact_point],
                outputs=[buf_out.finger_stick, buf_out.finger_twist, buf_out.finger_stamp, buf_out.finger_entry_n,
                         buf_out.finger_entry_p, *contact_out],
                device=dev,
            )
        wp.launch(
            cs.solve_contact_step, dim=W,
            inputs=[state_in.body_q, state_in.body_qd, self.model.body_mass, self.model.body_inertia, self.world_grip,
                    sums.finger_force, sums.implicit_mat, sums.implicit_vec, sums.implicit_slide, buf_in.step,
                    buf_in.slide, buf_in.slide_vel, sim.dt, trial.max_slide, trial.close_time,
                    2.0 * trial.finger_mass * sim.finger_inertia_scale, sim.drive_kp, sim.drive_kd, sums.wrench,
                    sums.normal, sums.normal_row, sums.floor_mat, sums.floor_wrench],
            outputs=[state_in.body_f, sums.slide_dv, buf_out.cone], device=dev,
        )
        self.solver.step(state_in, state_out, self.control, None, sim.dt)
        wp.launch(
            hs.advance_schedule, dim=W,
            inputs=[
                state_out.body_q, self.world_hover_z, self.world_grasp_z, self.world_difficulty,
                self.world_slide_limit, sums.slide_dv, sums.hand_force, sums.hand_implicit, buf_in.step,
                buf_in.slide, buf_in.slide_vel, buf_in.hand, buf_in.hand_vel, sim.dt, trial.lift_height,
                trial.shake_amplitude, trial.palm_mass + 2.0 * trial.finger_mass, sim.hand_kp, sim.hand_kv,
                trial.hand_force_limit, trial.grasp_margin, trial.shake_radius, trial.shake_turn_cos, FINGER_DROP,
            ],
            outputs=[buf_out.step, buf_out.slide, buf_out.slide_vel, buf_out.hand, buf_out.hand_vel, self.rest_z,
                     self.grip_offset, self.grip_quat, self.turn_dot, self.grasp, self.shake, self.nonfinite],
            device=dev,
        )

    def _taped_contact(self, state_in, buf_in, buf_out, sums, table, warp, sdf_in, search_in, contact_out,
                       friction) -> None:
        """The contact of ``step`` with the one-sample-a-thread kernels (exact adjoints)."""
        fc, dev, W = self._fc, self.device, self.world_count
        cap, S = self._point_capacity, self.finger_sample_count
        if self.sim.edge_crossings:  # the edge-crossing search, which the fast kernel runs inline
            wp.launch(fc.find_edge_crossings, dim=(W, 2, len(self.finger_edge_samples)),
                      inputs=[state_in.body_q, self.world_object, self.world_design, *sdf_in[:6], *sdf_in[8:],
                              *search_in, buf_in.hand, buf_in.slide, self.finger_edge_samples],
                      outputs=[self.finger_crossing], device=dev)
        obj_in = [self.object_point_start, self.object_point_count, self.point_position, self.point_weight,
                  self.point_normal, table, warp]
        wp.launch(fc.tape_object_depth, dim=(W, cap),
                  inputs=[state_in.body_q, self.world_object, self.world_design, *obj_in, buf_in.hand, buf_in.slide,
                          buf_in.step, buf_in.stamp, buf_in.face],
                  outputs=[sums.pair_sum, sums.pair_patch], device=dev)
        wp.launch(fc.tape_finger_depth, dim=(W, 2, S),
                  inputs=[state_in.body_q, self.world_object, self.world_design, *sdf_in, self.finger_crossing,
                          buf_in.hand, buf_in.slide, buf_in.step, buf_in.finger_stamp, buf_in.finger_entry_n,
                          buf_in.finger_entry_p],
                  outputs=[sums.finger_sum, sums.finger_patch], device=dev)
        common = [state_in.body_q, state_in.body_qd, self.world_object, self.world_design, self.world_mu,
                  self.world_stiffness, self.world_damping, buf_in.step]
        moving = [buf_in.hand, buf_in.hand_vel, buf_in.slide, buf_in.slide_vel]
        wp.launch(fc.tape_object_forces, dim=(W, cap, fc.PAIRS),
                  inputs=[*common, *obj_in, *moving, sums.pair_sum, sums.pair_patch, buf_in.stick, buf_in.twist,
                          buf_in.stamp, buf_in.face, buf_in.cone, *friction],
                  outputs=[buf_out.stick, buf_out.twist, buf_out.stamp, buf_out.face, *contact_out], device=dev)
        wp.launch(fc.tape_finger_forces, dim=(W, 2, S),
                  inputs=[*common, *sdf_in, self.finger_crossing, *moving, sums.finger_sum, sums.finger_patch, buf_in.finger_stick,
                          buf_in.finger_twist, buf_in.finger_stamp, buf_in.finger_entry_n, buf_in.finger_entry_p,
                          buf_in.cone, *friction],
                  outputs=[buf_out.finger_stick, buf_out.finger_twist, buf_out.finger_stamp, buf_out.finger_entry_n,
                           buf_out.finger_entry_p, *contact_out],
                  device=dev)

    def _step(self, a: int) -> None:
        """One step of the forward pass from state and buffers a to 1 - a."""
        self.step(self.states[a], self.states[1 - a], self.buffers[a], self.buffers[1 - a], self.sums)

    def advance(self, steps: int) -> int:
        """Take ``steps`` steps of the loaded batch from its start, without graph capture; returns the index
        (0 or 1) of the state and buffers that hold the result."""
        for i in range(steps):
            self._step(i % 2)
        return steps % 2

    @property
    def point_capacity(self) -> int:
        """Surface samples per world the contact buffers hold (the largest object of the loaded batch)."""
        return self._point_capacity

    def run(self, capture: bool = True, progress=None, record_every: int = 0) -> float:
        """Simulate the loaded batch to the end of the trial; returns wall seconds.

        With ``record_every`` = k > 0 the batch runs uncaptured and every k-th step's object pose, hand
        position and finger travel are kept in ``self.trajectory``: (times [n] s, body_q [n, world_count, 7],
        hand [n, world_count, 3], slide [n, world_count]), for failure analysis (``scripts/failure_modes.py``)."""
        steps = int(round(TRIAL_DURATION / self.sim.dt))
        if steps % 2:
            raise ValueError(f"dt={self.sim.dt} gives an odd step count {steps} over {TRIAL_DURATION} s; choose a dt "
                             "that divides 1.5 s")
        t0 = time.perf_counter()
        if record_every:
            times, poses, hands, slides = [], [], [], []
            for i in range(steps):
                self._step(i % 2)
                if (i + 1) % record_every == 0:
                    times.append((i + 1) * self.sim.dt)
                    poses.append(self.states[(i + 1) % 2].body_q.numpy().copy())
                    hands.append(self.buffers[(i + 1) % 2].hand.numpy().copy())
                    slides.append(self.buffers[(i + 1) % 2].slide.numpy().copy())
            self.trajectory = (np.array(times), np.stack(poses), np.stack(hands), np.stack(slides))
        elif capture:
            # Record the two-step cycle once (state 0 -> 1 -> 0) and replay it.
            self._step(0)
            self._step(1)
            with wp.ScopedCapture(device=self.device, force_module_load=False) as cap:
                self._step(0)
                self._step(1)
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
    record_every: int = 0,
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
        record_every: if k > 0, keep every k-th step's object pose, hand position and finger travel
            (uncaptured, slower):
            ``info["trajectory"]`` = {"time": [n] s, "body_q": [n, design_count, object_count, trials, 7],
            "hand": [n, ..., 3], "slide": [n, ...] each finger's travel toward the centre [m]}.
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
    warp = space.to_warp(designs) if space.warped else None
    d_idx, o_idx, t_idx = layout.decode()
    dev = wp.get_device(device)
    # On the CPU the per-step state of a few hundred worlds no longer fits in cache; consecutive chunks
    # of worlds, each simulated to the end, run ~25% faster than one sweep over all (see docs/benchmarks.md).
    chunk = layout.world_count if dev.is_cuda else min(layout.world_count, CPU_CHUNK_WORLDS)
    out = {k: [] for k in ("q", "grasp", "shake", "nonfinite", "pen", "hold_pen")}
    traj_q, traj_hand, traj_slide = [], [], []
    wall = 0.0
    for start in range(0, layout.world_count, chunk):
        sel = slice(start, min(start + chunk, layout.world_count))
        sim = get_simulator(sel.stop - sel.start, p.sim, device)
        sim.load(d_idx[sel], o_idx[sel], t_idx[sel], objects, control, scenario, p.trial, warp)
        wall += sim.run(capture=capture, record_every=record_every)
        if record_every:
            times, poses, hands, slides = sim.trajectory
            traj_q.append(poses)
            traj_hand.append(hands)
            traj_slide.append(slides[..., None])
        # On the CPU .numpy() is a view of Warp's memory, which the next chunk on this simulator
        # overwrites: copy.
        out["q"].append(sim.states[0].body_q.numpy().copy())
        out["grasp"].append(sim.grasp.numpy().copy())
        out["shake"].append(sim.shake.numpy().copy())
        out["nonfinite"].append(sim.nonfinite.numpy().copy())
        out["pen"].append(sim.penetration.numpy().copy())
        out["hold_pen"].append(sim.hold_penetration.numpy().copy())
    cat = {k: np.concatenate(v) for k, v in out.items()}
    info = {"preset": p.name, "difficulty": difficulty, "seed": seed, "device": str(sim.device)}
    if record_every:
        def per_world(parts: list[np.ndarray]) -> np.ndarray:
            # Chunks are consecutive worlds: join them along the world axis, split it as unflatten does.
            joined = np.concatenate(parts, axis=1)
            return joined.reshape(joined.shape[0], *layout.shape, joined.shape[-1])

        info["trajectory"] = {"time": times, "body_q": per_world(traj_q), "hand": per_world(traj_hand),
                              "slide": per_world(traj_slide)[..., 0]}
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
        hold_penetration=layout.unflatten(cat["hold_pen"]),
        nonfinite=nonfinite,
        scenario=scenario,
        wall_time=wall,
        info=info,
    )
