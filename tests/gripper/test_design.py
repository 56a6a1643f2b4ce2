import numpy as np
import pytest
import torch

from wgripper.gripper.design import H_MAX, H_MIN, DesignSpace, field
from wgripper.gripper.io import load_design, save_design


def test_neutral_maps_to_flat_fingers():
    s = DesignSpace()
    assert s.size == 50
    np.testing.assert_allclose(s.to_control(s.neutral), 0.0, atol=1e-12)
    m = DesignSpace(mirrored=True)
    assert m.size == 25 and m.to_control(m.neutral).shape == (2, 5, 5)


def test_bounds_map_to_field_limits():
    s = DesignSpace()
    np.testing.assert_allclose(s.to_control(np.zeros(50)), H_MIN)
    np.testing.assert_allclose(s.to_control(np.ones(50)), H_MAX)


@pytest.mark.parametrize("bad, msg", [(np.zeros(49), "length"), (np.full(50, np.nan), "non-finite"),
                                      (np.full(50, 1.5), r"\[0, 1\]"), (np.full(50, -0.1), r"\[0, 1\]")])
def test_bad_design_vectors_are_refused(bad, msg):
    with pytest.raises(ValueError, match=msg):
        DesignSpace().to_control(bad)


def test_torch_and_numpy_fields_agree_and_torch_differentiates(rng):
    s = DesignSpace()
    u = rng.uniform(0, 1, 50)
    v = rng.uniform(-0.02, 0.02, 30)
    w = rng.uniform(-0.03, 0.03, 30)
    c_np = s.to_control(u)
    ut = torch.tensor(u, requires_grad=True)
    c_t = s.to_control(ut)
    h_np = field(c_np[1], v, w)[0]
    h_t = field(c_t[1], torch.tensor(v), torch.tensor(w))[0]
    np.testing.assert_allclose(h_t.detach().numpy(), h_np, atol=1e-12)
    h_t.sum().backward()
    assert ut.grad is not None and ut.grad[25:].abs().sum() > 0 and ut.grad[:25].abs().sum() == 0


def test_design_files_round_trip(tmp_path):
    s = DesignSpace()
    u = np.linspace(0, 1, 50)
    save_design(tmp_path / "d.json", u, s, note="x")
    got, space = load_design(tmp_path / "d.json")
    np.testing.assert_allclose(got, u)
    assert space == s
    (tmp_path / "bad.json").write_text('{"design": [0.1, 0.2]}')
    with pytest.raises(ValueError, match="length 50"):
        load_design(tmp_path / "bad.json")
    with pytest.raises(FileNotFoundError):
        load_design(tmp_path / "missing")


def test_design_space_record_round_trips_and_refuses_another_space(tmp_path):
    for mirrored in (False, True):
        space = DesignSpace(mirrored=mirrored)
        desc = space.describe()
        assert desc == {"kind": "bernstein-heightfield", "grid": [5, 5], "mirrored": mirrored,
                        "h_range_m": [H_MIN, H_MAX]}
        assert DesignSpace.from_description(desc) == space
    with pytest.raises(ValueError, match="grid"):
        DesignSpace.from_description({**DesignSpace().describe(), "grid": [4, 4]})
    with pytest.raises(ValueError, match="h_range_m"):
        DesignSpace.from_description({**DesignSpace().describe(), "h_range_m": [-0.02, 0.02]})
    # A mirrored design expands to the same fingers in the two-finger space.
    m = DesignSpace(mirrored=True)
    u = np.linspace(0.1, 0.9, 25)
    np.testing.assert_array_equal(DesignSpace().to_control(m.expand(u)), m.to_control(u))
    # Saved designs carry the record and load back into their own space.
    save_design(tmp_path / "d.json", u, m)
    v, space = load_design(tmp_path / "d.json")
    assert space == m and np.allclose(v, u)


def test_warped_space_records_expands_and_refuses_other_warps(tmp_path):
    from wgripper.gripper.design import WARP_SIZE

    for mirrored in (False, True):
        space = DesignSpace(mirrored=mirrored, warped=True)
        assert space.size == (25 + WARP_SIZE) * (1 if mirrored else 2)
        assert DesignSpace.from_description(space.describe()) == space
        assert not space.to_warp(space.neutral).any()
        np.testing.assert_array_equal(space.to_control(space.neutral), DesignSpace().to_control(DesignSpace().neutral))
    desc = DesignSpace(warped=True).describe()
    assert desc["kind"] == "warped-heightfield"
    with pytest.raises(ValueError, match="warp"):
        DesignSpace.from_description({**desc, "warp": {**desc["warp"], "bend_range_m": [0.0, 0.03]}})
    with pytest.raises(ValueError, match="kind"):
        DesignSpace.from_description({**desc, "kind": "free-form"})
    # A mirrored warped design is the two-finger warped design with both halves equal.
    m, two = DesignSpace(mirrored=True, warped=True), DesignSpace(warped=True)
    u = np.random.default_rng(0).uniform(size=m.size)
    np.testing.assert_array_equal(two.to_warp(m.expand(u)), m.to_warp(u))
    np.testing.assert_array_equal(two.to_control(m.expand(u)), m.to_control(u))
    with pytest.raises(ValueError, match="warp values"):
        two.validate(np.zeros(50))
    save_design(tmp_path / "w.json", u, m)
    got, space = load_design(tmp_path / "w.json")
    assert space == m and np.allclose(got, u)


def test_torch_warp_matches_numpy_and_differentiates():
    import torch

    space = DesignSpace(warped=True)
    u = np.random.default_rng(1).uniform(size=space.size)
    ut = torch.tensor(u, requires_grad=True)
    np.testing.assert_allclose(space.to_warp(ut).detach().numpy(), space.to_warp(u), atol=1e-12)
    space.to_warp(ut).sum().backward()
    assert ut.grad[:50].abs().sum() == 0 and (ut.grad[50:] > 0).all()
