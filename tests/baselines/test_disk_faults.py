"""A disk that fills, a database that is read-only: clear errors, nothing left.

* A learner saved on a full disk (a small tmpfs, as root): an error naming the
  learner's file and "disk full"; no lease, no temporary file left; a rerun
  with room completes.
* Rows committed on a full disk: an error naming the database and "disk
  full" (not the ROLLBACK that SQLite had done already); the database whole,
  every task's rows all there or none; a rerun with room completes.
* A database on a read-only mount (root) or of read-only files (anyone else)
  with rows to do: an error naming it and "read-only", the file unchanged; one
  with nothing to do runs, and is not stamped; a new one there is refused.
* The command line prints each as one ``error:`` line.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import sqlite3
import subprocess
from pathlib import Path

import pytest

from baselines.engine import grid, results
from tests.baselines import disk_study


def _mount(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["mount", *args], capture_output=True, text=True)


def _needs_mount() -> None:
    if os.geteuid() != 0:
        pytest.skip("mounting a small tmpfs needs root")
    if shutil.which("mount") is None:
        pytest.skip("no mount command")


@pytest.fixture
def small_disk(tmp_path):
    """``make(kb)``: a fresh tmpfs of ``kb`` kilobytes; ``grow(disk, kb)`` resizes."""
    _needs_mount()
    mounted = []

    def make(kb):
        where = tmp_path / f"disk{len(mounted)}"
        where.mkdir()
        done = _mount("-t", "tmpfs", "-o", f"size={kb}k", "tmpfs", str(where))
        if done.returncode:
            pytest.skip(f"cannot mount a tmpfs: {done.stderr.strip()}")
        mounted.append(where)
        return where

    yield make
    for where in reversed(mounted):
        subprocess.run(["umount", "-l", str(where)], check=False)


def grow(disk, kb):
    done = _mount("-o", f"remount,size={kb}k", str(disk))
    assert done.returncode == 0, done.stderr


class ReadOnly:
    """``folder`` seen read-only at :attr:`path` until :meth:`lift`.

    Root writes any file whatever its mode bits, so as root :attr:`path` is a
    read-only bind mount of ``folder``. Anyone else (or a root that may not
    mount) gets ``folder`` itself, its files' and its own write bits taken
    away; the test is skipped where that leaves them writable.
    """

    def __init__(self, folder: Path, tmp_path: Path) -> None:
        self.folder = folder
        self.path = tmp_path / "read-only"
        self.mounted = os.geteuid() == 0 and self._mount()
        if not self.mounted:
            self.path = folder
            for p in [*folder.iterdir(), folder]:
                p.chmod(p.stat().st_mode & ~0o222)
        if os.access(self.path / "r.sqlite", os.W_OK):
            self.lift()
            pytest.skip("this user writes read-only files and cannot mount")

    def _mount(self) -> bool:
        self.path.mkdir()
        if _mount("--bind", str(self.folder), str(self.path)).returncode:
            return False
        if _mount("-o", "remount,bind,ro", str(self.path)).returncode:
            subprocess.run(["umount", str(self.path)], check=False)
            return False
        return True

    def lift(self) -> None:
        if self.mounted:
            subprocess.run(["umount", "-l", str(self.path)], check=False)
            self.mounted = False
        else:
            for p in [self.folder, *self.folder.iterdir()]:
                p.chmod(p.stat().st_mode | 0o200)


@pytest.fixture
def read_only(tmp_path):
    """``make(folder)``: a :class:`ReadOnly` view of ``folder``, lifted at the end."""
    made = []

    def make(folder):
        made.append(ReadOnly(folder, tmp_path))
        return made[-1]

    yield make
    for view in made:
        view.lift()


def leases_left(db):
    with sqlite3.connect(db) as con:
        return con.execute("SELECT task FROM leases").fetchall()


def stored(db):
    """``{name: [parts]}`` of the rows in ``db``."""
    out: dict[str, list[int]] = {}
    for row in results.read_rows(db, disk_study.TABLE):
        out.setdefault(row["name"], []).append(row["part"])
    return {name: sorted(parts) for name, parts in out.items()}


def whole(db):
    with sqlite3.connect(db) as con:
        return con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


def temporaries(folder):
    return sorted(p.name for p in folder.rglob("*.tmp"))


@pytest.mark.parametrize("workers", [0, 2])
def test_a_full_disk_while_a_learner_is_saved_names_it_and_leaves_nothing(
    small_disk, workers
):
    pytest.importorskip("torch")
    from baselines.learners.nets import CheckpointNotSaved

    disk = small_disk(1200)  # two 400 kB learners and the database fit, not three
    db = disk / "r.sqlite"
    preset = disk_study.Preset(tasks=6, learner_kb=400)
    learners = disk / "checkpoints"
    msg = rf"cannot save the learner {re.escape(str(learners))}/t\d\.pt: disk full"
    raised: tuple[type[Exception], ...] = (CheckpointNotSaved,)
    if workers:
        # Workers save learners while the driver commits rows: whichever write
        # meets the full disk first says so, naming its file.
        raised += (results.DatabaseWriteError,)
        what = "(save the learner|write the results database)"
        msg = rf"cannot {what} {re.escape(str(disk))}/.*: disk full"
    with pytest.raises(raised, match=msg):
        grid.run(
            disk_study.STUDY, preset, disk, db=db, workers=workers, log=io.StringIO()
        )
    assert leases_left(db) == []
    assert temporaries(disk) == []
    assert whole(db)
    done = stored(db)
    assert set(done) <= {p.stem for p in learners.glob("*.pt")}  # rows' learners
    assert all(parts == [0, 1] for parts in done.values())

    grow(disk, 4000)
    log = io.StringIO()
    stats = grid.run(disk_study.STUDY, preset, disk, db=db, workers=workers, log=log)
    assert (stats["tasks"], stats["inserted"]) == (6 - len(done), 12 - 2 * len(done))
    assert stored(db) == {f"t{i}": [0, 1] for i in range(6)}
    assert sorted(p.stem for p in learners.glob("*.pt")) == [f"t{i}" for i in range(6)]
    assert leases_left(db) == [] and temporaries(disk) == []


def test_a_full_disk_while_rows_commit_says_so_and_keeps_the_database_whole(
    small_disk,
):
    disk = small_disk(640)  # rows of 4 tasks fit, not 8
    db = disk / "r.sqlite"
    preset = disk_study.Preset(tasks=8, rows=2, row_kb=60)
    with pytest.raises(results.DatabaseWriteError) as raised:
        grid.run(disk_study.STUDY, preset, disk, db=db, workers=0, log=io.StringIO())
    text = str(raised.value)
    assert text.startswith(f"cannot write the results database {db}: disk full")
    assert "cannot rollback" not in text
    assert "database or disk is full" in str(raised.value.__cause__)
    assert whole(db)
    assert not (disk / "r.sqlite-journal").exists()
    done = stored(db)
    assert 0 < len(done) < 8
    assert all(parts == [0, 1] for parts in done.values())  # a task's rows together
    assert leases_left(db) == []

    grow(disk, 4000)
    stats = grid.run(
        disk_study.STUDY, preset, disk, db=db, workers=0, log=io.StringIO()
    )
    assert (stats["tasks"], stats["inserted"]) == (8 - len(done), 16 - 2 * len(done))
    assert stored(db) == {f"t{i}": [0, 1] for i in range(8)} and whole(db)
    assert leases_left(db) == []


def test_an_insert_a_full_disk_refuses_is_told_not_the_rollback_after_it(small_disk):
    disk = small_disk(200)
    db = disk / "r.sqlite"
    con = results.connect(db, [disk_study.TABLE])
    # A cache of two pages spills to the file mid-statement: the INSERT itself
    # fails, and SQLite rolls the transaction back before it returns.
    con.execute("PRAGMA cache_size = 2")
    row = {"preset": "p", "part": 0, "blob": "x" * 60_000}
    inserted = 0
    with pytest.raises(results.DatabaseWriteError, match="disk full") as raised:
        for i in range(10):
            inserted += disk_study.TABLE.insert(con, {**row, "name": f"n{i}"})
    assert str(raised.value).startswith(f"cannot write the results database {db}")
    assert "cannot rollback" not in str(raised.value)
    assert not con.in_transaction
    con.close()
    assert 0 < inserted < 10 and len(stored(db)) == inserted and whole(db)


def test_a_read_only_database_with_rows_to_do_is_refused_and_left_as_it_was(
    tmp_path, read_only
):
    folder = tmp_path / "results"
    db = folder / "r.sqlite"
    preset = disk_study.Preset(tasks=4)
    log = io.StringIO()
    grid.run(disk_study.STUDY, preset, folder, db=db, workers=0, max_tasks=2, log=log)
    before = db.read_bytes()
    view = read_only(folder)
    seen = view.path / "r.sqlite"
    msg = f"cannot write the results database {seen}: read-only"
    with pytest.raises(results.DatabaseWriteError, match=re.escape(msg)):
        grid.run(
            disk_study.STUDY, preset, view.path, db=seen, workers=0, log=io.StringIO()
        )
    assert db.read_bytes() == before
    assert sorted(p.name for p in folder.iterdir()) == ["r.sqlite"]
    assert set(stored(seen)) == {"t0", "t1"}  # a report still reads it

    view.lift()
    stats = grid.run(
        disk_study.STUDY, preset, folder, db=db, workers=0, log=io.StringIO()
    )
    assert (stats["tasks"], stats["inserted"]) == (2, 4)
    assert leases_left(db) == []


def test_a_read_only_database_with_nothing_to_do_runs_and_is_not_stamped(
    tmp_path, read_only
):
    folder = tmp_path / "results"
    db = folder / "r.sqlite"
    preset = disk_study.Preset(tasks=2)
    grid.run(disk_study.STUDY, preset, folder, db=db, workers=0, log=io.StringIO())
    with sqlite3.connect(db) as con:
        assert con.execute("PRAGMA user_version").fetchone()[0] == 1
        con.execute("PRAGMA user_version = 0")  # as a database of before the stamp
    before = db.read_bytes()
    view = read_only(folder)
    stats = grid.run(
        disk_study.STUDY,
        preset,
        view.path,
        db=view.path / "r.sqlite",
        workers=0,
        log=io.StringIO(),
    )
    assert stats["tasks"] == 0
    assert db.read_bytes() == before


def test_a_new_database_in_a_read_only_folder_is_refused_by_name(tmp_path, read_only):
    folder = tmp_path / "results"
    folder.mkdir()
    (folder / "r.sqlite").touch()  # the view checks that this one is read-only
    view = read_only(folder)
    db = view.path / "new.sqlite"
    msg = f"cannot create the results database {db}: read-only"
    with pytest.raises(results.DatabaseWriteError, match=re.escape(msg)):
        grid.run(disk_study.STUDY, disk_study.Preset(), view.path, db=db, workers=0)
    assert sorted(p.name for p in folder.iterdir()) == ["r.sqlite"]


@pytest.mark.parametrize(
    "error",
    [
        results.DatabaseWriteError(
            "cannot write the results database /full/r.sqlite: disk full"
        ),
        results.SchemaMismatch("/x/r.sqlite is a results database of version 2"),
        "learner",
    ],
)
def test_the_command_line_prints_each_as_one_line(monkeypatch, tmp_path, error):
    pytest.importorskip("torchrl")
    from baselines import run
    from baselines.learners.nets import CheckpointNotSaved

    if error == "learner":
        error = CheckpointNotSaved("cannot save the learner /full/t0.pt: disk full")

    def failing(*args, **kwargs):
        raise error

    monkeypatch.setattr(grid, "run", failing)
    with pytest.raises(SystemExit) as stopped:
        run.main(["--preset", "tiny", "--out", str(tmp_path), "--no-report"])
    assert stopped.value.code == f"error: {error}"
