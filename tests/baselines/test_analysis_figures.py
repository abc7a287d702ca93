"""The single-learner figures and table layout: bars, axes, legends, order."""

from __future__ import annotations

import pytest

from baselines.studies.paper import figures as analysis
from baselines.studies.paper.report import aggregate, markdown_tables
from tests.baselines.test_analysis import row

pytest.importorskip("matplotlib")


def test_the_learners_own_setup_is_one_bar_not_two(tmp_path, monkeypatch):
    rows = [
        row("5x1", "5x1", "ddqn", 40),
        row("5x1", "10x1", "ddqn", 30),
        row("-", "5x1", "goal", 20),
    ]
    drawn = []
    real = analysis._bars

    def spy(ax, xs, width, cs, **kw):
        drawn.append((kw["label"], [None if c is None else c.test for c in cs]))
        real(ax, xs, width, cs, **kw)

    monkeypatch.setattr(analysis, "_bars", spy)
    analysis.plot_all(aggregate(rows), tmp_path)
    series = dict(drawn)
    # Tests 5x1 (its own) and 10x1: Fixed on 5x1 only, Extrapolation on 10x1 only.
    assert series["Fixed"] == ["5x1", None]
    assert series["Extrapolation"] == [None, "10x1"]
    assert series["goal heuristic"] == ["5x1", None]
    assert "follow heuristic" not in series  # no data: no bar, no legend entry


def test_degenerate_axes_tick_only_the_values_there_are():
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    analysis._integer_axis(ax, {5})
    assert list(ax.get_xticks()) == [5] and ax.get_xlim() == (4.0, 6.0)
    analysis._integer_axis(ax, {1, 2, 4})
    assert list(ax.get_xticks()) == [1, 2, 4]
    plt.close(fig)
    assert analysis._count(1, "groups") == "1 group"
    assert analysis._count(3, "groups") == "3 groups"


def test_figures_at_a_one_setup_preset_have_titles_and_only_real_legend_entries(
    tmp_path, monkeypatch
):
    from baselines.studies.paper import figures as analysis_figures

    saved = {}

    import matplotlib.pyplot as plt

    def keep(fig, path, **kw):  # instead of writing the PNG
        saved[path.name] = (
            fig._suptitle.get_text() if fig._suptitle else "",
            [
                [t.get_text() for t in ax.get_legend().get_texts()]
                if ax.get_legend()
                else []
                for ax in fig.axes
            ],
            [list(ax.get_xticks()) for ax in fig.axes],
        )
        plt.close(fig)

    monkeypatch.setattr(analysis_figures, "save_figure", keep)
    rows = [row("5x1", "5x1", "ddqn", 40, captured=4)]
    analysis.plot_all(aggregate(rows), tmp_path)
    title, legends, ticks = saved["failures.png"]
    assert title.startswith("Failure causes")
    assert legends == [["lost", "captured"], ["lost", "captured"]]  # no timeout
    title, legends, ticks = saved["explored_states.png"]
    assert title.startswith("Explored states")
    assert ticks == [[5], [1]]  # one setup: one tick per axis
    assert legends == [["1 group"], ["5 robots per group"]]


def test_pairs_sort_setups_as_numbers_and_an_unrivalled_matrix_has_no_empty_column():
    rows = [
        row("5x1", "5x1", "ddqn", 40),
        row("10x1", "10x1", "ddqn", 40),
        row("5x1", "10x1", "ddqn", 30),
        row("10x1", "5x1", "ddqn", 30),
        row("5x1", "5x1", "ddqn", 20, sensing="global"),
    ]
    text = markdown_tables(aggregate(rows))
    section = text.split("### Fixed vs Extrapolation")[1].split("###")[0]
    pairs = [ln.split(" | ")[0] for ln in section.splitlines() if "g -> " in ln]
    assert pairs == ["| 5r×1g -> 10r×1g", "| 10r×1g -> 5r×1g"]
    glob = text.split("global sensing: policies x test setups")[1].split("###")[0]
    assert "Fixed vs best heuristic" not in glob
    assert "| 5r×1g | **40** |" in glob
