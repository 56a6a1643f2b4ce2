"""The user's gripper: the opening and grip force a design is simulated with, and the mount it is exported with.

``generic`` is the research protocol's own gripper (docs/protocol.md, "Gripper": a 10 cm opening between
the neutral inner faces, F_grip 15 N under the ``design`` preset) and changes nothing, so every run and
figure made before gripper presets existed is a ``generic`` run. A vendor preset sets, from its table
below:

- **grip force**: TrialConfig.grip_force, the bound on each finger's drive force;
- **opening**: the largest gap between our neutral inner faces on that gripper, its stroke less what our
  finger adds in front of where the vendor's pad surface was (``pad_offset``, per finger). The simulated
  fingers always open to ``OPEN_GAP`` = 100 mm: it is a constant of the contact kernels, not a setting.
  A gripper that opens less is simulated by drawing only object poses that fit its own opening
  (TrialConfig.fit_clearance grows by OPEN_GAP - opening), so no trial grasps an object that the real
  fingers could not open around; objects that fit in no pose are refused or named (``check_objects_fit``).
  What that leaves different from the real gripper: the simulated fingers start up to (OPEN_GAP -
  opening) / 2 further out and close along the protocol's 0.25 s ramp;
- **finger size**: the simulated finger is the protocol's 20 x 40 x 60 mm box (``FINGER_THICKNESS`` etc.,
  constants of the kernels) on every gripper; the mount (``wgripper.export.fingers.MOUNTS``) places it
  on the vendor's carriage or finger, and ``pad_offset`` is what that costs of the stroke.

Every number's source is in ``sources``; numbers from a vendor datasheet that could not be read from here
say so.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from .design import FINGER_THICKNESS, OPEN_GAP

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class GripperPreset:
    """One gripper: its stroke and force, and how our finger sits on it."""

    name: str
    description: str
    stroke: float
    """Largest opening between the vendor's own finger pads [m]."""
    pad_offset: float
    """How far our neutral inner face stands in front of the vendor's pad surface, per finger [m]."""
    grip_force: float
    """F_grip [N]: the bound on each finger's drive force in the simulation."""
    mount: str
    """The export mount of this gripper (``wgripper.export.fingers.MOUNTS``)."""
    sources: tuple[tuple[str, str], ...]
    """(number, where it comes from), one entry per number above."""

    def __post_init__(self) -> None:
        if not 0.0 < self.opening <= OPEN_GAP + 1e-12:
            raise ValueError(
                f"gripper {self.name}: its opening between the neutral inner faces, stroke {self.stroke * 1000:.1f} "
                f"mm - 2 x {self.pad_offset * 1000:.1f} mm, is {self.opening * 1000:.1f} mm; the simulation opens "
                f"to {OPEN_GAP * 1000:.0f} mm (OPEN_GAP), so it must be in (0, {OPEN_GAP * 1000:.0f}] mm")
        if not self.grip_force > 0.0:
            raise ValueError(f"gripper {self.name}: grip_force must be > 0, got {self.grip_force!r}")

    @property
    def opening(self) -> float:
        """Largest gap between our neutral inner faces on this gripper [m]: stroke - 2 pad_offset."""
        return self.stroke - 2.0 * self.pad_offset

    def describe(self) -> dict:
        """What a run records of its gripper (summary.json, evaluate.json)."""
        return {"name": self.name, "opening_mm": round(self.opening * 1000, 3), "stroke_mm": self.stroke * 1000,
                "pad_offset_mm": self.pad_offset * 1000, "grip_force_n": self.grip_force, "mount": self.mount,
                "sources": dict(self.sources)}


GRIPPERS: dict[str, GripperPreset] = {
    "generic": GripperPreset(
        "generic", "the research protocol's gripper: the protocol preset's own numbers, unchanged",
        stroke=OPEN_GAP, pad_offset=0.0, grip_force=15.0, mount="generic-plate",
        sources=(
            ("stroke", "docs/protocol.md, 'Gripper': fully open, the neutral inner faces are 10 cm apart "
                       "(wgripper.gripper.design.OPEN_GAP)"),
            ("pad_offset", "none: the protocol's finger is the gripper's finger"),
            ("grip_force", "docs/protocol.md, presets table: F_grip 15 N for 'design' (the 'bench' preset's own "
                           "30 N is kept too: 'generic' overrides nothing)"),
        ),
    ),
    "franka-hand": GripperPreset(
        "franka-hand", "Franka Hand (Franka Robotics): parallel gripper, 80 mm stroke, 70 N continuous",
        stroke=0.080, pad_offset=0.0, grip_force=70.0, mount="franka-hand",
        sources=(
            ("stroke", "80 mm: franka_description's franka_hand.xacro (github.com/frankaemika/franka_description, "
                       "commit b299b39), finger_joint1/2 travel 0 to 0.04 m each, the pads meeting at 0; the "
                       "Franka Hand datasheet's 80 mm stroke as commonly published (the datasheet itself was not "
                       "reachable from here)"),
            ("pad_offset", "0: the franka-hand mount bolts our finger to the carrier tongue with our neutral inner "
                           "face on the plane where Franka's pads meet when closed, y_v = 0 (assets/mounts/"
                           "franka-hand.json, measured from franka_ros 0.2.2's leftfinger.STL, commit 7eeccf8), so a "
                           "Franka width reading is our gap"),
            ("grip_force", "70 N: the Franka Hand datasheet's continuous grasping force (140 N peak) as commonly "
                           "published; not verified from a source reachable here (the URDF's effort limit, "
                           "100 N, is a simulation bound, not a rating)"),
        ),
    ),
    "robotiq-2f85": GripperPreset(
        "robotiq-2f85", "Robotiq 2F-85: adaptive parallel gripper, 85 mm stroke, grip force 20 to 235 N",
        stroke=0.085, pad_offset=FINGER_THICKNESS - 0.005, grip_force=20.0, mount="robotiq-2f85-pad",
        sources=(
            ("stroke", "85 mm: the 2F-85 datasheet / instruction manual (section 6) as commonly published, not "
                       "verified from a source reachable here; ros-industrial/robotiq's URDF (commit 45196f6) "
                       "with every joint at 0 (open) puts its pad boxes 86.0 mm apart, which agrees"),
            ("pad_offset", "15 mm: our 20 mm finger (FINGER_THICKNESS) sits on the pad seat where the stock pad, "
                           "5.0 mm thick in robotiq_arg2f_85_pad.dae (y -23.90 to -18.90 mm), was. The URDF's pad "
                           "box is 6.35 mm thick (13.65 mm, a 57.3 mm opening); the thinner pad gives the smaller, "
                           "safer opening"),
            ("grip_force", "20 N: the lowest setting of the 20 to 235 N range (datasheet, as commonly published, "
                           "not verified here). The default contact (4e4 N/m) keeps the static sink under "
                           "0.5 mm up to 20 N, and a design that holds at the lowest force "
                           "is the conservative one"),
        ),
    ),
}


def get_gripper(name: str) -> GripperPreset:
    """The gripper preset ``name``; a clear error naming the choices otherwise."""
    if name not in GRIPPERS:
        raise ValueError(f"unknown gripper {name!r}; expected one of {', '.join(GRIPPERS)}")
    return GRIPPERS[name]


STATIC_SINK_LIMIT = 0.5e-3
"""Largest static sink F_grip / k a gripper may press the default contact into [m]: half the protocol's
1 mm rigid limit, the rest left for the dynamic loads of lift and shake."""

STIFF_NUMERICS = {"dt": 1.0e-3, "contact_stiffness": 1.0e5}
"""SimConfig of grippers whose force the default stiffness cannot carry within ``STATIC_SINK_LIMIT``: k dt,
the numerical damping that decides fidelity (SimConfig.dt), stays that of the default, and this pair is
the one validated against MuJoCo before the default moved to 2 ms (docs/benchmarks.md, "Step and
stiffness"), at half the speed. The Franka Hand's 70 N sinks 0.7 mm into it: inside the 1 mm limit, past
the 0.5 mm margin; a stiffer k would need a smaller step still."""


def gripper_overrides(gripper: GripperPreset, fit_clearance: float) -> dict:
    """The TrialConfig and SimConfig fields a gripper sets on top of a protocol preset whose fit clearance
    is ``fit_clearance`` [m]: none for 'generic'; else its grip force, a fit clearance that keeps every
    object pose inside the gripper's own opening (the simulated fingers still open to OPEN_GAP), and the
    stiffer numerics ``STIFF_NUMERICS`` where its force would press the default contact deeper than
    ``STATIC_SINK_LIMIT``."""
    from ..config import SimConfig

    if gripper.name == "generic":
        return {}
    out = {"grip_force": gripper.grip_force, "fit_clearance": fit_clearance + OPEN_GAP - gripper.opening}
    if gripper.grip_force / SimConfig().contact_stiffness > STATIC_SINK_LIMIT:
        out.update(STIFF_NUMERICS)
    return out


def check_objects_fit(objects, gripper: GripperPreset, fit_clearance: float, *, what: str,
                      true_scale: bool) -> list[str]:
    """Name the objects that fit ``gripper``'s opening (less ``fit_clearance`` [m]) in none of their resting
    poses. True-scale parts that do not fit, or a set none of whose objects fits, are a ValueError naming
    the gripper; a normalised set (scaled for the generic 100 mm opening) with some that do not fit gets a
    warning. Returns the names that do not fit."""
    from ..objects.parts import narrowest_width

    limit = gripper.opening - fit_clearance
    too_wide = [(o.name, narrowest_width(o)) for o in objects]
    too_wide = [(n, w) for n, w in too_wide if w > limit]
    if not too_wide:
        return []
    listed = ", ".join(f"{n} ({w * 1000:.0f} mm)" for n, w in too_wide[:8]) + (" ..." if len(too_wide) > 8 else "")
    msg = (f"{len(too_wide)} of {len(objects)} objects of {what} do not fit the {gripper.name} gripper: their "
           f"narrowest width across the fingers in any resting pose is more than the {limit * 1000:.0f} mm that "
           f"its {gripper.opening * 1000:.0f} mm opening leaves after {fit_clearance * 1000:.0f} mm clearance: "
           f"{listed}")
    if true_scale or len(too_wide) == len(objects):
        widest = max(w for _, w in too_wide)
        wider = [n for n, g in GRIPPERS.items() if g.opening - fit_clearance >= widest]
        hint = f", or choose a gripper they fit (--gripper {' or '.join(wider)})" if wider else ""
        raise ValueError(f"{msg}. Leave them out{hint}")
    log.warning("%s. Their trials use the pose that fits best, and a finger comes down on them.", msg)
    return [n for n, _ in too_wide]


__all__ = ["GRIPPERS", "GripperPreset", "check_objects_fit", "get_gripper", "gripper_overrides"]
