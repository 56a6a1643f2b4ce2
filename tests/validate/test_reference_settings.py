"""scripts/reference_settings.py: a report's trials in MuJoCo under other solver settings."""

import importlib.util
import json
from pathlib import Path

import pytest

pytest.importorskip("mujoco")
SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "reference_settings.py"


def _script():
    spec = importlib.util.spec_from_file_location("reference_settings", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_variants_parse_and_bad_ones_name_themselves():
    rs = _script()
    assert rs.parse_variants("dt=1e-4;impratio=100,noslip_iterations=10;") == [
        {"dt": 1e-4}, {"impratio": 100.0, "noslip_iterations": 10}]
    with pytest.raises(ValueError, match="KEY one of"):
        rs.parse_variants("solref=0.01")
    with pytest.raises(ValueError, match="noslip_iterations must be an integer"):
        rs.parse_variants("noslip_iterations=ten")


def test_a_report_replays_under_a_variant(tmp_path, capsys):
    from wgripper.objects.datasets import load_dataset

    name = load_dataset("boxes", count=1).objects[0].name
    report = {"dataset": "boxes", "objects": [{"name": name}], "trials_per_object": 1, "seed": 3,
              "difficulty": 0.0, "preset": "design"}
    (tmp_path / "r.json").write_text(json.dumps(report))
    assert _script().main([str(tmp_path / "r.json"), "--fingers", "flat", "--variants", "impratio=100",
                           "--out", str(tmp_path / "o.json")]) == 0
    out = json.loads((tmp_path / "o.json").read_text())
    (row,) = out["rows"]
    assert row["objects"] == [name] and row["trials"] == 1
    ref, var = row["mujoco"]
    assert ref["settings"] == "reference" and var["settings"] == {"impratio": 100.0}
    # A box lifted without a shake is held by both engines and in both settings, sinking not at all.
    assert ref["grasp"] == var["grasp"] == row["wgripper"]["grasp"] == 1.0
    assert var["agreement_with_reference"] == {"grasp": 1.0, "shake": 1.0}
    assert abs(ref["sink_mm"]) < 2.0
