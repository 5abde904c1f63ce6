"""The figures of a study (perfbox.studies.figures) and of one flight (perfbox.plots.flight):
every strategy on its own scale, no panels of round-off, the flight's six panels."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox.plots.figures import FigureSet, parallel_drawing, render_pngs
from perfbox.plots.flight import flight_figure, top_of_climb
from perfbox.studies import figures
from perfbox.studies.report import metrics_for


def _results(n: int = 20) -> pd.DataFrame:
    rng = np.random.default_rng(1)
    rows = []
    for sid in range(n):
        mass = 25000.0 + 400.0 * sid
        for strategy, shift in (("fixed", 0.0), ("small", -0.5), ("large", 9.0)):
            rows.append({"scenario_id": sid, "strategy": strategy, "mass_kg": mass,
                         "mach": 0.75, "delta_time_pct": 1e-14 * rng.normal(),
                         "delta_distance_pct": shift * (1 + 0.1 * rng.normal()),
                         "delta_fuel_pct": shift + mass / 1e5})
    return pd.DataFrame(rows)


def _common():
    return {"reference": "fixed", "all_strategies": ["fixed", "small", "large"]}


def test_each_strategy_has_its_own_scale_and_round_off_is_not_drawn() -> None:
    results = _results()
    metrics = metrics_for("climb", ["fixed", "small", "large"])
    fig = figures.delta_bars_figure(results, metrics, ["small", "large"], **_common())
    assert len(fig.axes) == 2 * 2  # Δt (round-off only) dropped: Δd and Δfuel × 2 strategies
    assert "no difference" in fig.get_suptitle() and "Δt" in fig.get_suptitle()
    small, large = fig.axes[0].get_ylim(), fig.axes[1].get_ylim()
    assert max(abs(v) for v in small) < 1.0 < max(abs(v) for v in large)
    for build in (figures.delta_distribution_figure, figures.delta_box_figure):
        assert len(build(results, metrics, ["small", "large"], **_common()).axes) == 4


def test_differences_against_each_varied_input() -> None:
    results = _results()
    metrics = metrics_for("climb", ["fixed", "small", "large"])
    fig = figures.delta_inputs_figure(results, metrics, ["small", "large"], **_common())
    assert figures.varying_inputs(results) == ["mass_kg"]  # Mach is constant
    assert len(fig.axes) == 4  # (Δd, Δfuel) × (small, large) against the mass
    slope_line = fig.axes[2].lines[1]  # row (Δfuel, small): rises 1 % per 100 t
    x, y = slope_line.get_xdata(), slope_line.get_ydata()
    assert np.isclose((y[1] - y[0]) / (x[1] - x[0]), 1e-5)



def test_a_large_study_draws_a_bounded_subset_but_fits_every_point() -> None:
    results = _results(n=6000)
    metrics = metrics_for("climb", ["fixed", "small", "large"])
    fig = figures.delta_inputs_figure(results, metrics, ["small", "large"], **_common())
    for ax in fig.axes:
        assert len(ax.lines[0].get_xdata()) == figures.MAX_POINTS
    # the line is still the least-squares fit of all 6,000 scenarios: 1 % per 100 t
    x, y = fig.axes[2].lines[1].get_xdata(), fig.axes[2].lines[1].get_ydata()
    assert np.isclose((y[1] - y[0]) / (x[1] - x[0]), 1e-5)
    assert np.isclose(x[1], 25000.0 + 400.0 * 5999)

def test_flight_figure_has_twist_fuel_mass_and_the_top_of_climb() -> None:
    result = perfbox.fly("crj700", perfbox.FlightProfile(cruise_distance_km=100.0),
                         mass_kg=30000.0, strategy="min_fuel")
    fig = flight_figure(result.history, title="case")
    labels = {ax.get_ylabel() for ax in fig.axes}
    assert {"winglet twist ξ [deg]", "fuel burned [kg]", "mass [kg]", "Mach"} <= labels
    toc = top_of_climb(result.history)
    assert toc["altitude_ft"] == result.summary["toc_alt_ft"]
    path = fig.axes[0]
    assert "TOC" in [line.get_label() for line in path.lines]
    assert fig.get_suptitle().startswith("case\n")
    speeds = fig.axes[1]
    assert [t.get_text() for t in speeds.get_legend().get_texts()] == ["CAS", "TAS", "Mach"]


def test_baseline_table_gives_the_reference_values() -> None:
    from perfbox.studies.report import baseline_table

    results = pd.DataFrame({"strategy": ["fixed", "fixed", "fixed", "a"],
                            "status": ["ok", "ok", "failed", "ok"],
                            "climb_time_s": [1000.0, 1200.0, 9999.0, 5.0]})
    table = baseline_table(results, metrics_for("climb", ["fixed", "a"]), "fixed")
    assert table.loc["climb_time_s", "mean ± std"] == "1100 ± 141"  # std √20000 = 141.4
    assert table.loc["climb_time_s", "n"] == "2"


# ------------------------------------------------------------ layout and parallel drawing

def _histories() -> pd.DataFrame:
    """Two scenarios' climbs, three strategies (altitude against distance, a twist step)."""
    rows = []
    for sid in (0, 1):
        for k, strategy in enumerate(("fixed", "small", "large")):
            distance = np.linspace(0.0, 180.0 + 10 * sid, 40)
            rows.append(pd.DataFrame({
                "scenario_id": sid, "strategy": strategy, "distance_km": distance,
                "altitude_ft": 5000.0 + 30000.0 * np.sqrt(distance / distance[-1]),
                "twist_deg": np.where(distance > 90.0, 0.5 * k, -0.5 * k),
                "t_s": 6.0 * distance, "fuel_kg": 4.0 * distance}))
    return pd.concat(rows, ignore_index=True)


def _figure_set() -> FigureSet:
    """Every study figure kind (and the Monte Carlo ones) on small synthetic data."""
    from perfbox.plots import distributions as plots

    results = _results()
    metrics = metrics_for("climb", ["fixed", "small", "large"])
    compared = ["small", "large"]
    histories = _histories()
    cruise = _results(n=12).assign(mach=lambda f: 0.72 + 0.02 * (f["scenario_id"] % 3),
                                   cruise_alt_ft=lambda f: 30000.0 + 1000 * (f["scenario_id"] % 4),
                                   mass_kg=lambda f: 25000.0 + 5000.0 * (f["scenario_id"] // 6))
    rate = metrics_for("cruise", ["fixed", "small"])
    rate = next(m for m in rate if m.key == "fuel_rate")
    cruise[rate.pct_col] = cruise["delta_fuel_pct"]
    samples = {f"{m.label} [%]": {s: results.loc[results["strategy"] == s, m.pct_col]
                                  for s in compared} for m in metrics}
    curve = {"n": np.arange(1, 21), "mean": np.linspace(1, 2, 20),
             "low": np.linspace(0, 1.9, 20), "high": np.linspace(2, 2.1, 20)}
    sensitivity = pd.DataFrame({"input": ["mass_kg", "mach"] * 2, "panel": ["a", "a", "b", "b"],
                                "src": [0.9, -0.1, 0.2, 0.7]})
    built = {
        "example_flight": lambda: figures.example_flight_figure(
            histories[histories["scenario_id"] == 0], ["fixed", "small", "large"],
            title="a scenario"),
        "trajectories": lambda: figures.trajectories_figure(
            histories, ["fixed", "small", "large"], title="every flight", highlight=1),
        "bars": lambda: figures.delta_bars_figure(results, metrics, compared, **_common()),
        "distributions": lambda: figures.delta_distribution_figure(results, metrics, compared,
                                                                   **_common()),
        "boxes": lambda: figures.delta_box_figure(results, metrics, compared, **_common()),
        "inputs": lambda: figures.delta_inputs_figure(results, metrics, compared, **_common()),
        "cruise_map": lambda: figures.cruise_map_figure(cruise, rate, ["small"],
                                                        reference="fixed"),
        "mc_distributions": lambda: plots.distributions_figure(samples),
        "convergence": lambda: plots.convergence_figure({"a": curve, "b": curve}, label="Δ"),
        "sensitivity": lambda: plots.sensitivity_figure(sensitivity, value_columns=["src"],
                                                        panel="panel"),
    }
    out = FigureSet()
    for weight, (name, build) in enumerate(built.items()):
        out.add(name, build, weight=weight)
    return out


def _drawn_texts(fig) -> list[tuple[str, object]]:
    """Every non-empty text drawn when ``fig`` is saved, with its extent [px]."""
    from matplotlib.text import Text

    drawn = []
    real = Text.draw

    def recording(self, renderer):
        real(self, renderer)
        if self.get_visible() and self.get_text().strip():
            drawn.append((self.get_text(), self.get_window_extent(renderer)))

    Text.draw = recording
    try:
        fig.canvas.draw()
    finally:
        Text.draw = real
    return drawn


def test_every_text_lies_on_the_canvas_and_no_panel_overlaps_another() -> None:
    """Each figure is drawn and every text that is drawn (tick labels, axis labels, titles,
    legends, the suptitle, annotations) lies inside the canvas (to 1 px); the decorations
    of neighbouring panels (their tight boxes, labels included) do not overlap (1 px)."""
    for name, fig in _figure_set().items():
        width, height = fig.canvas.get_width_height()
        texts = _drawn_texts(fig)
        assert texts, name
        for text, box in texts:
            assert box.x0 >= -1 and box.y0 >= -1 and box.x1 <= width + 1 \
                and box.y1 <= height + 1, (name, text, box, (width, height))
        renderer = fig.canvas.get_renderer()
        cells = [ax for ax in fig.axes if ax.get_subplotspec() is not None]
        boxes = [ax.get_tightbbox(renderer) for ax in cells]
        for i in range(len(cells)):
            for j in range(i + 1, len(cells)):
                a, b = boxes[i], boxes[j]
                overlap_x = min(a.x1, b.x1) - max(a.x0, b.x0)
                overlap_y = min(a.y1, b.y1) - max(a.y0, b.y0)
                assert min(overlap_x, overlap_y) <= 1.0, (name, i, j, a, b)
        title = fig._suptitle
        if title is not None and title.get_text():
            top = title.get_window_extent(renderer)
            assert all(top.y0 >= box.y1 - 1.0 for box in boxes), name


def test_the_figures_are_laid_out_without_a_layout_engine() -> None:
    """place_axes lays a figure out once: no layout engine is left to run again (and to
    draw the figure a second time) at every save."""
    for name, fig in _figure_set().items():
        assert fig.get_layout_engine() is None, name


def test_figures_are_made_when_first_asked_for() -> None:
    made = []
    figures_ = FigureSet()
    figures_.add("a", lambda: made.append("a") or figures._empty("a"))
    figures_.add("b", lambda: made.append("b") or figures._empty("b"))
    assert list(figures_) == ["a", "b"] and made == []
    assert figures_["b"] is figures_["b"] and made == ["b"]


@pytest.mark.skipif(not parallel_drawing(2), reason="forked drawing needs Linux and one thread")
def test_parallel_drawing_gives_the_serial_bytes() -> None:
    """The PNGs drawn by two forked processes are byte for byte those drawn here, one
    after the other, and come back in the order asked for."""
    serial = render_pngs(_figure_set(), dpi=40, workers=1)
    parallel = render_pngs(_figure_set(), dpi=40, workers=2)
    assert list(parallel) == list(serial)
    assert parallel == serial
    assert all(png.startswith(b"\x89PNG") for png in parallel.values())
