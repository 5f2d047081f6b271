"""Figures: PNG, SVG and PDF of each; units on every axis; mathtext; a log axis only where
the data span more than a decade; shared ranges and one legend per figure; arms apart by
line style as well as colour; matplotlib's global settings untouched."""

import xml.etree.ElementTree as ElementTree
from dataclasses import replace

import matplotlib
import numpy as np
import pytest

from mjtrack import controllers, plots, style
from mjtrack import scenario as scenarios
from mjtrack.experiments import figures
from mjtrack.sim.episode import run_episode

pytestmark = pytest.mark.vector_figures


UNIT = ("[m]", "[m²]", "[ms]", "[m⁻²]", "control step", "\\Delta", "sensors lost", "O_\\Pi",
        "probability per step")
"""What an axis label names: a unit, or a count or a quantity without one (Δ, a
probability)."""


def episode(**options):
    sc = scenarios.load("paper-exp1").with_options(steps=12, **options)
    return run_episode(sc, controllers.create("scp", 2, 2), "scp")


@pytest.fixture(scope="module")
def logs():
    return {"risk-aware": episode(seed=3), "no-risk": episode(seed=3, risk_aware=False)}


@pytest.fixture
def drawn(monkeypatch):
    """The figures the functions save, kept instead of written."""
    kept = []
    monkeypatch.setattr(style, "save", lambda fig, path: kept.append(fig) or path)
    return kept


def labels(fig) -> list[str]:
    return [label for ax in fig.axes for label in (ax.get_xlabel(), ax.get_ylabel()) if label]


def test_every_figure_is_written_as_png_svg_and_pdf(logs, tmp_path):
    written = plots.save_figures(logs["risk-aware"], tmp_path)
    assert [p.name for p in written] == ["trails.png", "trace_P.png", "delta.png",
                                         "solve_time.png"]
    for png in written:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.with_suffix(".pdf").read_bytes()[:5] == b"%PDF-"
        root = ElementTree.parse(png.with_suffix(".svg")).getroot()
        assert root.tag.endswith("svg")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"{p.stem}{s}" for p in written for s in (".png", ".svg", ".pdf"))


def test_axes_name_their_units_and_write_subscripts_as_mathtext(logs, drawn, tmp_path):
    plots.save_figures(logs["risk-aware"], tmp_path)
    figures.trails_side_by_side(logs, tmp_path / "t.png")
    figures.traces_per_arm(logs, tmp_path / "p.png")
    figures.comparison(logs, tmp_path / "c.png")
    figures.distances(logs, tmp_path / "d.png")
    assert len(drawn) == 8
    for fig in drawn:
        for label in labels(fig):
            assert any(unit in label for unit in UNIT), label
        texts = [t.get_text() for t in fig.findobj(matplotlib.text.Text)]
        assert not any("_" in t and "$" not in t for t in texts), texts
    trails, trace = drawn[0], drawn[1]
    assert trails.axes[0].get_xlabel() == "x [m]" and trails.axes[0].get_ylabel() == "y [m]"
    legend = [t.get_text() for t in trace.axes[0].get_legend().get_texts()]
    assert r"$\mathrm{Tr}(P_{1})$" in legend and r"$\mathrm{Tr}(P_{2})$" in legend


def test_trails_colour_and_label_each_body_and_state_the_fields_time(logs, drawn, tmp_path):
    log = logs["risk-aware"]
    plots.save_figures(log, tmp_path)
    fig = drawn[0]
    names = [t.get_text() for t in fig.legends[0].get_texts()]
    assert {"robot r1", "robot r2", "target t1", "target t2", "start", "end"} <= set(names)
    colours = {line.get_color() for line in fig.axes[0].lines if len(line.get_xdata()) > 2}
    assert len(colours) == 4
    bar = fig.axes[1]
    assert f"t = {log.steps * log.control_period:g} s" in bar.get_ylabel()
    image = fig.axes[0].images[0]
    assert image.get_clim()[0] == 0 and image.get_clim()[1] == pytest.approx(
        3.0 / (2 * np.pi * 2.0))


def test_a_log_axis_only_where_the_values_span_more_than_a_decade(logs, drawn, tmp_path):
    log = logs["risk-aware"]
    plots.save_figures(log, tmp_path)
    trace = log.filter_trace()
    assert trace.max() / min(trace.min(), 0.5) < 10
    assert drawn[1].axes[0].get_yscale() == "linear"
    rho = np.asarray(log.team.params.rho1)
    low, high = drawn[1].axes[0].get_ylim()
    assert low < rho.min() and high > trace.max()  # the bound is inside the axes
    growing = np.geomspace(1, 1000, log.steps)[:, None, None, None]
    plots.save_figures(replace(log, covariance=log.covariance * growing), tmp_path)
    assert drawn[-3].axes[0].get_yscale() == "log"


def test_side_by_side_panels_share_ranges_one_legend_one_colour_bar(logs, drawn, tmp_path):
    figures.trails_side_by_side(logs, tmp_path / "t.png")
    figures.distances(logs, tmp_path / "d.png")
    figures.traces_per_arm(logs, tmp_path / "p.png")
    for fig in drawn:
        panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
        assert len({ax.get_xlim() for ax in panels}) == 1
        assert len({ax.get_ylim() for ax in panels}) == 1
        assert len(fig.legends) == 1 and not any(ax.get_legend() for ax in fig.axes)
    seed = logs["risk-aware"].seed
    assert f"run seed {seed} in every arm" in drawn[0].get_suptitle()
    assert len(drawn[0].axes) == len(logs) + 1  # one colour bar for all


def test_arms_differ_in_line_style_and_marker_not_only_colour():
    arms = ["risk-aware", "no-risk", "robot-risk", "mine", "yours", "theirs"]
    styles = style.arm_styles(arms)
    assert len({s[0] for s in styles.values()}) == len(arms)
    assert len({(s[1], s[2]) for s in styles.values()}) == len(arms)
    assert styles["no-risk"] == style.ARM_STYLES["no-risk"]


def test_figures_leave_matplotlibs_global_settings_alone(logs, tmp_path):
    before = dict(matplotlib.rcParams)
    backend = matplotlib.get_backend()
    plots.save_figures(logs["risk-aware"], tmp_path)
    after = dict(matplotlib.rcParams)
    assert {k for k in before if before[k] != after[k]} <= {"backend"}
    assert matplotlib.get_backend() == backend
