"""Configuration of the grasp-trial protocol (``docs/protocol.md``, v2) and of the simulation numerics.

Every constant of the protocol is a field here with its unit. Configs are frozen dataclasses, validated on
construction, saved to and loaded from TOML (loading never evaluates anything).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

PROTOCOL_VERSION = 3
"""Version of the grasp-trial protocol the code implements (docs/protocol.md). v2: solid fingers and palm,
a force-bounded hand, 'extent' placement, rigid contact validated against MuJoCo. v3: the shake test asks
that the object moved less than shake_radius in the hand during the shake (v2 measured it from the
pinch centre, which a tall object gripped at its top failed before the shake began)."""

CONTACT_REVISION = "3.5"
"""Revision of the contact model inside the protocol version (README, "How the simulation is built"): 3.1
solid fingers with contacts that keep their entry face (session 7); 3.2 friction bounded by the implicitly
resolved normal force, a floor that only pushes (session 15); 3.3 friction and torsion sharing one elliptic
limit (session 16); 3.5 object distance grids twice as fine, 0.75-1.5 mm (session 20; "3.4" named session 19's
candidate, which was not adopted; session 24's edge crossings, ``SimConfig.edge_crossings``, are not adopted
either). Artefacts record it beside ``PROTOCOL_VERSION`` (``wgripper.provenance``) so that labels
of two revisions are not mixed unknowingly; unlike the version it is not checked on reading."""


def check_positive_int(name: str, value: Any) -> None:
    """Refuse anything but a Python int >= 1, naming the field."""
    if not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")


def _check_range(name: str, value: float, lo: float, hi: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not lo <= value <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {value!r}")


def _check_int(name: str, value: int, lo: int, hi: int) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an int in [{lo}, {hi}], got {value!r}")


@dataclass(frozen=True)
class TrialConfig:
    """The physical set-up of one grasp trial (PROTOCOL.md, sections Gripper, Objects, One trial)."""

    grip_force: float = 15.0
    """F_grip [N]: bound on each finger's drive force."""
    mu: float = 0.5
    """Coulomb friction coefficient of object-finger and object-floor contact."""
    mass_mode: str = "density"
    """'density' (500 kg/m^3, clamped to [mass_min, mass_max]) or 'uniform' (U(mass_min, mass_max) per trial)."""
    density: float = 500.0
    """Object density [kg/m^3] in 'density' mass mode."""
    mass_min: float = 0.05
    """Lower mass bound [kg]."""
    mass_max: float = 0.5
    """Upper mass bound [kg]."""
    difficulties: tuple[float, ...] = ()
    """If non-empty, trial t of every object uses difficulties[t % len] (the `bench` preset); else the run's d."""
    shake_amplitude: float = 0.03
    """A [m]: amplitude of the shake along y."""
    finger_mass: float = 0.05
    """Mass of one finger [kg]."""
    max_slide: float = 0.05
    """Travel of each finger toward the centre [m]."""
    close_time: float = 0.25
    """Time for the finger target to ramp from open to closed [s]."""
    lift_height: float = 0.15
    """Lift of the hand after closing [m]."""
    grasp_margin: float = 0.05
    """The object's centre of mass must be this much above its rest height to count as lifted [m]."""
    shake_radius: float = 0.04
    """After the shake the centre of mass must be within this distance of where it was relative to the
    pinch centre at the grasp test, t = 2.0 s (it moved less than this in the hand; PROTOCOL v3) [m]."""
    shake_turn_limit: float = 180.0
    """The shake test's bound on how far the object turned in the hand at any time from the grasp test
    (t = 2.0 s) to the end (t = 3.0 s) [deg]; 180 sets none (PROTOCOL v3). A box that a pair of designed
    fingers holds at one short line each swings about the closing axis and can keep its centre within
    shake_radius while turning 50 degrees (docs/protocol.md, "Success": "A turn bound on the shake test")."""
    fit_clearance: float = 0.005
    """A pose is redrawn if its width at grasp height exceeds the neutral gap minus this [m]."""
    pose_offset: float = 0.01
    """Half-range of the object's x/y offset from the hand axis [m]."""
    placement: str = "extent"
    """What the offset is measured from. 'extent' (PROTOCOL v2): the middle of the object's x and y extent
    at grasp height, with the x offset narrowed so the placed extent stays inside the fit limit. 'com'
    (PROTOCOL v1): the centre of mass; an object whose mass is off the middle of its extent (a chair on
    its side) then often reaches past a finger's inner face, and the finger comes down on it."""
    torsion_length: float = 0.005
    """Torsional friction length [m]: each contact resists spin about its normal up to mu * this * f_n."""
    hand_force_limit: float = 500.0
    """Bound on the hand drive's force per axis [N] (PROTOCOL v2), so a finger landing on an object stops."""
    palm_mass: float = 0.5
    """Mass of the palm [kg]; the hand's moving mass is the palm plus both fingers."""

    def __post_init__(self) -> None:
        _check_range("grip_force", self.grip_force, 0.0, 1000.0)
        _check_range("mu", self.mu, 0.0, 5.0)
        if self.mass_mode not in ("density", "uniform"):
            raise ValueError(f"mass_mode must be 'density' or 'uniform', got {self.mass_mode!r}")
        _check_range("density", self.density, 1.0, 20000.0)
        _check_range("mass_min", self.mass_min, 1e-4, 100.0)
        _check_range("mass_max", self.mass_max, self.mass_min, 100.0)
        for d in self.difficulties:
            _check_range("difficulties[i]", d, 0.0, 10.0)
        _check_range("shake_amplitude", self.shake_amplitude, 1e-4, 1.0)
        _check_range("finger_mass", self.finger_mass, 1e-3, 10.0)
        _check_range("hand_force_limit", self.hand_force_limit, 1.0, 1e5)
        _check_range("palm_mass", self.palm_mass, 1e-3, 100.0)
        if self.placement not in ("com", "extent"):
            raise ValueError(f"placement must be 'com' or 'extent', got {self.placement!r}")
        # Lengths [m] and the close ramp [s] that the hand schedule divides by or moves through: > 0.
        for name, hi in (("max_slide", 1.0), ("close_time", 10.0), ("lift_height", 1.0), ("grasp_margin", 1.0),
                         ("shake_radius", 1.0)):
            _check_range(name, getattr(self, name), 0.0, hi)
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("fit_clearance", "pose_offset", "torsion_length"):  # [m], zero allowed
            _check_range(name, getattr(self, name), 0.0, 1.0)
        _check_range("shake_turn_limit", self.shake_turn_limit, 0.0, 180.0)

    @property
    def shake_turn_cos(self) -> float:
        """cos(shake_turn_limit / 2): the shake test passes where |q(2.0 s) . q(t)| stayed at least this
        for every t to the end (0 at 180 degrees, so every turn passes)."""
        if self.shake_turn_limit >= 180.0:
            return 0.0
        return math.cos(math.radians(self.shake_turn_limit) / 2.0)


@dataclass(frozen=True)
class SimConfig:
    """Numerics of the simulation: step, contact model, drive gains. Not part of the protocol."""

    dt: float = 2.0e-3
    """Integration step [s]. What the implicit contact step gets wrong at a large step is its numerical
    damping, about k dt per touching pair (backward Euler), not stability: at 2 ms with k = 1e5 N/m (200
    N s/m) a light bottle gripped off its centre pivoted 50 degrees about the closing axis during the
    lift, and flat fingers agreed with MuJoCo on 0.95 of the training bottles' shake labels. k dt is
    what matters: 1e5 N/m at 1 ms and 4e4 N/m at 2 ms both give 0.99 there, 4e4 at 2 ms at half the
    cost (docs/benchmarks.md, "Step and stiffness")."""
    contact_stiffness: float = 4.0e4
    """Normal stiffness k of one touching pair (object against a finger, the palm or the floor) [N/m].
    A pair's stiffness does not grow with the number of samples touching (``kernels.finger_contact``),
    and the implicit contact step (``kernels.contact_solve``) keeps it stable at any object mass: at
    4e4 N/m, 15 N presses 0.4 mm deep (the protocol's rigid limit is 1 mm while holding; measured hold
    penetration p95 0.83 mm over 53,928 trials, 0.99 on chairs, contact v3.1). Chosen with dt on training objects
    (k = 2e4 to 5e4 at 2 ms agree with MuJoCo as well as 1e5 at 1 ms; 2e4 sinks past 1 mm, 4e4 keeps the
    most margin under it)."""
    hardening_depth: float = 2.5e-3
    """Depth [m] past which a sample's normal spring stiffens ``hardening_ratio`` times. A grasp presses
    under it (15 N: 0.4 mm), but a fingertip or the palm that lands on an object takes the hand's 500 N
    drive force: at 4e4 N/m alone that is 12.5 mm deep, enough for a designed fingertip that lands on a
    box's edge to sink off it where MuJoCo stops on it. Chosen on training objects' agreement with
    MuJoCo (1.0, 1.5, 2.5 mm tried: 1 mm also stiffens the shake of flat grasps on adversarial objects;
    docs/benchmarks.md, "Contact v3.1")."""
    hardening_ratio: float = 25.0
    """Stiffness past ``hardening_depth`` over ``contact_stiffness`` [1]: 25 holds 500 N within 3 mm.
    The implicit step takes the stiff part at any mass; it only adds damping to the landing."""
    contact_damping_ratio: float = 0.3
    """Normal damping c = 2 * ratio * sqrt(k * mass) [1]."""
    friction_ratio: float = 0.2
    """Tangential stick stiffness and damping over the normal ones [1]. At 0.2 a 1.5 N grasp holds as in
    the reference engines (bench grasp 0.64, the reference range 0.45-0.75) and 720 chair trials stay
    finite once the gyroscopic torque is implicit (``kernels.contact_solve``). At 0.1 the softer springs
    dropped 1.5 N grasps (0.36); at 0.3 19 of 160 adversarial trials threw the object out of a slipping
    grasp (3 at 0.2); at 1.0 the 30 N bench no longer held (0.89). docs/benchmarks.md has the runs."""
    patch_torsion: float = 2.0
    """How much of a touching pair's patch radius (rms, about the patch's centre) is added to its
    torsional lever, mu x (torsion_length + patch_torsion x radius) x f_n [1] (``finger_contact.
    patch_lever``). A rigid engine resolves a patch into its corners and resists a spin about the normal
    at the corner radius; the samples alone carry friction at their mean radius, about half of it, and
    under-resisted the swing of a box about the closing axis (flat fingers' shake labels agreed with
    MuJoCo on 0.64 of the held-out box trials; docs/benchmarks.md, "Contact v3.1"). 0 turns it off.
    Contact v3.3 makes friction and torsion share one elliptic limit, which takes torsion away from a
    patch that carries friction; 1.0 (v3.1, v3.2) then let flat fingers drop boxes MuJoCo holds, and 2.0
    was chosen among 1, 2 and 3 on 36 replayed cross-check rows (docs/benchmarks.md, "The reference's step")."""
    hand_kp: float = 20000.0
    """Hand position-drive stiffness per axis [N/m] (then clamped to TrialConfig.hand_force_limit)."""
    hand_kv: float = 219.0
    """Hand velocity-drive gain per axis [N s/m] (about critical for the 0.6 kg hand)."""
    drive_kp: float = 4000.0
    """Finger position-drive stiffness [N/m] (the force is then clamped to F_grip)."""
    drive_kd: float = 30.0
    """Finger position-drive damping [N s/m]."""
    finger_inertia_scale: float = 1.0
    """Multiplier on the finger mass seen by the slide integrator (1 = physical)."""
    angular_damping: float = 0.0
    """Angular damping passed to Newton's integrator [1/s]."""
    surface_points: int = 128
    """Even samples over each object's faces (they meet the floor and the palm) [1]."""
    edge_sample_spacing: float = 0.005
    """Spacing of an object's samples along its sharp edges [m], widened to fit ``edge_sample_cap``. The
    labels are not converged in it (docs/benchmarks.md, "Session 22"); the default is contact v3.5's."""
    edge_sample_cap: int = 96
    """Most sharp-edge samples per object [1] (0: none)."""
    hull_sample_cap: int = 32
    """Most hull-vertex samples per object [1] (a random subset past it)."""
    sdf_cells: int = 80
    """Cells of each object's distance grid along its largest extent [1], the spacing clamped to
    ``sdf_spacing``: contact v3.5's 80 and 0.75-1.5 mm. Half the spacing (160, 0.375-0.75 mm) moved 7.2% of the
    shake labels of session 18's rows, a 0.1 mm nudge 5.6% (docs/benchmarks.md, "Session 22")."""
    sdf_spacing: tuple[float, float] = (0.00075, 0.0015)
    """Smallest and largest spacing of an object's distance grid [m]."""
    finger_sample_spacing: float = 0.004
    """Spacing of the finger-surface samples on the inner face, fingertip and sides [m]; 2 mm moved 6.7% of
    the shake labels of session 18's rows at 2.2-2.7 x the step (docs/benchmarks.md, "Session 22")."""

    edge_crossings: int = 0
    """1: where one of the finger's convex edges (the fingertip's or a side's, along the inner face) crosses one
    of the object's convex sharp edges, the contact is met as rigid engines meet it, pushed along the two edges'
    common normal at their crossing (``kernels.finger_contact.edge_crossing``); 0: by the surface samples alone
    (contact v3.5). Session 24's candidate: it moves adversarial's labels onto the references' but costs a third
    of the throughput, and is off until it is fast (docs/benchmarks.md, "Session 24")."""

    def __post_init__(self) -> None:
        _check_range("dt", self.dt, 1e-5, 5e-3)
        for name in ("contact_stiffness", "drive_kp", "drive_kd", "hand_kp", "hand_kv"):
            _check_range(name, getattr(self, name), 0.0, 1e9)
        _check_range("contact_damping_ratio", self.contact_damping_ratio, 0.0, 1.0)
        _check_range("friction_ratio", self.friction_ratio, 0.0, 10.0)
        _check_range("patch_torsion", self.patch_torsion, 0.0, 4.0)
        _check_range("hardening_depth", self.hardening_depth, 0.0, 1.0)
        _check_range("hardening_ratio", self.hardening_ratio, 1.0, 1000.0)
        _check_range("finger_inertia_scale", self.finger_inertia_scale, 0.1, 100.0)
        _check_int("surface_points", self.surface_points, 16, 4096)
        _check_int("edge_sample_cap", self.edge_sample_cap, 0, 16384)
        _check_int("hull_sample_cap", self.hull_sample_cap, 0, 16384)
        _check_range("edge_sample_spacing", self.edge_sample_spacing, 2.0e-4, 0.05)
        _check_range("finger_sample_spacing", self.finger_sample_spacing, 1.0e-3, 0.01)
        _check_int("sdf_cells", self.sdf_cells, 8, 1024)
        _check_int("edge_crossings", self.edge_crossings, 0, 1)
        if (not isinstance(self.sdf_spacing, (tuple, list)) or len(self.sdf_spacing) != 2
                or not all(isinstance(x, (int, float)) and 5.0e-5 <= x <= 0.01 for x in self.sdf_spacing)
                or self.sdf_spacing[0] > self.sdf_spacing[1]):
            raise ValueError(f"sdf_spacing must be (smallest, largest) in [5e-05, 0.01] m, smallest first, "
                             f"got {self.sdf_spacing!r}")

    def object_sampling(self):
        """The objects' contact sampling these settings ask for (``objects.mesh.ContactSampling``)."""
        from .objects.mesh import ContactSampling

        return ContactSampling(self.surface_points, self.edge_sample_spacing, self.edge_sample_cap,
                               self.hull_sample_cap)


@dataclass(frozen=True)
class Preset:
    """A named trial set-up: physics plus which objects and masses it uses."""

    name: str
    trial: TrialConfig
    sim: SimConfig = field(default_factory=SimConfig)


PRESETS: dict[str, Preset] = {
    "design": Preset("design", TrialConfig()),
    "bench": Preset(
        "bench",
        TrialConfig(
            grip_force=30.0,
            mu=0.8,
            mass_mode="uniform",
            mass_min=0.1,
            mass_max=0.3,
            difficulties=(0.0, 0.19, 0.38, 0.75),
        ),
    ),
}


def parse_overrides(items) -> dict:
    """['dt=0.001', 'edge_crossings=1'] -> {'dt': 0.001, 'edge_crossings': 1}: KEY=VALUE overrides of
    ``get_preset`` from a command line, an integer where the value is one (``sdf_cells``, ``edge_crossings``), else
    a float. Raises ValueError naming the item that is not KEY=VALUE or not a number."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"override {item!r} is not KEY=VALUE")
        try:
            out[key] = int(value) if value.lstrip("+-").isdigit() else float(value)
        except ValueError:
            raise ValueError(f"override {key}: {value!r} is not a number") from None
    return out


def get_preset(name: str | Preset, **overrides: Any) -> Preset:
    """The preset called ``name`` (or a ``Preset`` itself), with TrialConfig / SimConfig fields replaced by
    ``overrides`` (e.g. grip_force=1.5)."""
    if isinstance(name, Preset):
        preset = name
    elif name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; expected one of {sorted(PRESETS)}")
    else:
        preset = PRESETS[name]
    if not overrides:
        return preset
    sim_names = {f.name for f in fields(SimConfig)}
    trial_over = {k: v for k, v in overrides.items() if k not in sim_names}
    sim_over = {k: v for k, v in overrides.items() if k in sim_names}
    trial_names = {f.name for f in fields(TrialConfig)}
    unknown = set(trial_over) - trial_names
    if unknown:
        raise ValueError(f"unknown config field(s) {sorted(unknown)}; expected TrialConfig or SimConfig fields")
    return Preset(
        preset.name,
        dataclasses.replace(preset.trial, **trial_over),
        dataclasses.replace(preset.sim, **sim_over),
    )


def dataclass_to_dict(obj: Any) -> dict[str, Any]:
    """A TOML-ready dict of a (nested) dataclass: tuples become lists, None values are dropped."""
    out: dict[str, Any] = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            out[f.name] = dataclass_to_dict(v)
        elif isinstance(v, tuple):
            out[f.name] = list(v)
        elif v is not None:
            out[f.name] = v
    return out


def dataclass_from_dict(cls: type, data: dict[str, Any], source: str = "config") -> Any:
    """Build dataclass ``cls`` from ``data``, refusing unknown keys and nesting dataclass fields by type."""
    if not isinstance(data, dict):
        raise ValueError(f"{source}: expected a table for {cls.__name__}, got {type(data).__name__}")
    known = {f.name: f for f in fields(cls)}
    unknown = set(data) - set(known)
    if unknown:
        raise ValueError(f"{source}: unknown key(s) {sorted(unknown)} for {cls.__name__}; expected {sorted(known)}")
    defaults = cls() if _has_defaults(cls) else None
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        default = getattr(defaults, name) if defaults is not None else None
        if dataclasses.is_dataclass(default):
            kwargs[name] = dataclass_from_dict(type(default), value, f"{source}.{name}")
        elif isinstance(default, tuple):
            kwargs[name] = tuple(value)
        else:
            kwargs[name] = value
    return cls(**kwargs)


def _has_defaults(cls: type) -> bool:
    return all(
        f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING for f in fields(cls)
    )


def to_toml(data: dict[str, Any]) -> str:
    """Serialise a dict of scalars, lists and nested dicts (tables) to TOML text."""
    lines: list[str] = []
    tables: list[tuple[str, dict[str, Any]]] = []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    for name, table in tables:
        _emit_table(lines, name, table)
    return "\n".join(lines) + "\n"


def _emit_table(lines: list[str], name: str, table: dict[str, Any]) -> None:
    lines.append("")
    lines.append(f"[{name}]")
    sub = []
    for k, v in table.items():
        if isinstance(v, dict):
            sub.append((k, v))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    for k, v in sub:
        _emit_table(lines, f"{name}.{k}", v)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file with a clear error naming the file."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"config file {path} does not exist")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"config file {path} is not valid TOML: {exc}") from exc
