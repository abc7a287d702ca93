"""Sphinx extension: docs pages generated from segswarm's code.

A Markdown page asks for generated text with a MyST comment line of the form
``% autogen: KIND ARG``; on ``source-read`` the line is replaced by Markdown built
from the code, before MyST parses the page (so headings, tables and roles in the
generated text behave exactly like hand-written ones). An un-expanded marker is
a comment and renders nothing, so an unknown kind is reported as a warning (an
error under ``-W``). Kinds:

* ``docstring MODULE``: the module's docstring (Markdown, e.g. the env card),
  with headings shifted so its first level sits under the page title and
  reST roles (``:class:`x```) turned into MyST roles.
* ``fields CLASS``: a table of every field of a dataclass (name, type, default)
  with its description from the class's google-style ``Attributes:`` section.
* ``cli``: ``segswarm --help`` and every subcommand's ``--help``, from the parser.
* ``tasks``: the task suite of :mod:`segswarm.tasks`: the ladder (one row per
  task with its floors and ceilings) and every task's card.
* ``ifexists PAGE``: ``PAGE`` (a line for a toctree) if ``PAGE.md`` exists, else
  nothing: for pages other people write, that may not exist yet.
* ``glob PATTERN``: every page matching ``PATTERN.md``, one a line (sorted), for a
  toctree; unlike ``:glob:``, matching nothing is not a warning.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import inspect
import os
import re
import sys
from pathlib import Path
from typing import Any

from sphinx.application import Sphinx
from sphinx.util import logging

logger = logging.getLogger(__name__)

MARKER = re.compile(r"^% autogen: *(\S+) *(\S*) *$", re.MULTILINE)
ROLE = re.compile(r":(class|func|meth|mod|attr|data|exc):`([^`]+)`")
HEADING = re.compile(r"^(#+) ", re.MULTILINE)
GENERATED = "segswarm_autogen_docs"
DOCS = Path(__file__).resolve().parent.parent


def _resolve(dotted: str) -> Any:
    """Import ``pkg.mod`` or ``pkg.mod.Attr``."""
    try:
        return importlib.import_module(dotted)
    except ImportError:
        module, _, attr = dotted.rpartition(".")
        return getattr(importlib.import_module(module), attr)


def module_docstring(dotted: str, top_level: int = 2) -> str:
    """A module's Markdown docstring, headings shifted to start at ``top_level``."""
    text = inspect.cleandoc(importlib.import_module(dotted).__doc__ or "")
    levels = [len(m.group(1)) for m in HEADING.finditer(text)]
    shift = top_level - min(levels) if levels else 0
    text = HEADING.sub(lambda m: "#" * (len(m.group(1)) + shift) + " ", text)
    return ROLE.sub(lambda m: "{py:" + m.group(1) + "}`" + m.group(2) + "`", text)


def attribute_docs(cls: type) -> dict[str, str]:
    """Field descriptions from a google-style ``Attributes:`` docstring section.

    An entry may name several fields at once (``a, b, c: shared text``).
    """
    doc = inspect.cleandoc(cls.__doc__ or "")
    match = re.search(r"^Attributes:\n((?:[ \t]+.*\n?|\n)*)", doc, re.MULTILINE)
    if match is None:
        return {}
    entries: list[tuple[list[str], list[str]]] = []
    for line in match.group(1).splitlines():
        head = re.match(r"^ {4}([A-Za-z_][\w, ]*):(.*)$", line)
        if head:
            names = [n.strip() for n in head.group(1).split(",")]
            entries.append((names, [head.group(2).strip()]))
        elif entries and line.strip():
            entries[-1][1].append(line.strip())
    return {name: " ".join(text) for names, text in entries for name in names}


def _default(f: dataclasses.Field[Any]) -> str:
    if f.default is not dataclasses.MISSING:
        return repr(f.default)
    if f.default_factory is not dataclasses.MISSING:
        return repr(f.default_factory())
    return "(required)"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def fields_table(dotted: str) -> tuple[str, list[str]]:
    """A Markdown table of a dataclass's fields; also the undocumented names."""
    cls = _resolve(dotted)
    docs = attribute_docs(cls)
    rows = [
        "| field | type | default | description |",
        "| --- | --- | --- | --- |",
    ]
    missing = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        if f.name not in docs:
            missing.append(f.name)
        ftype = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        rows.append(
            f"| `{f.name}` | `{_cell(ftype)}` | `{_cell(_default(f))}` "
            f"| {_cell(docs.get(f.name, ''))} |"
        )
    return "\n".join(rows) + "\n", missing


def cli_help() -> str:
    """``segswarm --help`` and each subcommand's ``--help``, as console blocks."""
    from segswarm.cli import build_parser

    # argparse wraps help to the terminal's width: fix it, for the same page anywhere.
    saved = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "88"
    try:
        parser = build_parser()
        parts = [("segswarm --help", parser.format_help())]
        for action in parser._actions:  # argparse lists subcommands nowhere else
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    parts.append((f"segswarm {name} --help", sub.format_help()))
    finally:
        if saved is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = saved
    return "".join(
        f"## `{cmd.removesuffix(' --help')}`\n\n```console\n$ {cmd}\n"
        f"{text.rstrip()}\n```\n\n"
        for cmd, text in parts
    )


def _value(v: Any) -> str:
    return f"{v:.2f}" if isinstance(v, float) else str(v)


def tasks_markdown() -> str:
    """The ladder table and one card per task, from ``segswarm.tasks.TASKS``."""
    from segswarm.setups import format_setup, parse_setup_key
    from segswarm.tasks import TASKS

    def cells(task: Any, attr: str) -> str:
        return " / ".join(
            _value(getattr(task.scores[s], attr)) if s in task.scores else "—"
            for s in task.setups
        )

    out = [
        "| rung | task | id | setups | floor | ceiling | summary |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]

    def label(setup: str) -> str:
        return format_setup(*parse_setup_key(setup))

    for t in TASKS.values():
        out.append(
            f"| {t.rung} | [`{t.name}`](#task-{t.name}) | `{t.id}` | "
            f"{' / '.join(map(label, t.setups))} | {cells(t, 'floor')} | "
            f"{cells(t, 'ceiling')} | {_cell(t.summary)} |"
        )
    out.append("")
    for t in TASKS.values():
        fields = ", ".join(f"`{k}={v!r}`" for k, v in t.fields.items()) or "none"
        out += [
            f"(task-{t.name})=",
            f"### `{t.name}`: {t.summary}",
            "",
            f"`segswarm.make_task({t.name!r})`, id `{t.id}`, rung {t.rung}"
            + (
                " (a candidate claim task: measured by the claim screen, not yet "
                "by the standard presets)."
                if t.candidate
                else "."
            ),
            "",
            f"- **Tests:** {t.tests}",
            f"- **Cite it for:** {t.cite_for}",
            f"- **Fields:** {_cell(fields)}",
        ]
        if t.test_fields:
            test = ", ".join(f"`{k}={v!r}`" for k, v in t.test_fields.items())
            out.append(f"- **Scoring split** (`split='test'`): {_cell(test)}")
        out.append(
            f"- **Setups**: {', '.join(map(label, t.setups))}; "
            f"training budget {t.train_frames:,} frames."
        )
        if t.scores:
            out += [
                "",
                "| setup | floor (best heuristic) | ceiling | ceiling, snapped "
                "to actions | every heuristic |",
                "| --- | --- | --- | --- | --- |",
            ]
            for setup in t.setups:
                if setup not in t.scores:
                    out.append(f"| {label(setup)} | not measured yet | — | — | — |")
                    continue
                sc = t.scores[setup]
                heur = ", ".join(f"{k} {v:.2f}" for k, v in sc.heuristics.items())
                out.append(
                    f"| {label(setup)} | {sc.floor:.2f} ({sc.floor_policy}) | "
                    f"{sc.ceiling:.2f} | {sc.ceiling_discrete:.2f} | {heur} |"
                )
            out += ["", f"Measured: {t.measured}"]
        out.append("")
    return "\n".join(out) + "\n"


def baselines_commands() -> str:
    """The commands of ``python -m baselines`` as a table, from its command table.

    The baselines are not installed with the package: they are read from the
    source checkout these docs are built in.
    """
    root = str(DOCS.parent)
    if root not in sys.path:
        sys.path.append(root)
    from baselines.cli import COMMANDS

    out = ["| command | what | where it lives |", "| --- | --- | --- |"]
    for name, command in COMMANDS.items():
        module = command.target.split(":")[0]
        out.append(f"| `{name}` | {command.help} | `{module}` |")
    return "\n".join(out) + "\n"


def expand(kind: str, arg: str, docname: str) -> str:
    """The Markdown one marker stands for (a warning and '' if it is unknown)."""
    if kind == "docstring":
        return module_docstring(arg)
    if kind == "fields":
        table, missing = fields_table(arg)
        if missing:
            logger.warning(
                "%s: fields without a description in its Attributes docstring: %s",
                arg,
                ", ".join(missing),
                location=docname,
            )
        return table
    if kind == "cli":
        return cli_help()
    if kind == "tasks":
        return tasks_markdown()
    if kind == "baselines-commands":
        return baselines_commands()
    if kind == "ifexists":
        return arg if (DOCS / f"{arg}.md").is_file() else ""
    if kind == "glob":
        pages = sorted(DOCS.glob(f"{arg}.md"))
        return "\n".join(p.relative_to(DOCS).with_suffix("").as_posix() for p in pages)
    logger.warning("unknown autogen kind %r", kind, location=docname)
    return ""


def on_source_read(app: Sphinx, docname: str, source: list[str]) -> None:
    """Replace every ``% autogen:`` marker of a page by its generated Markdown."""
    if MARKER.search(source[0]) is None:
        return
    getattr(app.env, GENERATED).add(docname)
    source[0] = MARKER.sub(lambda m: expand(m.group(1), m.group(2), docname), source[0])


def on_env_get_outdated(
    app: Sphinx, env: Any, added: set[str], changed: set[str], removed: set[str]
) -> list[str]:
    """Re-read generated pages on every build: the code may have changed."""
    return sorted(getattr(env, GENERATED) - removed)


def on_purge_doc(app: Sphinx, env: Any, docname: str) -> None:
    """Forget a removed or re-read page (it is re-added if it still has markers)."""
    getattr(env, GENERATED, set()).discard(docname)


def on_merge_info(app: Sphinx, env: Any, docnames: set[str], other: Any) -> None:
    """Merge a parallel reader's record of generated pages."""
    getattr(env, GENERATED).update(getattr(other, GENERATED, set()) & docnames)


def on_process_docstring(
    app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    """Show the env card (Markdown, not reST) on its own page, not in the API."""
    if what == "module" and name == "segswarm.env":
        lines[:] = [
            "The ParallelEnv of the segregation task. Its module docstring is the",
            "env card, rendered on the :doc:`env` page.",
        ]
    plain_text_docstring(lines)


NORM = re.compile(r"(?<![|`\\])\|(\w+)\|(?![|`])")
NAMED_RESULT = re.compile(r"^( +)(\w+): (.*)$")


def plain_text_docstring(lines: list[str]) -> None:
    """Read two plain-text idioms of the package's docstrings as they are meant.

    * ``|u_j|`` is a norm, not a reST substitution reference: escape the bars.
    * A google ``Returns:`` section listing several named results
      (``counts: ...`` / ``mate: ...``), which napoleon would read as one type
      and one description, becomes a bullet list of the named results.
    """
    lines[:] = [NORM.sub(r"\|\1\|", line) for line in lines]
    try:
        start = lines.index("Returns:") + 1
    except ValueError:
        return
    end = start
    while end < len(lines) and (not lines[end] or lines[end][0].isspace()):
        end += 1
    body = lines[start:end]
    heads = [m for m in map(NAMED_RESULT.match, body) if m]
    indent = heads[0].group(1) if heads else ""
    heads = [m for m in heads if m.group(1) == indent]
    if len(heads) < 2:
        return
    names = ", ".join(m.group(2) for m in heads)
    out = [f"{indent}A tuple ``({names})``, where", ""]
    for line in body:
        m = NAMED_RESULT.match(line)
        if m and m.group(1) == indent:
            out.append(f"{indent}* ``{m.group(2)}`` -- {m.group(3)}")
        elif line.strip():
            out.append(f"{indent}  {line.strip()}")
    lines[start:end] = [*out, ""]


def on_builder_inited(app: Sphinx) -> None:
    """Make sure the environment tracks which pages hold generated text."""
    if not hasattr(app.env, GENERATED):
        setattr(app.env, GENERATED, set())


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the event handlers."""
    app.connect("builder-inited", on_builder_inited)
    app.connect("source-read", on_source_read)
    app.connect("env-get-outdated", on_env_get_outdated)
    app.connect("env-purge-doc", on_purge_doc)
    app.connect("env-merge-info", on_merge_info)
    # Before napoleon (priority 500), which turns google sections into reST.
    app.connect("autodoc-process-docstring", on_process_docstring, priority=400)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
