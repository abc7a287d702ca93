"""Every ```python block of README.md and docs/*.md runs, each in a fresh namespace.

Blocks that must not run use another fence (```bash, ```console). A block that
needs an optional package the venv lacks (torchrl, supersuit) is skipped, not
failed, so the plain suite runs without the ``train`` extra.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(
    r"^(?P<fence>`{3,})python[ \t]*\n(?P<code>.*?)^(?P=fence)[ \t]*$",
    re.MULTILINE | re.DOTALL,
)
OPTIONAL = {"torch", "torchrl", "tensordict", "supersuit", "pygame", "imageio"}


def python_blocks(path: Path) -> list[tuple[int, str]]:
    """(line number, code) of every ```python block of a Markdown file."""
    text = path.read_text(encoding="utf-8")
    return [
        (text.count("\n", 0, m.start()) + 1, m.group("code"))
        for m in FENCE.finditer(text)
    ]


BLOCKS = [
    pytest.param(path, line, code, id=f"{path.relative_to(ROOT)}:{line}")
    for path in PAGES
    for line, code in python_blocks(path)
]


def test_pages_have_blocks():
    names = {b.values[0].name for b in BLOCKS}
    assert {"README.md", "quickstart.md", "env.md", "config.md"} <= names


@pytest.mark.parametrize(("path", "line", "code"), BLOCKS)
def test_block_runs(path, line, code, monkeypatch, tmp_path):
    monkeypatch.setenv("SDL_VIDEODRIVER", os.environ.get("SDL_VIDEODRIVER", "dummy"))
    monkeypatch.chdir(tmp_path)  # a block that writes files writes them here
    compiled = compile(code, f"{path.name}:{line}", "exec")
    try:
        exec(compiled, {"__name__": "__doc_example__"})
    except ModuleNotFoundError as err:
        if (err.name or "").split(".")[0] in OPTIONAL:
            pytest.skip(f"{path.name}:{line} needs {err.name}, not installed")
        raise
