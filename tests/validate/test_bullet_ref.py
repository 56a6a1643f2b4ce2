"""The Bullet second reference: its friction coefficients, a held cube, solid fingers, bad inputs."""

import dataclasses

import numpy as np
import pytest

pybullet = pytest.importorskip("pybullet")

from wgripper.config import get_preset  # noqa: E402
from wgripper.gripper.design import FINGER_HEIGHT, FINGER_WIDTH, H_MAX, OPEN_GAP, DesignSpace, field  # noqa: E402
from wgripper.sim.scenario import make_scenario  # noqa: E402
from wgripper.validate import bullet_ref as br  # noqa: E402

SPACE = DesignSpace()


@pytest.fixture(scope="module")
def cube(bench):
    return [bench.objects[0]]


def _on_floor(ball: bool, mu: float, torsion_length: float, push: float, twist: float) -> tuple[float, float]:
    """A 1 kg ball (or 4 cm cube) on the floor, both with ``contact_coefficients``, pushed sideways by ``push``
    [N] through its centre and twisted by ``twist`` [N m] about the vertical for 0.5 s: (its speed [m/s],
    its spin [rad/s])."""
    p = pybullet
    c = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setPhysicsEngineParameter(fixedTimeStep=br.DT, physicsClientId=c)
        floor = p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c), physicsClientId=c)
        shape = (p.createCollisionShape(p.GEOM_SPHERE, radius=0.02, physicsClientId=c) if ball else
                 p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.02] * 3, physicsClientId=c))
        body = p.createMultiBody(1.0, shape, basePosition=[0, 0, 0.02], physicsClientId=c)
        lateral, spinning = br.contact_coefficients(mu, torsion_length)
        for b in (floor, body):
            p.changeDynamics(b, -1, lateralFriction=lateral, spinningFriction=spinning, rollingFriction=0.0,
                             linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        for _ in range(400):
            p.stepSimulation(physicsClientId=c)
        for _ in range(2000):
            x = p.getBasePositionAndOrientation(body, physicsClientId=c)[0]
            p.applyExternalForce(body, -1, [push, 0, 0], x, p.WORLD_FRAME, physicsClientId=c)
            p.applyExternalTorque(body, -1, [0, 0, twist], p.WORLD_FRAME, physicsClientId=c)
            p.stepSimulation(physicsClientId=c)
        v, w = p.getBaseVelocity(body, physicsClientId=c)
        return float(np.hypot(v[0], v[1])), abs(float(w[2]))
    finally:
        p.disconnect(c)


@pytest.mark.parametrize("mu", [0.5, 0.8])
def test_pair_friction_and_torsion_are_the_protocols(mu):
    """PROTOCOL v2 "Contact": Coulomb mu, and a torque bound of mu x 5 mm x f_n about the normal. A ball
    touches at one point, so its spin meets the torsion alone: it stays below 0.8 x the bound and turns
    above 1.25 x. A cube pushed sideways stays below 0.8 mu m g and slides above 1.25 x."""
    fn, l = 9.81, 0.005
    tau = mu * l * fn
    assert _on_floor(True, mu, l, 0.0, 0.8 * tau)[1] < 0.1
    assert _on_floor(True, mu, l, 0.0, 1.25 * tau)[1] > 1.0
    assert _on_floor(False, mu, l, 0.8 * mu * fn, 0.0)[0] < 0.01
    assert _on_floor(False, mu, l, 1.25 * mu * fn, 0.0)[0] > 0.5


def test_flat_fingers_hold_a_cube(cube):
    preset = get_preset("design")
    sc = make_scenario(cube, 2, preset.trial, 1.0, seed=0)
    res = br.run_bullet_trials(cube, sc, SPACE.to_control(SPACE.neutral), preset)
    assert res.grasp.all() and res.shake.all(), (res.grasp, res.shake)
    lift = res.final_position[..., 2] - res.rest_z
    np.testing.assert_allclose(lift, preset.trial.lift_height, atol=5e-3)
    assert res.hold_penetration.max() <= 1e-3  # PROTOCOL v2 "Contact"
    # The cube rests on the floor where the scenario put it (the collision margin adds MARGIN).
    np.testing.assert_allclose(res.rest_z, sc.position[..., 2], atol=br.MARGIN + 3e-4)
    assert res.info["engine"] == "bullet"


def test_protruding_fingers_meet_each_other(cube):
    """Protrusions on both pads and nothing between them: closing stops where they meet (solid fingers
    that collide with each other, as in the MuJoCo reference)."""
    control = np.zeros((2, 5, 5))
    control[:, 1:4, 1:4] = H_MAX
    preset = get_preset("design")
    sc = make_scenario(cube, 1, preset.trial, 0.0, seed=0)
    sc = dataclasses.replace(sc, position=sc.position + np.array([0.3, 0.0, 0.0]))
    res = br.run_bullet_trials(cube, sc, control, preset)
    v, w = np.meshgrid(np.linspace(-FINGER_WIDTH / 2, FINGER_WIDTH / 2, 81),
                       np.linspace(-FINGER_HEIGHT / 2, FINGER_HEIGHT / 2, 121), indexing="ij")
    reach = (field(control[0], v, w)[0] + field(control[1], v, w)[0]).max()
    expected = (OPEN_GAP - reach) / 2
    # Bullet's 1 mm margin on the fingers' hulls is eroded away first: within 0.5 mm, not 1 mm short.
    assert res.final_slide[0, 0] == pytest.approx(expected, abs=5e-4)
    assert not res.grasp.any()


def test_bad_inputs_name_themselves(cube):
    preset = get_preset("design")
    sc = make_scenario(cube, 1, preset.trial, 0.0, seed=0)
    control = SPACE.to_control(SPACE.neutral)
    with pytest.raises(ValueError, match="dt"):
        br.run_bullet_trials(cube, sc, control, preset, dt=0.01)
    with pytest.raises(ValueError, match="margin"):
        br.run_bullet_trials(cube, sc, control, preset, margin=-1.0)
    with pytest.raises(ValueError, match="control"):
        br.run_bullet_trials(cube, sc, control[0], preset)


def test_the_pinch_holds_what_coulomb_friction_holds(cube):
    """Flat fingers pressing F_grip each carry at most 2 mu F_grip of the cube's weight and the lift's
    acceleration (peak 1.6 m/s^2): the bound is 1.32 kg at the design preset. 1.2 kg is held, 1.45 kg is
    not (the fingers' friction reaches the hand's links, which pybullet sets apart from bodies)."""
    preset = get_preset("design")
    sc = make_scenario(cube, 2, preset.trial, 0.0, seed=0)
    sc = dataclasses.replace(sc, mass=np.array([[1.2, 1.45]]))
    res = br.run_bullet_trials(cube, sc, SPACE.to_control(SPACE.neutral), preset)
    assert res.grasp.tolist() == [[True, False]]
