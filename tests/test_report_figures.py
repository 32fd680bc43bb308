"""Report figures a reader can read: labelled axes, series told apart, legible text."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from tiltbench.eval.report import FIGURES  # noqa: E402
from tiltbench.eval.runs import RunSpec, execute_run  # noqa: E402
from tiltbench.vehicles import get_profile  # noqa: E402

CASES = [("tiltrotor", "transition", ("gi", "nullspace", "wpi")),
         ("quadplane", "tilts", ("wls", "piu")),
         ("pvtol", "steps", ("mixer", "svd"))]


def _style(line) -> tuple:
    return (matplotlib.colors.to_hex(line.get_color()), line.get_linestyle(), line.get_marker())


def check_figure(fig) -> list[str]:
    """What a reader could not read in ``fig`` (empty when readable)."""
    problems = []
    axes = [ax for ax in fig.axes if ax.get_lines() or ax.patches]
    for k, ax in enumerate(axes):
        lines = ax.get_lines()
        styles = [_style(ln) for ln in lines]
        if len(set(styles)) != len(styles):
            problems.append(f"axes {k}: two series share colour, line style and marker")
        if not ax.get_ylabel():
            problems.append(f"axes {k}: no y-label")
        legend = ax.get_legend()
        if legend is not None and any(t.get_fontsize() < 7.5 for t in legend.get_texts()):
            problems.append(f"axes {k}: legend text under 7.5 pt")
        if ax.get_title() and ax.title.get_fontsize() < 8:
            problems.append(f"axes {k}: title under 8 pt")
    if axes and not any(ax.get_xlabel() for ax in axes):
        problems.append("no x-label")
    if fig._suptitle is not None and fig._suptitle.get_fontsize() < 8:
        problems.append("figure title under 8 pt")
    return problems


def test_the_checker_finds_an_unreadable_figure():
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], "b:")
    ax.plot([0, 1], [1, 0], "b:")
    ax.legend(["a", "b"], fontsize=5)
    problems = check_figure(fig)
    plt.close(fig)
    assert any("share colour" in p for p in problems)
    assert any("y-label" in p for p in problems) and "no x-label" in problems
    assert any("legend" in p for p in problems)


@pytest.mark.parametrize(("vehicle", "kind", "allocators"), CASES)
@pytest.mark.slow
def test_report_figures_are_readable(vehicle, kind, allocators):
    assert kind in get_profile(vehicle).flight.report
    scen = get_profile(vehicle).flight.preset[3][0]
    sel = []
    for a in allocators:
        r = execute_run(RunSpec(vehicle, a, scen, 0, "tiny"))
        assert r["error"] is None, r["error"]
        sel.append((r, r.pop("series")))
    figures = FIGURES[kind](vehicle, sel)
    assert figures
    for fig, name in figures:
        problems = check_figure(fig)
        plt.close(fig)
        assert not problems, f"{name}: {problems}"
