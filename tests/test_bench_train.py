"""The training benchmark: its statistics, its options, and a smoke run."""

from __future__ import annotations

import json

import pytest

from benchmarks.bench_train import main, parse_sets, permutation_p


def test_permutation_p_is_exact():
    # Fully separated groups of 3: only the 2 extreme splits of 20 are as far.
    assert permutation_p([1.0, 1.0, 1.0], [0.0, 0.0, 0.0]) == pytest.approx(2 / 20)
    assert permutation_p([0.5, 0.2, 0.9], [0.5, 0.2, 0.9]) == 1.0


def test_set_options_parse_to_typed_values():
    got = parse_sets(["worlds=1", "fused-adam=false", "updates_per_frame=0.5"])
    assert got == {"worlds": 1, "fused_adam": False, "updates_per_frame": 0.5}
    with pytest.raises(SystemExit):
        parse_sets(["worlds"])


def test_quick_speed_run_reports_frames_and_stages(tmp_path, capsys):
    pytest.importorskip("torchrl")
    out = tmp_path / "speed.json"
    assert main(["speed", "--quick", "--algos", "ddqn,mappo", "--out", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [r["algo"] for r in rows] == ["ddqn", "mappo"]
    for r in rows:
        assert r["frames"] >= 600 and r["fps"] > 0 and r["cpu_fps"] > 0
        assert {"env", "policy", "update"} <= set(r["stage_us"])
    assert "frames/s" in capsys.readouterr().out


def test_permutation_p_samples_large_pools():
    a, b = [0.9] * 12 + [0.8] * 4, [0.1] * 12 + [0.2] * 4
    assert permutation_p(a, b, draws=2_000) < 0.01
    assert permutation_p(a, a, draws=2_000) == 1.0
