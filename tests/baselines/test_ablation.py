"""Ablations: variant specs, and one tiny variant beside a heuristic, end to end."""

from __future__ import annotations

import json

import pytest

from baselines.studies.paper.ablation import main, parse_variant


def test_variant_values_take_the_fields_types():
    pytest.importorskip("torchrl")
    name, overrides = parse_variant(
        "v:total_frames=400,lr=0.01,progress=off,observation=paper+goal"
    )
    assert name == "v"
    assert overrides == {
        "total_frames": 400,
        "lr": 0.01,
        "progress": False,
        "observation": "paper+goal",
    }
    assert parse_variant("plain") == ("plain", {})
    with pytest.raises(ValueError, match="no field 'frames'"):
        parse_variant("v:frames=10")


def test_variants_and_heuristics_are_tested_on_the_same_episodes(tmp_path, capsys):
    pytest.importorskip("torchrl")
    out = tmp_path / "ablation.json"
    small = (
        "tiny:total_frames=200,init_random_frames=50,frames_per_batch=50,"
        "updates_per_frame=0.02,batch_size=16,worlds=10"
    )
    args = ["--setup", "5r×1g", "--episodes", "2", "--variants", small]
    assert main([*args, "--heuristics", "goal", "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert "| tiny |" in table and "| goal | 100 [" in table
    results = json.loads(out.read_text())
    assert [r["name"] for r in results["results"]] == ["goal", "tiny"]
    tiny = results["results"][1]
    assert tiny["frames"] == 200 and tiny["episodes"] == 2
    assert (
        sum(tiny[k] for k in ("success", "collision", "lost", "captured", "timeout"))
        == 2
    )
    assert results["env_version"].startswith("0.")
