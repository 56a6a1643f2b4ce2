"""The seed table of scripts/reproduce_fig2.py (wgripper.search.compare): spread over seeds, and the method
chosen on training scores only."""

import pytest

from wgripper.search import compare as fig2


def _run(method, seed, gain, train, mj=None):
    row = {"dataset": "boxes", "method": method, "seed": seed, "neutral": {"score": 0.5},
           "designed": {"score": 0.5 + gain}, "gain": {"score": gain, "score_ci": [gain - 0.05, gain + 0.05]},
           "train_score": train, "wall_s": 600.0, "simulated_trials": 46080 if method in ("es", "cl") else 1440}
    if mj is not None:
        row["mujoco_gain"] = {"score": mj, "score_ci": [mj - 0.01, mj + 0.01]}
        row["replay_gain"] = {"score": gain, "score_ci": [gain - 0.05, gain + 0.05]}
    return row


def test_selection_uses_training_scores_never_test_gains():
    # Seed 0: CL has the higher test gain but the lower training score, so ES is selected.
    runs = {"a": _run("es", 0, 0.10, 0.9, 0.05), "b": _run("cl", 0, 0.30, 0.8, 0.20),
            "c": _run("es", 1, 0.20, 0.7, 0.15), "d": _run("cl", 1, 0.00, 0.9, 0.00),
            # The learned model's runs record a check's score, not one at D on every training object: they
            # stand in the table but never in "selected".
            "e": _run("gen", 0, 0.50, 0.99), "f": _run("gen", 1, 0.50, 0.99)}
    table = fig2.aggregate(runs, [0, 1], ["es", "cl", "gen"])["boxes"]
    assert table["selected"]["methods"] == ["es", "cl"]
    assert table["selected"]["gain"]["per_seed"] == [0.10, 0.00]
    assert table["es"]["gain"] == {"mean": pytest.approx(0.15), "min": 0.10, "max": 0.20, "per_seed": [0.10, 0.20]}
    assert table["es"]["gain_ci_excludes_zero"] == 2 and table["cl"]["gain_ci_excludes_zero"] == 1
    assert table["es"]["mujoco_gain"]["per_seed"] == [0.05, 0.15] and table["es"]["mujoco_gain_ci_excludes_zero"] == 2
    assert table["gen"]["simulated_trials"]["mean"] == 1440
    md = fig2.markdown_table(fig2.aggregate(runs, [0, 1], ["es", "cl", "gen"]), "default", [0, 1])
    assert ("| boxes | 0.500 | ES | 0.650 | +0.150 [+0.100, +0.200] | 2/2 | +0.150 [+0.100, +0.200] "
            "| +0.100 [+0.050, +0.150] | 2/2 | 600 | 46080 |") in md
    assert "| boxes | 0.500 | GEN | 1.000 | +0.500 [+0.500, +0.500] | 2/2 |" in md


def test_seed_lists_are_checked():
    assert fig2.parse_seeds("0,1,2") == [0, 1, 2]
    for bad, why in (("", "distinct"), ("0,0", "distinct"), ("a", "integers")):
        with pytest.raises(ValueError, match=why):
            fig2.parse_seeds(bad)


def test_the_design_kept_in_mujoco_gets_its_own_row():
    runs = {}
    for seed, (chosen, mj) in enumerate((("flat", 0.0), ("generation 20", 0.09), ("final", 0.05))):
        r = _run("es", seed, 0.03, 0.9, -0.05)
        r["reference"] = {"chosen": chosen, "replay_gain": {"score": 0.0, "score_ci": [-0.01, 0.01]},
                          "mujoco_gain": {"score": mj, "score_ci": [mj - 0.02 if mj else 0.0, mj + 0.02]}}
        runs[f"s{seed}"] = r
    table = fig2.aggregate(runs, [0, 1, 2], ["es"])["boxes"]["es"]
    assert table["reference"]["chosen"] == ["flat", "generation 20", "final"]
    assert table["reference"]["mujoco_gain"]["per_seed"] == [0.0, 0.09, 0.05]
    assert table["reference"]["mujoco_gain_ci_excludes_zero"] == 2
    md = fig2.markdown_table({"boxes": {"es": table}}, "default", [0, 1, 2])
    assert ("| boxes | | ES, kept in MuJoCo (flat, generation 20, final) | | | | +0.000 [+0.000, +0.000] "
            "| +0.047 [+0.000, +0.090] | 2/3 | | |") in md
    # A table where one seed lacks the stage has no such row.
    del runs["s2"]["reference"]
    assert "reference" not in fig2.aggregate(runs, [0, 1, 2], ["es"])["boxes"]["es"]


def test_the_second_references_gain_is_carried_where_every_seed_has_it():
    runs = {}
    for seed, b in enumerate((0.04, -0.02, 0.10)):
        r = _run("es", seed, 0.05, 0.9, 0.03)
        r["bullet_gain"] = {"score": b, "score_ci": [b - 0.03, b + 0.03]}
        runs[f"s{seed}"] = r
    table = fig2.aggregate(runs, [0, 1, 2], ["es"])["boxes"]["es"]
    assert table["bullet_gain"]["per_seed"] == [0.04, -0.02, 0.10]
    assert table["bullet_gain_ci_excludes_zero"] == 2
    md = fig2.markdown_table({"boxes": {"es": table}}, "default", [0, 1, 2])
    assert "| boxes | ES | +0.040 [-0.020, +0.100] | 2/3 |" in md
    del runs["s1"]["bullet_gain"]
    assert "bullet_gain" not in fig2.aggregate(runs, [0, 1, 2], ["es"])["boxes"]["es"]
    # A report's gains: Bullet's only where the report replayed it.
    g = {"wgripper": {"score": 0.1, "score_ci": [0.0, 0.2]}, "mujoco": {"score": 0.05, "score_ci": [0.0, 0.1]}}
    assert set(fig2.engine_gains(g)) == {"replay_gain", "mujoco_gain"}
    g["bullet"] = {"score": 0.02, "score_ci": [-0.01, 0.05]}
    assert fig2.engine_gains(g)["bullet_gain"] == g["bullet"]
