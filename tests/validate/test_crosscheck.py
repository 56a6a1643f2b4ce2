"""The cross-check report and the bootstrap over objects it uses."""

import numpy as np
import pytest

from wgripper.stats import bootstrap_over_objects


def test_bootstrap_is_seeded_paired_and_covers_the_mean():
    x = np.random.default_rng(0).integers(0, 2, (12, 4)).astype(float)
    m, lo, hi = bootstrap_over_objects(x, 2000, seed=1)
    assert m == pytest.approx(x.mean()) and lo <= m <= hi
    assert bootstrap_over_objects(x, 2000, seed=1) == (m, lo, hi)
    # Leading axes share the resampling: the interval of x - x is exactly zero.
    ms, los, his = bootstrap_over_objects(np.stack([x, x - x]), 500, seed=2)
    assert ms.shape == (2,) and los[1] == his[1] == 0.0
    # A constant is its own interval.
    assert bootstrap_over_objects(np.full((3, 2), 0.5), 100) == (0.5, 0.5, 0.5)
    # Objects, not trials, are the unit: identical objects give a zero-width interval even with nesting off.
    same = np.tile(np.array([0.0, 1.0]), (6, 1))
    _, lo2, hi2 = bootstrap_over_objects(same, 500, nested=False)
    assert lo2 == hi2 == 0.5
    with pytest.raises(ValueError, match="values"):
        bootstrap_over_objects(np.zeros(4))


def test_crosscheck_reports_labels_of_both_engines(bench):
    pytest.importorskip("mujoco")
    from wgripper.gripper.design import DesignSpace
    from wgripper.validate.crosscheck import crosscheck

    space = DesignSpace()
    objs = bench.objects[:2]
    u = np.clip(space.neutral + np.random.default_rng(0).normal(0.0, 0.05, space.size), 0.0, 1.0)
    calls = []
    rep = crosscheck(objs, u, 2, "design", difficulty=0.0, seed=0, nudge=1e-4, resamples=200,
                     progress_fn=lambda stage, done, total: calls.append((stage, done, total)))
    assert calls[0] == ("object geometry", 0, 2) and ("object geometry", 2, 2) in calls
    for stage in ("mujoco:flat", "mujoco:designed", "mujoco_nudged:flat"):
        assert (stage, 0, 4) in calls and (stage, 4, 4) in calls
    assert len(rep["trials"]) == 4
    from wgripper.config import CONTACT_REVISION, PROTOCOL_VERSION

    assert (rep["protocol_version"], rep["contact_revision"]) == (PROTOCOL_VERSION, CONTACT_REVISION)
    row = rep["trials"][0]
    assert row["object"] == objs[0].name and row["trial"] == 0
    for k in ("flat", "designed"):
        assert set(row[k]) == {"wgripper", "mujoco", "mujoco_nudged"}
        assert set(row[k]["mujoco"]) == {"grasp", "shake"}
        assert 0.0 <= rep["agreement"][k]["grasp"] <= 1.0
        assert 0.0 <= rep["self_agreement"][k]["shake"] <= 1.0
        # a cube held hard does not care about a 0.1 mm nudge, in wgripper either
        assert rep["wgripper_self_agreement"][k]["grasp"] == 1.0
        for engine in ("wgripper", "mujoco"):
            assert rep["success"][engine][k]["trials"] == 4
    for engine in ("wgripper", "mujoco"):
        g = rep["gain"][engine]
        assert g["score_ci"][0] <= g["score"] <= g["score_ci"][1]
    assert rep["finger_pieces"]["flat"]["pieces"] == [1, 1]
    assert rep["finger_pieces"]["designed"]["max_deviation_mm"] <= 0.5
    assert [o["representation"] for o in rep["objects"]] == ["hull", "hull"]
    # the bench objects are convex: their hulls fill nothing (the sampled surface lies on the hull)
    assert all(0.0 <= o["fill_mm"]["p99"] <= o["fill_mm"]["max"] < 0.05 for o in rep["objects"])
    assert rep["timing"]["mujoco_trials_per_s"] > 0


def test_a_run_of_another_protocol_version_is_refused(tmp_path):
    # Its labels would be this version's: the replay refuses it before simulating anything.
    from wgripper.config import PROTOCOL_VERSION
    from wgripper.search.design_run import DesignRunConfig
    from wgripper.validate.crosscheck import crosscheck_run

    run = tmp_path / "old"
    run.mkdir()
    text = DesignRunConfig(dataset="boxes").to_toml()
    assert f"protocol_version = {PROTOCOL_VERSION}" in text
    (run / "config.toml").write_text(text.replace(f"protocol_version = {PROTOCOL_VERSION}", "protocol_version = 2"))
    with pytest.raises(ValueError, match=f"PROTOCOL v2, but this wgripper implements PROTOCOL v{PROTOCOL_VERSION}"):
        crosscheck_run(run, 2)
    with pytest.raises(FileNotFoundError, match="not a design run"):
        crosscheck_run(tmp_path / "missing", 2)


def test_turn_in_hand_measures_rotation_from_the_grasp_test():
    from scipy.spatial.transform import Rotation

    from wgripper.validate.crosscheck import turn_in_hand

    times = np.array([1.9, 2.0, 2.5, 3.0])
    # Two trials: one turns 60 degrees about x and back to 10; one is still, then turns 25 about z.
    angles = [[(5, "x"), (0, "x"), (60, "x"), (10, "x")], [(0, "z"), (0, "z"), (0, "z"), (25, "z")]]
    base = Rotation.from_euler("y", 20, degrees=True)  # whatever the orientation at the grasp test
    quat = np.stack([[(Rotation.from_euler(ax, a, degrees=True) * base).as_quat() for a, ax in trial]
                     for trial in angles], axis=1)  # [4 times, 2 trials, 4]
    quat[:, 1] *= -1.0  # q and -q are the same orientation
    final, most, axis = turn_in_hand(times, quat)
    np.testing.assert_allclose(final, [10.0, 25.0], atol=1e-6)
    np.testing.assert_allclose(most, [60.0, 25.0], atol=1e-6)
    np.testing.assert_allclose(np.abs(axis), [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-9)
    with pytest.raises(ValueError, match="no sample at t = 2.0"):
        turn_in_hand(times + 0.05, quat)


def test_crosscheck_with_the_second_reference(bench):
    """bullet=True: Bullet's labels beside the other two in every row, its agreement with each, its success
    and its gain with an interval over objects."""
    pytest.importorskip("mujoco")
    pytest.importorskip("pybullet")
    from wgripper.gripper.design import DesignSpace
    from wgripper.validate.crosscheck import crosscheck

    space = DesignSpace()
    objs = bench.objects[:2]
    rep = crosscheck(objs, space.neutral, 1, "design", difficulty=0.0, seed=0, resamples=100, bullet=True)
    assert len(rep["trials"]) == 2
    for k in ("flat", "designed"):
        assert set(rep["trials"][0][k]) == {"wgripper", "mujoco", "bullet"}
        # flat fingers on both sides, a cube held hard without a shake: every engine holds it
        assert rep["success"]["bullet"][k]["grasp"] == 1.0
        assert rep["agreement_bullet"][k]["mujoco"]["grasp"] == 1.0
    assert rep["gain"]["bullet"]["score"] == 0.0
    assert rep["bullet"]["engine"] == "bullet"
    assert rep["consensus"]["flat"]["grasp"] == {"trials": 2, "consensus": 1.0, "agreement": 1.0}


def test_crosscheck_replays_a_warped_design_warped_in_both_references(bench):
    """A warped design's fingers reach MuJoCo and Bullet warped (their pieces follow the warp: more of them than the
    relief's), and the report records the space."""
    pytest.importorskip("mujoco")
    pytest.importorskip("pybullet")
    from wgripper.gripper.design import DesignSpace
    from wgripper.validate.crosscheck import crosscheck

    space = DesignSpace(warped=True)
    u = space.neutral.copy()
    u[50 + 6] = 1.0  # the left tip curls 15 mm in
    rep = crosscheck(bench.objects[:1], u, 1, "design", difficulty=0.0, seed=0, resamples=100, space=space,
                     bullet=True)
    assert rep["design_space"]["kind"] == "warped-heightfield"
    # Flat fingers are one box each; the warped left finger is cut into pieces within the field tolerance, the
    # unwarped right one stays a box.
    assert rep["finger_pieces"]["flat"]["pieces"] == [1, 1]
    left, right = rep["finger_pieces"]["designed"]["pieces"]
    assert left > 1 and right == 1 and rep["finger_pieces"]["designed"]["max_deviation_mm"] <= 0.5
    assert rep["success"]["mujoco"]["designed"]["trials"] == 1 and rep["bullet"]["engine"] == "bullet"


def test_consensus_agreement_judges_only_where_the_references_agree():
    from wgripper.validate.crosscheck import consensus_agreement

    mj = {"grasp": np.array([1, 1, 0, 0], bool), "shake": np.array([1, 0, 1, 0], bool)}
    bt = {"grasp": np.array([1, 0, 0, 1], bool), "shake": np.array([1, 0, 1, 0], bool)}
    ours = {"grasp": np.array([0, 1, 0, 0], bool), "shake": np.array([1, 1, 1, 1], bool)}
    out = consensus_agreement(ours, mj, bt)
    # grasp: the references agree on trials 0 and 2; ours misses trial 0 and matches trial 2
    assert out["grasp"] == {"trials": 4, "consensus": 0.5, "agreement": 0.5}
    assert out["shake"] == {"trials": 4, "consensus": 1.0, "agreement": 0.5}
    # rows are pooled: the same labels split in two rows give the same figures
    split = [{k: [v[:2], v[2:]] for k, v in d.items()} for d in (ours, mj, bt)]
    assert consensus_agreement(*split) == out
    # references that never agree leave nothing to judge
    none = consensus_agreement(ours, mj, {k: ~v for k, v in mj.items()})
    assert none["grasp"]["agreement"] is None and none["grasp"]["consensus"] == 0.0
    with pytest.raises(ValueError, match="same trials"):
        consensus_agreement({"grasp": ours["grasp"][:3], "shake": ours["shake"]}, mj, bt)
