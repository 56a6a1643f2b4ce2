import json

import numpy as np
import pytest

from wgripper.learn.data import DatasetConfig, generate_dataset, load_columns
from wgripper.learn.train import TrainConfig, load_model, train


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory, device):
    out = tmp_path_factory.mktemp("gen")
    meta = generate_dataset(DatasetConfig(families=("mugs",), designs=8, objects_per_family=10, workers=1,
                                          device=device), out)
    return out, meta


def test_dataset_columns_and_splits(small_dataset):
    out, meta = small_dataset
    data = load_columns(out)
    n = len(data["grasp"])
    assert n == meta["rows"] == 8 * 10
    assert data["design"].shape == (n, 50) and data["object_points"].shape == (n, 128, 3)
    assert set(np.unique(data["split"])) <= {"train", "new_gripper", "new_object", "new_both", "near_gripper"}
    assert {"train", "new_gripper", "new_object"} <= set(np.unique(data["split"]))
    # Held-out designs never appear in the train split.
    new = set(meta["new_designs"])
    assert not any(d in new for d in data["design_id"][data["split"] == "train"])
    # Leak-free: every new-gripper design lies at least the stated distance from every training design.
    rule = meta["split_rule"]
    assert rule["distance"] == 1.0 and rule["least_distance_to_training"] >= 1.0
    train_d = data["design"][data["split"] == "train"].astype(float)
    new_d = data["design"][np.isin(data["split"], ["new_gripper", "new_both"])].astype(float)
    gaps = np.linalg.norm(new_d[:, None] - train_d[None], axis=-1).min(1)
    assert gaps.min() >= 1.0 - 1e-5
    from wgripper.config import PROTOCOL_VERSION

    saved = json.loads((out / "meta.json").read_text())
    assert saved["protocol_version"] == PROTOCOL_VERSION and saved["design_space"]["grid"] == [5, 5]


def test_train_writes_a_model_that_loads_weights_only(small_dataset, tmp_path, torch_device):
    out, _ = small_dataset
    rep = train(TrainConfig(epochs=1, hidden=16, steps=1), out, tmp_path / "m", progress=False, device=torch_device)
    assert {"new_gripper", "new_object"} <= set(rep["metrics"])
    model, cfg = load_model(tmp_path / "m")
    assert cfg.hidden == 16 and (tmp_path / "m" / "curves.png").is_file()
    from wgripper.config import PROTOCOL_VERSION

    from wgripper.config import CONTACT_REVISION

    recorded = json.loads((tmp_path / "m" / "model.json").read_text())
    assert recorded["protocol_version"] == PROTOCOL_VERSION and recorded["design_space"]["mirrored"] is False
    # The contact revision of the training data, from the dataset's meta.json (made now: the current one).
    assert recorded["contact_revision"] == CONTACT_REVISION
    saved = json.loads((tmp_path / "m" / "report.json").read_text())
    assert saved["train_rows"] == rep["train_rows"]


def test_missing_dataset_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="gen dataset"):
        load_columns(tmp_path)
    # A dataset folder that does not exist is named as missing, not taken for an old dataset of PROTOCOL v1.
    with pytest.raises(FileNotFoundError, match="no such folder"):
        train(TrainConfig(epochs=1), tmp_path / "nothing", tmp_path / "m", progress=False)
    assert not (tmp_path / "m").exists()


def test_resumed_training_continues_exactly(small_dataset, tmp_path, torch_device):
    import torch

    out, _ = small_dataset
    cfg = TrainConfig(epochs=3, hidden=16, steps=1)
    straight = train(cfg, out, tmp_path / "a", progress=False, device=torch_device)
    part = train(cfg, out, tmp_path / "b", progress=False, stop_after=1, device=torch_device)
    assert part["stopped_after"] == 1
    resumed = train(cfg, out, tmp_path / "b", progress=False, resume=True, device=torch_device)
    assert [h["train_loss"] for h in resumed["history"]] == [h["train_loss"] for h in straight["history"]]
    a, _ = load_model(tmp_path / "a")
    b, _ = load_model(tmp_path / "b")
    assert all(torch.equal(p, q) for p, q in zip(a.state_dict().values(), b.state_dict().values()))
    with pytest.raises(ValueError, match="another config"):
        train(TrainConfig(epochs=4, hidden=16, steps=1), out, tmp_path / "b", progress=False, resume=True,
              device=torch_device)


def test_dataset_gathers_logged_trials_of_a_run(tmp_path, device):
    from wgripper.search.design_run import BUDGETS, DesignRunConfig, run_design

    run = tmp_path / "run"
    run_design(DesignRunConfig(dataset="boxes", dataset_count=5, seed=1, workers=1, search=BUDGETS["tiny"],
                               device=device), run, evaluate=False)
    meta = generate_dataset(DatasetConfig(families=("boxes",), designs=4, objects_per_family=5, workers=1,
                                          logs_per_run=10, device=device), tmp_path / "d", runs=[run])
    data = load_columns(tmp_path / "d")
    assert meta["rows"] == 4 * 5 + 10 and meta["logged_rows"] == 10
    logged = data["design_id"] == -1
    assert logged.sum() == 10 and set(data["split"][logged]) <= {"train", "new_gripper"}
    assert np.isfinite(data["object_points"][logged]).all()
    # The logged rows carry the logs' labels and designs.
    import glob

    logs = [np.load(f) for f in sorted(glob.glob(str(run / "trials" / "gen_*.npz")))]
    designs = np.concatenate([lg["design"] for lg in logs])
    assert all((designs == u).all(axis=1).any() for u in data["design"][logged])

    # Whole scenarios of the logs join as scenarios: every design a generation simulated on one object and
    # pose, paired for the ranking loss, beside the pool's scenarios and apart from them.
    from wgripper.learn.data import add_log_scenarios
    from wgripper.learn.train import scenario_groups, scenario_keys

    meta2 = add_log_scenarios(tmp_path / "d", tmp_path / "d2", [run], 3, seed=0)
    both = load_columns(tmp_path / "d2")
    from collections import Counter

    # A log's scenarios: the population, mean and incumbent at the generation's d (a curriculum run also
    # judges the mean and incumbent at D: scenarios of two).
    sizes = set()
    for lg in logs:
        sizes |= set(Counter(zip(lg["object_name"], lg["trial"], lg["difficulty"])).values())
    added = len(both["grasp"]) - meta["rows"]
    assert meta2["logged_scenarios"]["scenarios"] == 3 and added == meta2["logged_scenarios"]["rows"]
    keys = scenario_keys(both)
    old_keys = scenario_keys(data)
    assert np.array_equal(keys[: meta["rows"]], old_keys)  # the dataset's own scenarios keep their ids
    new_groups = scenario_groups(keys, np.arange(meta["rows"], len(keys)))
    assert len(new_groups) == 3 and sum(map(len, new_groups)) == added and {len(g) for g in new_groups} <= sizes
    assert not set(keys[meta["rows"]:]) & set(old_keys[old_keys >= 0])
    for g in new_groups:  # one cloud, one shake speed, the generation's designs
        assert (both["object_points"][g] == both["object_points"][g[0]]).all()
        assert len(set(both["difficulty"][g])) == 1
    assert np.array_equal(both["split"][: meta["rows"]], data["split"])  # judged on the same rows as before
    assert set(both["split"][meta["rows"]:]) <= {"train", "near_gripper"}
    held = np.isin(data["split"], ["new_gripper", "new_both"])
    trained = both["split"][meta["rows"]:] == "train"
    if held.any() and trained.any():  # leak-free: no logged training design near a held-out one
        gaps = np.linalg.norm(both["design"][meta["rows"]:][trained][:, None].astype(float)
                              - data["design"][held][None].astype(float), axis=-1).min(1)
        assert gaps.min() >= meta["split_rule"]["distance"] - 1e-5
    other = tmp_path / "other"
    import shutil

    shutil.copytree(run, other)
    cfg_text = (other / "config.toml").read_text()
    (other / "config.toml").write_text(cfg_text.replace('contact_revision = "', 'contact_revision = "0.'))
    with pytest.raises(ValueError, match="contact revision"):
        add_log_scenarios(tmp_path / "d", tmp_path / "d3", [other], 3)


def test_mirror_swaps_fingers_and_is_an_involution():
    import torch

    from wgripper.learn.train import mirror_x

    pts = torch.randn(3, 5, 3)
    flags = torch.tensor([0, 0, 1, 1, 2]).expand(3, -1)
    rows = torch.tensor([True, False, True])
    p1, f1 = mirror_x(pts, flags, rows)
    assert torch.equal(p1[1], pts[1]) and torch.equal(f1[1], flags[1])
    assert torch.equal(p1[0, :, 0], -pts[0, :, 0]) and torch.equal(p1[0, :, 1:], pts[0, :, 1:])
    assert f1[0].tolist() == [1, 1, 0, 0, 2]
    p2, f2 = mirror_x(p1, f1, rows)
    assert torch.equal(p2, pts) and torch.equal(f2, flags)


def test_train_refuses_a_dataset_of_another_protocol_version(small_dataset, tmp_path):
    import shutil

    from wgripper.config import PROTOCOL_VERSION

    out, _ = small_dataset
    old = tmp_path / "old"
    shutil.copytree(out, old)
    meta = json.loads((old / "meta.json").read_text())
    for edit in ({**meta, "protocol_version": 1}, {k: v for k, v in meta.items() if k != "protocol_version"}):
        (old / "meta.json").write_text(json.dumps(edit))
        with pytest.raises(ValueError, match=f"PROTOCOL v1, but this wgripper implements PROTOCOL v{PROTOCOL_VERSION}"):
            train(TrainConfig(epochs=1, hidden=8, steps=1), old, tmp_path / "m", progress=False)
    assert not (tmp_path / "m").exists()


def test_dataset_refuses_a_run_of_another_protocol_version(tmp_path):
    from wgripper.config import PROTOCOL_VERSION
    from wgripper.gripper.design import DesignSpace
    from wgripper.gripper.io import save_design
    from wgripper.search.design_run import CONFIG, DesignRunConfig

    run = tmp_path / "v1run"
    run.mkdir()
    (run / CONFIG).write_text("\n".join(ln for ln in DesignRunConfig().to_toml().splitlines()
                                         if not ln.startswith("protocol_version")))
    save_design(run / "best_design.json", DesignSpace().neutral, DesignSpace())
    with pytest.raises(ValueError, match=f"PROTOCOL v1, but this wgripper implements PROTOCOL v{PROTOCOL_VERSION}"):
        generate_dataset(DatasetConfig(families=("boxes",), designs=4, objects_per_family=5, workers=1),
                         tmp_path / "d", runs=[run])
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("kw, field", [({"epochs": 0}, "epochs"), ({"batch": 0}, "batch"), ({"hidden": -1}, "hidden"),
                                       ({"steps": 0}, "steps"), ({"threads": 0}, "threads"), ({"lr": 0.0}, "lr"),
                                       ({"lr_nodes": float("nan")}, "lr_nodes"), ({"val_fraction": 0.0}, "val_fraction"),
                                       ({"model": "mlp"}, "model"), ({"pair_weight": -1.0}, "pair_weight"),
                                       ({"pair_weight": float("inf")}, "pair_weight"),
                                       ({"pair_groups": 0}, "pair_groups")])
def test_train_config_refuses_bad_values_naming_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        TrainConfig(**kw)


@pytest.mark.parametrize("kw, field", [({"designs": 0}, "designs"), ({"designs": 1}, "designs"),
                                       ({"objects_per_family": 0}, "objects_per_family"),
                                       ({"object_points": 0}, "object_points"), ({"workers": 0}, "workers"),
                                       ({"logs_per_run": -1}, "logs_per_run"), ({"difficulties": ()}, "difficulties"),
                                       ({"new_gripper_fraction": 0.0}, "new_gripper_fraction"),
                                       ({"families": ()}, "families"), ({"device": "gpu"}, "device")])
def test_dataset_config_refuses_bad_values_naming_the_field(kw, field):
    with pytest.raises(ValueError, match=field):
        DatasetConfig(**kw)


def test_design_split_holds_out_whole_clusters_and_keeps_near_twins_out_of_every_split():
    from wgripper.learn.data import assign_splits, design_split

    rng = np.random.default_rng(0)
    a = np.clip(0.2 + rng.normal(0, 0.02, (30, 50)), 0, 1)  # a tight cluster around 0.2 (neutral's, say)
    b = np.clip(0.8 + rng.normal(0, 0.02, (30, 50)), 0, 1)  # another, far from it
    designs = np.concatenate([a, b, b[:5]])  # repeated rows of a design are one design
    known = np.zeros(len(designs), bool)
    known[0] = True  # a's cluster is never held out
    held, near, info = design_split(designs, 0.3, 1.0, 3.0, seed=0, known=known)
    assert not held[:30].any() and held[30:].all() and not near.any()
    assert info["designs"] == 60 and info["held_out_designs"] == 30 and info["clusters"] == 2
    gaps = np.linalg.norm(b[:, None] - a[None], axis=-1).min(1)
    assert info["least_distance_to_training"] == pytest.approx(gaps.min()) and gaps.min() > 1.0
    split = assign_splits(held, near, np.arange(len(designs)) % 2 == 0)
    assert set(split[:30]) == {"train", "new_object"} and set(split[30:]) == {"new_gripper", "new_both"}
    # Clusters smaller than the spread of b: what is held out of b lies next to what is left of it, so
    # it is near, kept out of training and of the tests; nothing is a new gripper.
    held, near, info = design_split(designs, 0.3, 1.0, 0.05, seed=3, known=known)
    assert held.any() and (near == held).all() and info["least_distance_to_training"] is None
    assert set(assign_splits(held, near, np.ones(len(designs), bool))[held]) == {"near_gripper"}
    with pytest.raises(ValueError, match="new_gripper_distance"):
        design_split(designs, 0.3, -1.0, 3.0, seed=0)


def test_resplit_keeps_every_row_and_label_and_records_the_rule(small_dataset, tmp_path):
    from wgripper.learn.data import read_meta, resplit_dataset

    out, _ = small_dataset
    meta = resplit_dataset(out, tmp_path / "lf", fraction=0.3, distance=0.5, region=2.0, seed=1)
    old, new = load_columns(out), load_columns(tmp_path / "lf")
    for k in ("design", "object_points", "grasp", "shake", "difficulty"):
        np.testing.assert_array_equal(old[k], new[k])
    # Objects keep their split; only the design side moves.
    kept = new["split"] != "near_gripper"
    assert kept.sum() > 0 and (np.isin(old["split"], ["train", "new_gripper"])[kept]
                               == np.isin(new["split"], ["train", "new_gripper"])[kept]).all()
    assert read_meta(tmp_path / "lf")["split_rule"] == meta["split_rule"] and meta["resplit_from"] == str(out)
    assert meta["config"]["new_gripper_distance"] == 0.5
    held = set(meta["new_designs"])
    assert not any(d in held for d in new["design_id"][new["split"] == "train"])


def test_scenario_keys_name_the_rows_that_share_an_object_pose_and_shake(small_dataset):
    from wgripper.learn.train import scenario_groups, scenario_keys

    out, _ = small_dataset
    data = load_columns(out)
    keys = scenario_keys(data)
    assert (keys >= 0).all()  # every simulated row shares its scenario with the rest of its chunk
    groups = scenario_groups(keys, np.arange(len(keys)))
    assert sum(len(g) for g in groups) == len(keys) and all(len(g) == 2 for g in groups)  # 8 designs in 4 chunks
    for g in groups:
        assert len(set(data["design_id"][g])) == len(g) and len(set(data["object_id"][g])) == 1
        assert len(set(data["difficulty"][g])) == 1
        assert (data["object_points"][g] == data["object_points"][g[0]]).all()  # one pose
    # Rows of a trial log (design_id -1) share no scenario.
    logged = {**data, "design_id": np.full(len(keys), -1)}
    assert (scenario_keys(logged) == -1).all() and scenario_groups(scenario_keys(logged), np.arange(len(keys))) == []


def test_paired_auc_counts_only_pairs_within_a_scenario():
    from wgripper.learn.train import paired_auc, ranking_pairs

    keys = np.array([0, 0, 0, 1, 1, 2, -1, -1])
    y = np.array([1, 0, 0, 1, 0, 1, 1, 0])
    # Scenario 0: the positive above one negative, tied with the other; scenario 1 the wrong way round;
    # scenario 2 has no pair; the rows without a scenario are left out whatever they predict.
    p = np.array([0.6, 0.2, 0.6, 0.1, 0.9, 0.5, 0.0, 1.0])
    share, pairs = paired_auc(keys, y, p)
    assert pairs == 3 and share == pytest.approx((1 + 0.5 + 0) / 3)
    assert paired_auc(keys, y, np.full(8, 0.3)) == (0.5, 3)  # a constant knows nothing
    assert np.isnan(paired_auc(keys, np.ones(8), p)[0])
    better, worse, label = ranking_pairs(np.array([[1, 0], [0, 0], [1, 1], [0, 1]]), [2, 2])
    assert sorted(zip(better, worse, label)) == [(0, 1, 0), (2, 3, 0)]  # only grasp differs in both


def test_paired_auc_within_a_distance_keeps_only_near_pairs():
    from wgripper.learn.train import paired_auc

    keys = np.array([0, 0, 0, 1, 1])
    y = np.array([1, 0, 0, 1, 0])
    designs = np.array([[0.0, 0.0], [0.3, 0.0], [2.0, 0.0], [1.0, 1.0], [1.0, 1.5]])
    # Scenario 0: the positive is ordered wrong against its near negative (0.3 away), right against the far
    # one (2.0 away); scenario 1's pair (0.5 apart) is ordered right.
    p = np.array([0.5, 0.7, 0.1, 0.9, 0.2])
    assert paired_auc(keys, y, p) == (pytest.approx(2 / 3), 3)
    assert paired_auc(keys, y, p, designs, within=1.0) == (0.5, 2)
    assert paired_auc(keys, y, p, designs, within=0.4) == (0.0, 1)
    assert np.isnan(paired_auc(keys, y, p, designs, within=0.1)[0])


def test_ranking_loss_trains_and_is_refused_without_scenarios_that_differ(small_dataset, tmp_path, torch_device):
    import shutil

    out, _ = small_dataset
    data = load_columns(out)
    cfg = TrainConfig(epochs=2, hidden=16, steps=1, pair_weight=1.0, pair_groups=2)
    same = tmp_path / "same"
    shutil.copytree(out, same)
    np.savez(same / "gen_dataset.npz", **{**data, "grasp": np.ones_like(data["grasp"]),
                                          "shake": np.ones_like(data["shake"])})
    with pytest.raises(ValueError, match="pair_weight > 0 needs"):
        train(cfg, same, tmp_path / "m0", progress=False, device=torch_device)
    # Designs 0-3 hold and 4-7 drop: every chunk (designs c and c + 4) differs on every object.
    split = tmp_path / "split"
    shutil.copytree(out, split)
    np.savez(split / "gen_dataset.npz", **{**data, "grasp": data["design_id"] < 4, "shake": data["design_id"] < 4})
    rep = train(cfg, split, tmp_path / "m", progress=False, device=torch_device)
    assert all(h["pair_loss"] > 0 for h in rep["history"])
    shake = rep["metrics"]["train"]["shake"]
    assert shake["pairs"] > 0 and 0.0 <= shake["paired_auc"] <= 1.0
    assert 0 <= shake["pairs_near"] <= shake["pairs"]  # the near pairs are some of them
    _, loaded = load_model(tmp_path / "m")
    assert loaded.pair_weight == 1.0 and loaded.pair_groups == 2
