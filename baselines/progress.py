r"""Progress of long work: a bar with an ETA on a terminal, plain lines in a log.

:class:`Progress` redraws one line (``\r``) when its stream is a terminal and
writes one plain line per update otherwise (a log file, CI), at most every
``every`` seconds apart from the last one. Neither form holds ANSI escape codes:
a log stays readable in any viewer. :func:`plain_torchrl_logs` does the same
for torchrl's coloured INFO lines, and :func:`written_summary` is the closing
list of files a run wrote.

    >>> import io
    >>> log = io.StringIO()
    >>> clock = iter(range(0, 100, 10)).__next__
    >>> p = Progress(4, "quick", stream=log, tty=False, clock=clock)
    >>> p.update(note="ddqn 5r×1g rep 0")
    >>> p.update(2)
    >>> print(log.getvalue(), end="")
    [quick] 1/4 tasks (25%), 10 s elapsed, ETA 30 s: ddqn 5r×1g rep 0
    [quick] 3/4 tasks (75%), 20 s elapsed, ETA 7 s
"""

from __future__ import annotations

import logging
import re
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TextIO

# CSI sequences (colours, cursor moves) and the two-byte escapes.
ANSI = re.compile(r"\x1b(?:\[[0-?]*[ -/]*[@-~]|[@-Z\\-_])")
PLAIN_LOG_FORMAT = "%(asctime)s [%(name)s][%(levelname)s] %(message)s"


def strip_ansi(text: str) -> str:
    """``text`` without ANSI escape sequences."""
    return ANSI.sub("", text)


def is_tty(stream: Any) -> bool:
    """Whether ``stream`` is an interactive terminal."""
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty()) if isatty is not None else False
    except ValueError:  # a closed stream
        return False


def duration(seconds: float) -> str:
    """``"42 s"``, ``"3 min 05 s"``, ``"2 h 07 min"``."""
    s = max(0, round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """Progress of ``total`` units of work, with the time left estimated.

    Args:
        total: Units to do (tasks, frames); at least 1 is assumed.
        label: The prefix, e.g. the preset's name.
        unit: What a unit is called in the line.
        stream: Where to write (default: stderr).
        tty: Redraw one bar line (True) or write plain lines (False); default:
            whether ``stream`` is a terminal.
        every: Least seconds between two plain lines (the last always prints).
        clock: Seconds, monotonic (tests pass their own).
    """

    def __init__(
        self,
        total: int,
        label: str,
        unit: str = "tasks",
        stream: TextIO | None = None,
        tty: bool | None = None,
        every: float = 0.0,
        clock: Callable[[], float] = time.monotonic,
        width: int = 24,
    ) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.tty = is_tty(self.stream) if tty is None else tty
        self.every = every
        self.clock = clock
        self.width = width
        self.done = 0
        self.start = clock()
        self._last_line = -float("inf")
        self._drawn = 0

    def eta(self, now: float | None = None) -> float | None:
        """Seconds left at the mean rate so far (None before the first unit)."""
        if self.done <= 0:
            return None
        now = self.clock() if now is None else now
        rate = (now - self.start) / self.done
        return rate * max(self.total - self.done, 0)

    def line(self, now: float, note: str = "") -> str:
        """The text of the current state (no ANSI codes, no line end)."""
        pct = 100 * self.done / self.total
        eta = self.eta(now)
        left = "" if eta is None else f", ETA {duration(eta)}"
        tail = f": {note}" if note else ""
        counts = f"{self.done}/{self.total} {self.unit}"
        elapsed = duration(now - self.start)
        if self.tty:
            filled = int(self.width * min(self.done, self.total) / self.total)
            bar = "#" * filled + "." * (self.width - filled)
            return f"[{self.label}] [{bar}] {counts} {pct:3.0f}% {elapsed}{left}{tail}"
        return f"[{self.label}] {counts} ({pct:.0f}%), {elapsed} elapsed{left}{tail}"

    def update(self, n: int = 1, note: str = "") -> None:
        """``n`` more units done; redraw (or write a line if due)."""
        self.done += n
        now = self.clock()
        text = strip_ansi(self.line(now, note))
        if self.tty:
            pad = " " * max(self._drawn - len(text), 0)
            self.stream.write(f"\r{text}{pad}")
            self._drawn = len(text)
            if self.done >= self.total:
                self.stream.write("\n")
                self._drawn = 0
        elif now - self._last_line >= self.every or self.done >= self.total:
            self.stream.write(text + "\n")
            self._last_line = now
        self.stream.flush()

    def message(self, text: str) -> None:
        """A line of its own (the bar, if drawn, is redrawn after it)."""
        if self.tty and self._drawn:
            self.stream.write("\r" + " " * self._drawn + "\r")
            self._drawn = 0
        self.stream.write(strip_ansi(text) + "\n")
        self.stream.flush()

    def close(self) -> None:
        """End the bar's line if it is still open."""
        if self.tty and self._drawn:
            self.stream.write("\n")
            self._drawn = 0
            self.stream.flush()


class TrainingProgress:
    """A training run's progress in frames, with its latest success rate.

    On a terminal (and in the driver's own process) it is a :class:`Progress`
    bar redrawn every batch; elsewhere - a log file, an experiment's worker
    process, whose lines share the driver's stream - one plain line at most
    every ``every`` seconds, and the last. Disabled (``enabled=False``) it
    writes nothing.

        >>> import io
        >>> log = io.StringIO()
        >>> clock = iter(range(0, 100, 10)).__next__
        >>> p = TrainingProgress(300, "ddqn 5r×1g", stream=log, clock=clock)
        >>> p.update(100)
        >>> p.note(succ=0.25)
        >>> p.update(200)
        >>> print(log.getvalue(), end="")
        [ddqn 5r×1g] 100/300 frames (33%), 10 s elapsed, ETA 20 s
        [ddqn 5r×1g] 300/300 frames (100%), 20 s elapsed, ETA 0 s: succ 0.25
    """

    def __init__(
        self,
        total: int,
        label: str,
        enabled: bool = True,
        stream: TextIO | None = None,
        every: float = 30.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        import multiprocessing

        stream = stream if stream is not None else sys.stderr
        # A worker's lines interleave with its siblings': never redraw there.
        worker = multiprocessing.parent_process() is not None
        tty = is_tty(stream) and not worker
        self.bar = (
            Progress(
                total,
                label,
                unit="frames",
                stream=stream,
                tty=tty,
                every=0.0 if tty else every,
                clock=clock,
            )
            if enabled
            else None
        )
        self._note = ""

    def note(self, **values: float | str) -> None:
        """What the next lines show after the counts (``succ 0.42, eps 0.05``)."""
        self._note = ", ".join(
            f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}"
            for k, v in values.items()
        )

    def update(self, frames: int) -> None:
        """``frames`` more frames done."""
        if self.bar is not None:
            self.bar.update(frames, self._note)

    def close(self) -> None:
        """End the bar's line."""
        if self.bar is not None:
            self.bar.close()


def plain_torchrl_logs() -> int:
    """Give torchrl's log handlers a plain format where they write to no terminal.

    torchrl colours its INFO lines with ANSI codes whatever the stream; in a log
    file they are noise. Call it after torchrl is imported (importing torchrl
    installs its handler). Returns how many handlers were changed.
    """
    if "torchrl" not in sys.modules:
        return 0
    changed = 0
    for handler in logging.getLogger("torchrl").handlers:
        stream = getattr(handler, "stream", None)
        if isinstance(handler, logging.StreamHandler) and not is_tty(stream):
            handler.setFormatter(logging.Formatter(PLAIN_LOG_FORMAT))
            changed += 1
    return changed


def written_summary(paths: Iterable[str | Path], label: str = "") -> str:
    """The closing list of files a run wrote, with sizes; existing ones only."""
    rows = []
    for p in dict.fromkeys(Path(x) for x in paths):
        if p.is_file():
            rows.append(f"  {p}  ({_size(p.stat().st_size)})")
    head = f"[{label}] wrote {len(rows)} file(s):" if label else "wrote:"
    return "\n".join([head, *rows])


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000  # type: ignore[assignment]
    return f"{n} B"  # pragma: no cover - unreachable


__all__ = [
    "ANSI",
    "Progress",
    "duration",
    "is_tty",
    "plain_torchrl_logs",
    "strip_ansi",
    "written_summary",
]
