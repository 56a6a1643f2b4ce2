"""The robustness block: designed and flat fingers at other friction and grip force, on the same trials."""

import numpy as np
import pytest

from wgripper.config import get_preset
from wgripper.gripper.design import DesignSpace
from wgripper.objects.datasets import load_dataset
from wgripper.search.robustness import CONDITIONS, Condition, format_robustness, robustness

SPACE = DesignSpace()


def test_conditions_change_only_friction_and_grip_force():
    base = get_preset("design")
    assert [c.name for c in CONDITIONS] == ["mu 0.3", "mu 0.8", "grip force x0.7", "grip force x1.3"]
    low = CONDITIONS[0].preset(base)
    assert low.trial.mu == 0.3 and low.trial.grip_force == base.trial.grip_force
    strong = CONDITIONS[3].preset(base)
    assert strong.trial.grip_force == pytest.approx(1.3 * base.trial.grip_force) and strong.trial.mu == base.trial.mu
    assert Condition("x", grip_scale=1.0).preset(base) == base


def test_robustness_of_a_tiny_batch_pairs_the_same_trials():
    objs = load_dataset("boxes", count=2)
    u = np.random.default_rng(0).uniform(0.3, 0.7, SPACE.size)
    seen = []
    block = robustness(u, objs, get_preset("design"), SPACE, 1, 1.0, 11, method="es",
                       progress=lambda done, total: seen.append((done, total)))
    assert [r["name"] for r in block["conditions"]] == [c.name for c in CONDITIONS]
    assert seen[0] == (0, 16) and seen[-1] == (16, 16)
    for row in block["conditions"]:
        assert row["neutral"]["trials"] == row["es"]["trials"] == 2
        assert row["gain"]["score"] == pytest.approx(row["es"]["score"] - row["neutral"]["score"])
    assert block["conditions"][1]["mu"] == 0.8 and block["conditions"][2]["grip_force"] == pytest.approx(10.5)
    assert len(format_robustness(block, "es")) == 4
