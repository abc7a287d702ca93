"""Progress bars and lines: ETA, terminal vs log, no ANSI codes, the summary."""

from __future__ import annotations

import io
import logging

from baselines.progress import (
    Progress,
    TrainingProgress,
    duration,
    plain_torchrl_logs,
    strip_ansi,
    written_summary,
)


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_plain_lines_carry_counts_elapsed_and_eta_at_the_mean_rate():
    log, clock = io.StringIO(), Clock()
    p = Progress(5, "quick", stream=log, tty=False, clock=clock)
    assert p.eta() is None
    clock.t += 30
    p.update(note="a")  # 1 done in 30 s: 4 left at 30 s each
    clock.t += 50
    p.update(2)  # 3 done in 80 s: 2 left at 80/3 s each
    lines = log.getvalue().splitlines()
    assert lines == [
        "[quick] 1/5 tasks (20%), 30 s elapsed, ETA 2 min 00 s: a",
        "[quick] 3/5 tasks (60%), 1 min 20 s elapsed, ETA 53 s",
    ]


def test_plain_lines_are_throttled_but_the_last_always_prints():
    log, clock = io.StringIO(), Clock()
    p = Progress(10, "t", unit="frames", stream=log, tty=False, every=10, clock=clock)
    for _ in range(10):
        clock.t += 1
        p.update()
    lines = log.getvalue().splitlines()
    assert [ln.split(" frames")[0] for ln in lines] == ["[t] 1/10", "[t] 10/10"]


def test_a_terminal_gets_one_redrawn_bar_and_no_ansi_codes():
    out, clock = io.StringIO(), Clock()
    p = Progress(2, "g", stream=out, tty=True, clock=clock, width=4)
    clock.t += 10
    p.update(note="a long note")
    p.message("between")
    clock.t += 10
    p.update()
    text = out.getvalue()
    assert "\x1b" not in text
    bar = "[g] [##..] 1/2 tasks  50% 10 s, ETA 10 s: a long note"
    # The message blanks the bar's line and takes it; the last update ends it.
    assert text.startswith(f"\r{bar}\r{' ' * len(bar)}\rbetween\n")
    assert text.endswith("\r[g] [####] 2/2 tasks 100% 20 s, ETA 0 s\n")


def test_strip_ansi_and_durations():
    assert strip_ansi("\x1b[92m2026 [torchrl][INFO]\x1b[0m hi\x1b[K") == (
        "2026 [torchrl][INFO] hi"
    )
    assert [duration(s) for s in (0.4, 59, 61, 3600 + 7 * 60 + 5)] == [
        "0 s",
        "59 s",
        "1 min 01 s",
        "1 h 07 min",
    ]


def test_torchrl_logs_to_a_file_lose_their_colours(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "torchrl", object())
    logger = logging.getLogger("torchrl")
    stream = io.StringIO()
    handler = logging.StreamHandler(stream)
    coloured = logging.Formatter("\x1b[92m%(levelname)s\x1b[0m %(message)s")
    handler.setFormatter(coloured)
    monkeypatch.setattr(logger, "handlers", [handler])
    assert plain_torchrl_logs() == 1
    logger.warning("hello")
    assert "\x1b" not in stream.getvalue() and "[WARNING] hello" in stream.getvalue()


def test_written_summary_lists_existing_files_once_with_sizes(tmp_path):
    a, b = tmp_path / "a.md", tmp_path / "b.png"
    a.write_text("x" * 10)
    b.write_bytes(b"y" * 2500)
    text = written_summary([a, b, a, tmp_path / "missing"], "quick")
    assert text.splitlines() == [
        "[quick] wrote 2 file(s):",
        f"  {a}  (10 B)",
        f"  {b}  (2.5 kB)",
    ]


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_training_progress_counts_frames_and_shows_the_last_success():
    log = io.StringIO()
    clock = iter(range(0, 1000, 10)).__next__
    p = TrainingProgress(1000, "ddqn 5r×2g seed 0", stream=log, every=25.0, clock=clock)
    for i in range(10):  # 100 frames every 10 s; a line at most every 25 s
        if i == 4:
            p.note(succ=0.5, eps=0.1)
        p.update(100)
    lines = log.getvalue().splitlines()
    assert (
        lines[0]
        == "[ddqn 5r×2g seed 0] 100/1000 frames (10%), 10 s elapsed, ETA 1 min 30 s"
    )
    assert len(lines) == 4  # at 10, 40, 70 s and the last (100 s)
    assert lines[-1].endswith(
        "1000/1000 frames (100%), 1 min 40 s elapsed, ETA 0 s: succ 0.50, eps 0.10"
    )


def test_training_progress_redraws_on_a_terminal_but_not_in_a_worker(monkeypatch):
    import multiprocessing

    tty = _Tty()
    p = TrainingProgress(200, "x", stream=tty, clock=iter(range(99)).__next__)
    p.update(100)
    p.update(100)
    assert tty.getvalue().startswith("\r[x] [") and tty.getvalue().endswith("\n")
    # In a worker process the same terminal gets plain, throttled lines.
    monkeypatch.setattr(multiprocessing, "parent_process", lambda: object())
    tty = _Tty()
    p = TrainingProgress(200, "x", stream=tty, clock=iter(range(99)).__next__)
    p.update(100)
    p.update(100)
    assert "\r" not in tty.getvalue() and len(tty.getvalue().splitlines()) == 2


def test_disabled_training_progress_writes_nothing():
    log = io.StringIO()
    p = TrainingProgress(10, "x", enabled=False, stream=log)
    p.note(succ=1.0)
    p.update(10)
    p.close()
    assert log.getvalue() == ""
