"""Re-exports :mod:`segswarm.files` under its old, private name."""

# Kept until baselines switch (issue 27).
from segswarm.files import (
    TEMP_PATTERN,
    atomic_write,
    atomic_write_json,
    atomic_write_text,
    clean_stale_temps,
    host_tag,
    pid_alive,
)

__all__ = [
    "TEMP_PATTERN",
    "atomic_write",
    "atomic_write_json",
    "atomic_write_text",
    "clean_stale_temps",
    "host_tag",
    "pid_alive",
]
