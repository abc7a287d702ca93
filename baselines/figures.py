"""What every results figure shares: a headless pyplot, and atomic saving.

A figure is written like every other result file (:func:`segswarm.files.atomic_write`):
to a temporary file beside its path, then renamed, so an interrupted report
never leaves a half-written PNG beside complete tables.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from baselines.common import atomic_write


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the non-interactive Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` as PNG atomically, close it, return ``path``."""
    path = Path(path)
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
    finally:
        pyplot().close(fig)
    return path
