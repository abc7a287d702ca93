"""The docs extension (docs/_ext/segswarm_docs.py) generates what the pages claim."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("sphinx", reason="the docs extra")

EXT = Path(__file__).resolve().parents[2] / "docs" / "_ext" / "segswarm_docs.py"
spec = importlib.util.spec_from_file_location("segswarm_docs", EXT)
ext = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ext)

from segswarm.config import SegregationConfig  # noqa: E402
from segswarm.policies import (  # noqa: E402
    FLOrcaConfig,
    GoalOrcaConfig,
    PotentialConfig,
)

CONFIGS = [SegregationConfig, FLOrcaConfig, GoalOrcaConfig, PotentialConfig]


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_every_config_field_is_described(cls):
    docs = ext.attribute_docs(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    assert [n for n in names if not docs.get(n)] == []


@pytest.mark.parametrize("cls", CONFIGS, ids=lambda c: c.__name__)
def test_fields_table_has_every_field_with_its_default(cls):
    table, missing = ext.fields_table(f"{cls.__module__}.{cls.__qualname__}")
    assert missing == []
    rows = table.strip().splitlines()[2:]
    fields = [f for f in dataclasses.fields(cls) if f.init]
    assert len(rows) == len(fields)
    defaults = cls()
    for row, f in zip(rows, fields, strict=True):
        assert row.startswith(f"| `{f.name}` |")
        assert repr(getattr(defaults, f.name)).replace("|", "\\|") in row


def test_attribute_docs_reads_shared_and_continued_entries():
    @dataclasses.dataclass
    class Example:
        """Example.

        Attributes:
            a, b: Shared
                text.
            c: Alone.
        """

        a: int = 1
        b: int = 2
        c: int = 3

    assert ext.attribute_docs(Example) == {
        "a": "Shared text.",
        "b": "Shared text.",
        "c": "Alone.",
    }


def test_env_card_headings_sit_under_the_page_title():
    text = ext.module_docstring("segswarm.env", top_level=2)
    assert text.startswith("Segregation:")
    assert "\n## Observations" in text and "\n### " not in text
    assert ":class:" not in text and "{py:class}`segswarm.SegregationConfig`" in text


def test_cli_help_lists_every_subcommand():
    from segswarm.cli import build_parser

    text = ext.cli_help()
    subcommands = build_parser()._subparsers._group_actions[0].choices
    for name in ["", *subcommands]:
        assert f"$ segswarm {name} --help".replace("  ", " ") in text


def test_named_results_become_a_list():
    lines = [
        "Do it.",
        "",
        "Returns:",
        "    a: first.",
        "    b: second,",
        "        continued.",
        "",
        "Raises:",
        "    ValueError: bad.",
    ]
    ext.plain_text_docstring(lines)
    assert lines[2:8] == [
        "Returns:",
        "    A tuple ``(a, b)``, where",
        "",
        "    * ``a`` -- first.",
        "    * ``b`` -- second,",
        "      continued.",
    ]
    assert lines[-2:] == ["Raises:", "    ValueError: bad."]
    norm = ["the norm |u_j| of u_j"]
    ext.plain_text_docstring(norm)
    assert norm == [r"the norm \|u_j\| of u_j"]


def test_tasks_markdown_has_the_ladder_and_a_card_per_task():
    from segswarm.tasks import TASKS

    text = ext.tasks_markdown()
    for task in TASKS.values():
        assert f"`{task.id}`" in text and f"(task-{task.name})=" in text
    rows = [
        line for line in text.splitlines() if line.startswith("| ") and "[`" in line
    ]
    assert [r.split("|")[1].strip() for r in rows] == [
        str(t.rung) for t in TASKS.values()
    ]
