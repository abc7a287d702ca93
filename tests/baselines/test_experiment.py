"""The one command line: every preset of both studies, a run, segswarm experiment."""

from __future__ import annotations

import signal
import sqlite3
import sys

import pytest

from baselines import run as experiment
from baselines.engine import grid, results
from baselines.studies.marl import presets as marl_presets
from baselines.studies.marl import report as marl_report
from baselines.studies.marl import study as marl_study
from baselines.studies.paper import report as analysis
from baselines.studies.paper import study as paper_study
from baselines.studies.suite import presets as suite_presets
from baselines.studies.suite import report as suite_report
from baselines.studies.suite import study as suite_study


def test_every_preset_of_every_study_is_a_choice():
    entries = experiment.entries()
    assert set(entries) == set(paper_study.PRESETS) | set(
        marl_presets.MARL_PRESETS
    ) | set(suite_presets.SUITE_PRESETS)
    assert entries["suite"].study is suite_study.STUDY
    assert entries["suite"].report is suite_report.report
    assert entries["quick"].study is paper_study.STUDY
    assert entries["quick"].report is analysis.report
    assert entries["marl"].study is marl_study.STUDY
    assert entries["marl"].report is marl_report.report
    assert not set(paper_study.PRESETS) & set(marl_presets.MARL_PRESETS)
    assert not set(suite_presets.SUITE_PRESETS) & set(paper_study.PRESETS)
    assert all(name == e.preset.name for name, e in entries.items())


def test_bad_preset_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit):
        experiment.main(["--preset", "nope"])
    assert "invalid choice" in capsys.readouterr().err


def test_the_learners_are_kept_beside_a_database_kept_elsewhere(tmp_path, capsys):
    pytest.importorskip("torchrl")
    out, db = tmp_path / "out", tmp_path / "store" / "runs.sqlite"
    args = ["--preset", "tiny", "--out", str(out), "--db", str(db), "--workers", "0"]
    assert experiment.main([*args, "--no-report"]) == 0
    ckpt = db.parent / "checkpoints" / "tiny-ddqn-5x1-r0.pt"
    assert ckpt.is_file() and not (out / "checkpoints").exists()
    assert f"\n  {ckpt}  (" in capsys.readouterr().err  # said among the files written
    # A runner on the database finds the learner there: a lost row of its is
    # tested again with it, not trained again.
    learners = sorted((db.parent / "checkpoints").glob("tiny-ddqn-*.pt"))
    assert [p.name for p in learners] == ["tiny-ddqn-5x1-r0.pt", "tiny-ddqn-5x1-r1.pt"]
    table = paper_study.RUNS.name
    first = results.read_rows(db, paper_study.RUNS)
    with sqlite3.connect(db) as con:
        con.execute(f"DELETE FROM {table} WHERE policy = 'ddqn'")
    con.close()
    kept = [p.stat().st_mtime_ns for p in learners]
    assert experiment.main([*args, "--no-report"]) == 0
    assert [p.stat().st_mtime_ns for p in learners] == kept  # none saved again
    timing = ("created", "eval_seconds")
    strip = lambda rows: sorted(  # noqa: E731
        ({k: v for k, v in r.items() if k not in timing} for r in rows),
        key=lambda r: [str(r[k]) for k in paper_study.RUNS.key],
    )
    assert strip(results.read_rows(db, paper_study.RUNS)) == strip(first)


def test_a_partial_run_then_the_rest_and_the_report(tmp_path, capsys):
    pytest.importorskip("torchrl")
    handler = signal.getsignal(signal.SIGTERM)
    out = tmp_path / "tiny"
    args = ["--preset", "tiny", "--out", str(out), "--workers", "0"]
    assert experiment.main([*args, "--max-tasks", "1", "--no-report"]) == 0
    err = capsys.readouterr().err
    assert "[tiny] 1/1 tasks (100%)" in err and "ddqn train=5r×1g rep=0" in err
    assert "\x1b" not in err and "\r" not in err  # not a terminal: plain lines
    ckpt = out / "checkpoints" / "tiny-ddqn-5x1-r0.pt"
    assert f"[tiny] wrote 2 file(s):\n  {out / grid.DB_NAME}  (" in err
    assert f"\n  {ckpt}  (" in err
    assert not (out / "results.md").exists()
    assert experiment.main(args) == 0
    captured = capsys.readouterr()
    assert "'skipped_duplicates': 0" in captured.err
    # The terminal gets the first table as plain text; the file has them all.
    assert "ddqn columns: the learner trained on that setup" in captured.out
    assert "| " not in captured.out and "--full-tables" in captured.out
    assert "ddqn@5r×1g" in (out / "results.md").read_text()
    for name in ("results.md", "failures.png", "explored_states.png"):
        assert f"  {out / name}  (" in captured.err
    rows = results.read_rows(out / grid.DB_NAME, paper_study.RUNS)
    assert len(rows) == 12
    assert signal.getsignal(signal.SIGTERM) == handler  # restored after the run


def test_without_the_training_extra_it_says_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "torchrl", None)
    with pytest.raises(SystemExit, match=r"pip install -e '\.\[train\]'"):
        experiment.main(["--preset", "tiny", "--out", str(tmp_path)])
    assert not (tmp_path / grid.DB_NAME).exists()


def test_the_former_entry_points_forward_to_the_one_command_line():
    from baselines import cli, suite
    from baselines import experiment as former
    from baselines.studies.suite import cli as suite_cli

    assert former.main is experiment.main
    assert suite.main is suite_cli.main
    assert cli.COMMANDS["run"].function() is experiment.main
    assert cli.COMMANDS["floors"].function() is suite_cli.main


def test_terminal_view_aligns_the_first_table():
    md = (
        "### Success, local\n\n**bold** = Fixed\n\n| test | ddqn@5r×1g | goal |\n"
        "| --- | --- | --- |\n| 5r×1g | **95** | 100 |\n| 10r×1g | 99 | 7 |\n\n"
        "### Second\n\n| a | b |\n"
    )
    assert experiment.terminal_view(md) == (
        "Success, local\n\n[bold] = Fixed\n\n"
        "ddqn columns: the learner trained on that setup\n"
        "test   5r×1g goal\n5r×1g   [95]  100\n10r×1g    99    7\n\n"
        "(more tables in the results file, or run with --full-tables)\n"
    )


def test_segswarm_experiment_reaches_this_command_line(capsys):
    from segswarm.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["experiment", "--help"])
    assert exit_.value.code == 0
    assert "--preset" in capsys.readouterr().out


def test_segswarm_experiment_without_the_baselines_says_where_to_run(monkeypatch):
    from segswarm.cli import main

    path = list(sys.path)
    monkeypatch.setitem(sys.modules, "baselines.run", None)
    with pytest.raises(SystemExit, match=r"python -m baselines run"):
        main(["experiment", "--preset", "tiny"])
    assert sys.path == path  # nothing put on the path


def test_a_foreign_database_stops_the_command_with_its_name(tmp_path):
    pytest.importorskip("torchrl")
    db = tmp_path / "notes.sqlite"
    db.write_text("shopping list\n" * 50)
    args = ["--preset", "tiny", "--out", str(tmp_path), "--db", str(db)]
    with pytest.raises(SystemExit, match=f"{db} is not a segswarm results database"):
        experiment.main([*args, "--workers", "0"])
    assert db.read_text() == "shopping list\n" * 50  # left as it was


def test_mismatch_and_lease_options_reach_the_runner(monkeypatch, tmp_path):
    pytest.importorskip("torchrl")
    seen = {}

    def fake_run(study, preset, out, **kw):
        seen.update(kw)
        return {}

    monkeypatch.setattr(grid, "run", fake_run)
    args = ["--preset", "tiny", "--out", str(tmp_path), "--no-report"]
    experiment.main([*args, "--on-mismatch", "refuse", "--lease-seconds", "30"])
    assert (seen["on_mismatch"], seen["lease_seconds"]) == ("refuse", 30.0)
    with pytest.raises(SystemExit):
        experiment.main([*args, "--on-mismatch", "ignore"])
