import pytest

from wgripper.config import (
    SimConfig, TrialConfig, dataclass_from_dict, dataclass_to_dict, get_preset, read_toml, to_toml,
)


def test_presets_match_protocol():
    d, b = get_preset("design").trial, get_preset("bench").trial
    assert (d.grip_force, d.mu, d.mass_mode) == (15.0, 0.5, "density")
    assert (b.grip_force, b.mu, b.mass_min, b.mass_max) == (30.0, 0.8, 0.1, 0.3)
    assert b.difficulties == (0.0, 0.19, 0.38, 0.75)


def test_overrides_and_unknown_fields():
    p = get_preset("bench", grip_force=1.5, dt=5e-4)
    assert p.trial.grip_force == 1.5 and p.sim.dt == 5e-4
    with pytest.raises(ValueError, match="unknown config field"):
        get_preset("bench", gripforce=2)
    # A Preset passes through, and takes further overrides on top of its own.
    assert get_preset(p) is p
    q = get_preset(p, mu=0.3)
    assert q.trial.mu == 0.3 and q.trial.grip_force == 1.5 and q.sim.dt == 5e-4


@pytest.mark.parametrize("kw, msg", [({"mu": -1}, "mu"), ({"grip_force": float("nan")}, "grip_force"),
                                     ({"mass_mode": "heavy"}, "mass_mode"),
                                     ({"close_time": 0}, "close_time must be > 0"), ({"close_time": -0.1}, "close_time"),
                                     ({"lift_height": 0.0}, "lift_height"), ({"max_slide": float("inf")}, "max_slide"),
                                     ({"grasp_margin": 0.0}, "grasp_margin"), ({"shake_radius": -0.01}, "shake_radius"),
                                     ({"fit_clearance": -0.001}, "fit_clearance"),
                                     ({"pose_offset": float("nan")}, "pose_offset"),
                                     ({"torsion_length": -0.005}, "torsion_length")])
def test_bad_values_name_the_field(kw, msg):
    with pytest.raises(ValueError, match=msg):
        TrialConfig(**kw)


def test_toml_round_trip(tmp_path):
    cfg = TrialConfig(grip_force=7.0, difficulties=(0.1, 0.2))
    f = tmp_path / "c.toml"
    f.write_text(to_toml({"trial": dataclass_to_dict(cfg), "sim": dataclass_to_dict(SimConfig())}))
    data = read_toml(f)
    assert dataclass_from_dict(TrialConfig, data["trial"]) == cfg
    assert dataclass_from_dict(SimConfig, data["sim"]) == SimConfig()
    with pytest.raises(ValueError, match="unknown key"):
        dataclass_from_dict(TrialConfig, {"grip": 1})
    (tmp_path / "bad.toml").write_text("x = = 1")
    with pytest.raises(ValueError, match="not valid TOML"):
        read_toml(tmp_path / "bad.toml")


def test_shake_turn_limit():
    import math

    from wgripper.config import TrialConfig

    assert TrialConfig().shake_turn_limit == 180.0 and TrialConfig().shake_turn_cos == 0.0
    assert TrialConfig(shake_turn_limit=30.0).shake_turn_cos == pytest.approx(math.cos(math.radians(15.0)))
    for bad in (-1.0, 181.0, float("nan")):
        with pytest.raises(ValueError, match="shake_turn_limit"):
            TrialConfig(shake_turn_limit=bad)


@pytest.mark.parametrize("kw, msg", [({"finger_sample_spacing": 0.0005}, "finger_sample_spacing"),
                                     ({"edge_sample_spacing": float("nan")}, "edge_sample_spacing"),
                                     ({"edge_sample_cap": 96.0}, "edge_sample_cap"),
                                     ({"hull_sample_cap": -1}, "hull_sample_cap"),
                                     ({"surface_points": 8}, "surface_points")])
def test_sampling_settings_are_checked(kw, msg):
    with pytest.raises(ValueError, match=msg):
        SimConfig(**kw)
    s = SimConfig(surface_points=256, edge_sample_spacing=0.002, edge_sample_cap=1024, hull_sample_cap=64).object_sampling()
    assert (s.surface_points, s.edge_spacing, s.edge_cap, s.hull_cap) == (256, 0.002, 1024, 64)
