"""Result files written safely: atomic writes, and what a killed writer leaves.

Every file segswarm's commands, its benchmarks and the baselines write goes
through :func:`atomic_write` (or :func:`atomic_write_text`,
:func:`atomic_write_json`): a temporary file beside the target, then a rename,
so a reader sees the old file or the new one, never half of one. A writer
killed mid-write leaves only its temporary file, named
``TARGET.HOST-PID-XXXXXXXX.tmp`` (``HOST``: :func:`host_tag`, a short hash of
the host name; ``PID``: the writer's process); :func:`clean_stale_temps`
removes those of writers on this host that are gone, as :func:`pid_alive`
tells.
"""

from __future__ import annotations

import json
import os
import re
import socket
import tempfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

# tempfile's random part: 8 characters of [a-z0-9_].
TEMP_PATTERN = re.compile(
    r"^(?P<target>.+)\.(?P<host>[0-9a-f]{8})-(?P<pid>\d+)-[a-z0-9_]{8}\.tmp$"
)


def host_tag() -> str:
    """Eight hex digits naming this host in temporary file names."""
    return f"{zlib.crc32(socket.gethostname().encode()):08x}"


def atomic_write(
    path: str | Path,
    write: Callable[[str], object],
    *,
    before_rename: Callable[[], None] | None = None,
) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename.

    ``os.replace`` is atomic on POSIX and Windows. ``before_rename`` runs
    between the two and may raise to abandon the write (the temporary file is
    removed and ``path`` left as it was).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f"{path.name}.{host_tag()}-{os.getpid()}-",
        suffix=".tmp",
        dir=path.parent,
    )
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes it 0600; a result file is for sharing
        if before_rename is not None:
            before_rename()
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (creating the folder if needed)."""
    atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def atomic_write_json(path: str | Path, obj: Any) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically."""
    atomic_write_text(path, json.dumps(obj, indent=2))


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` of this host runs (a zombie does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: it exists
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:  # no /proc (macOS) or it just exited: os.kill said it was there
        return True
    return stat.rsplit(")", 1)[-1].split()[0] != "Z"


def clean_stale_temps(folder: str | Path) -> list[Path]:
    """Remove the temporary files in ``folder`` whose writer on this host is gone.

    Only names of :func:`atomic_write`'s pattern are touched, and only those of
    this host's processes that no longer run: a write in progress (this host or
    another one sharing the disk) keeps its file. Subfolders are not searched.

    Returns:
        The removed paths.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    mine = host_tag()
    removed = []
    for path in sorted(folder.iterdir()):
        m = TEMP_PATTERN.match(path.name)
        if m is None or m["host"] != mine or pid_alive(int(m["pid"])):
            continue
        if path.is_file():
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


__all__ = [
    "TEMP_PATTERN",
    "atomic_write",
    "atomic_write_json",
    "atomic_write_text",
    "clean_stale_temps",
    "host_tag",
    "pid_alive",
]
