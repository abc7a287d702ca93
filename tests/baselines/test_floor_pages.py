"""The stored searched-floor pages are what their databases give, and the
README and the task page quote only their numbers."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from baselines.studies.suite.confirm import confirm_page

ROOT = Path(__file__).parents[2]
RESULTS = ROOT / "docs" / "results"
FLOOR_DB = RESULTS / "floor-search" / "floor-search.sqlite"
SCREEN_DB = RESULTS / "claim-screen" / "claim-screen.sqlite"

#: the screen page's second paragraph, kept beside it
SCREEN_INTRO = (RESULTS / "claim-screen" / "INTRO.txt").read_text().strip()

#: page -> how it is written (the commands in each folder's RESUME.txt)
PAGES = {
    RESULTS / "floor-search" / "index.md": lambda: confirm_page(
        FLOOR_DB,
        [
            RESULTS / "suite-v1" / "suite.sqlite",
            RESULTS / "candidates" / "candidates.sqlite",
        ],
    ),
    RESULTS / "claim-screen" / "index.md": lambda: confirm_page(
        SCREEN_DB,
        SCREEN_DB,
        "claim-screen",
        presets=("claim-screen",),
        reference_presets=("claim-screen",),
        budget_preset="",
        title="Candidate claim tasks: a first look",
        intro=SCREEN_INTRO,
    ),
}


@pytest.mark.parametrize("page", sorted(PAGES), ids=lambda p: p.parent.name)
def test_every_floor_page_is_regenerated_number_for_number(page):
    assert page.read_text() == PAGES[page]()


def _numbers(text: str) -> set[str]:
    return set(re.findall(r"(\d+\.\d)", text))


@pytest.mark.parametrize(
    ("doc", "start"),
    [
        ("README.md", "**The searched floor.**"),
        ("docs/tasks.md", "```{important}"),
    ],
)
def test_the_searched_floor_paragraphs_quote_the_pages(doc, start):
    text = (ROOT / doc).read_text()
    begin = text.index(start)
    paragraph = text[begin : text.index("\n\n", begin)]
    cited = re.findall(r"(\d+\.\d) %", paragraph)
    assert len(cited) >= 4, cited  # it still quotes its numbers
    stored = set().union(*(_numbers(p.read_text()) for p in PAGES))
    assert [c for c in cited if c not in stored] == []
