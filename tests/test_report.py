"""Tests of perfbox.studies.report: statistics, tables, HTML/Markdown, figures, atomic writes."""

from __future__ import annotations

import base64
import re

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from scipy import stats

from perfbox.plots.figures import figure_to_png
from perfbox.studies import figures, render, report
from perfbox.studies.render import ReportSection
from perfbox.studies.report import (
    compare,
    metrics_for,
    summarize,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"  # PNG specification (ISO/IEC 15948), section 5.2


def test_csv_round_trip_is_exact_and_keeps_empty_text(tmp_path):
    rng = np.random.default_rng(5)
    x = rng.standard_normal(500) * 10.0 ** rng.integers(-12, 12, 500)
    frame = pd.DataFrame({"x": x, "status": ["ok"] * 499 + ["failed"],
                          "error": [""] * 499 + ["TrimError: a, b; \"quoted\"\nline"]})
    report.write_csv(frame, tmp_path / "f.csv")
    back = report.read_csv(tmp_path / "f.csv", text_columns=("status", "error"))
    assert np.array_equal(back["x"].to_numpy(), x)  # bit for bit
    assert list(back["error"]) == list(frame["error"])


# ------------------------------------------------------------------------ statistics

def _flown() -> pd.DataFrame:
    """Three scenarios × (fixed, a, b); scenario 1's reference failed."""
    rows = []
    for sid, base in enumerate((100.0, 200.0, 300.0)):
        for strategy, factor in (("fixed", 1.0), ("a", 0.9), ("b", 1.05)):
            rows.append({"scenario_id": sid, "strategy": strategy,
                         "climb_time_s": base * factor, "climb_distance_km": base / 10 * factor,
                         "climb_fuel_kg": base * 2 * factor,
                         "status": "failed" if (sid, strategy) == (1, "fixed") else "ok"})
    return pd.DataFrame(rows)


def test_compare_differences_and_failed_references():
    metrics = metrics_for("climb", ["fixed", "a", "b"])
    out = compare(_flown(), metrics=metrics, reference="fixed")
    a = out[out["strategy"] == "a"].set_index("scenario_id")
    assert a.loc[0, "delta_time_s"] == pytest.approx(-10.0, rel=1e-12)  # 0.9·100 − 100
    assert a.loc[2, "delta_fuel_pct"] == pytest.approx(-10.0, rel=1e-12)
    assert np.isnan(a.loc[1, "delta_time_s"]) and np.isnan(a.loc[1, "delta_fuel_pct"])
    b = out[out["strategy"] == "b"].set_index("scenario_id")
    assert b.loc[2, "delta_distance_pct"] == pytest.approx(5.0, rel=1e-12)
    fixed = out[out["strategy"] == "fixed"]
    assert (fixed.loc[fixed["status"] == "ok", "delta_time_s"] == 0.0).all()


def test_summary_statistics_match_numpy():
    metrics = metrics_for("climb", ["fixed", "a", "b"])
    rng = np.random.default_rng(2)
    rows = []
    for sid in range(40):
        base = rng.uniform(500, 900)
        for strategy in ("fixed", "a"):
            f = 1.0 if strategy == "fixed" else rng.normal(0.99, 0.01)
            rows.append({"scenario_id": sid, "strategy": strategy, "climb_time_s": base * f,
                         "climb_distance_km": base / 9 * f, "climb_fuel_kg": base * f,
                         "status": "ok"})
    results = compare(pd.DataFrame(rows), metrics=metrics, reference="fixed")
    summary = summarize(results, metrics=metrics, strategies=["a"])
    assert list(summary["quantity"]) == ["Δt [s]", "Δt [%]", "Δd [km]", "Δd [%]",
                                         "Δfuel [kg]", "Δfuel [%]"]
    row = summary.set_index("quantity").loc["Δt [%]"]
    x = results.loc[results["strategy"] == "a", "delta_time_pct"].to_numpy()
    assert row["n"] == 40
    np.testing.assert_allclose(
        [row["mean"], row["std"], row["min"], row["max"], row["p2_5"], row["p97_5"]],
        [x.mean(), x.std(ddof=1), x.min(), x.max(), np.quantile(x, 0.025),
         np.quantile(x, 0.975)], rtol=1e-12)


def test_summary_of_one_or_no_value():
    metrics = metrics_for("climb", ["fixed", "a"])
    flown = _flown()
    flown = flown[(flown["scenario_id"] != 2) & (flown["strategy"] != "b")]
    summary = summarize(compare(flown, metrics=metrics, reference="fixed"), metrics=metrics,
                        strategies=["a"])
    assert (summary["n"] == 1).all() and summary["std"].isna().all()
    assert (summary["mean"] == summary["min"]).all()


def test_metrics_per_kind():
    assert [m.column for m in metrics_for("cruise", ["fixed", "min_fuel"])] == [
        "cruise_time_s", "cruise_distance_km", "cruise_fuel_kg", "cruise_fuel_kg_per_km"]
    totals = metrics_for("climb_cruise", ["fixed", "min_cost"])
    assert [m.column for m in totals] == ["time_s", "distance_km", "fuel_kg", "cost_kg"]
    assert len(metrics_for("climb_cruise", ["fixed", "min_fuel"])) == 3


def test_cost_is_fuel_plus_cost_index_times_time():
    metrics = metrics_for("climb_cruise", ["fixed", "min_cost"])
    flown = pd.DataFrame({"scenario_id": [0, 0], "strategy": ["fixed", "min_cost"],
                          "time_s": [3600.0, 3540.0], "distance_km": [900.0, 900.0],
                          "fuel_kg": [2000.0, 2010.0], "cost_index_kg_min": [10.0, 10.0],
                          "status": ["ok", "ok"]})
    out = compare(flown, metrics=metrics, reference="fixed")
    # 2000 + 10 · 60 = 2600 kg; 2010 + 10 · 59 = 2600 kg: equal cost
    np.testing.assert_allclose(out["cost_kg"], [2600.0, 2600.0], rtol=1e-15)
    assert out["delta_cost_kg"].iloc[1] == pytest.approx(0.0, abs=1e-9)


# ------------------------------------------------------------------------------ tables

@pytest.mark.parametrize(("mean", "std", "text"), [
    (-12.345, 4.56, "-12.3 ± 4.6"),
    (-0.4567, 0.0123, "-0.457 ± 0.012"),
    (1234.5, 210.0, "1234 ± 210"),
    (0.5, float("nan"), "0.5"),
    (-2.0, 4.8e-15, "-2.000 ± 0.000"),  # at most four significant digits of the mean
    (-1.2e-14, 1.1e-13, "0"),  # round-off level (issue 17: printed as 0, not 1e-14 ± 1e-13)
    (float("nan"), 1.0, ""),
])
def test_mean_std_format(mean, std, text):
    assert report.format_mean_std(mean, std) == text


def test_markdown_table_escapes_and_aligns():
    frame = pd.DataFrame({"a|b": ["x|y", "two\nlines"], "n": [1.5, np.nan]},
                         index=pd.Index(["r1", "r2"], name="row"))
    lines = render.markdown_table(frame).splitlines()
    assert lines[0] == "| row | a\\|b | n |"
    assert lines[1] == "|---|---|---|"
    assert lines[2] == "| r1 | x\\|y | 1.5 |" and lines[3] == "| r2 | two lines |  |"


def test_pretty_tables_hold_the_summary_numbers():
    summary = pd.DataFrame([
        {"strategy": "a", "quantity": "Δt [s]", "column": "delta_time_s", "n": 5,
         "mean": -3.21, "std": 0.5, "min": -4.0, "p2_5": -3.9, "p97_5": -2.5, "max": -2.4}])
    table = report.mean_std_table(summary, ["a"])
    assert table.loc["Δt [s]", "a (n=5)"] == "-3.21 ± 0.50"
    spread = report.spread_table(summary, "a")
    assert list(spread.columns) == ["mean", "std", "min", "2.5 %", "97.5 %", "max", "n"]
    assert float(spread.loc["Δt [s]", "2.5 %"]) == -3.9


def test_html_is_self_contained_and_escaped():
    png = figure_to_png(Figure(figsize=(1, 1)), dpi=20)
    table = pd.DataFrame({"error": ["<script>alert(1)</script>"]})
    page = render.render_html("T <1>", [
        ReportSection("S", paragraphs=("a < b",), table=table),
        ReportSection("F", figure="fig", caption="cap")], images={"fig": png})
    assert "<script>" not in page and "&lt;script&gt;" in page and "T &lt;1&gt;" in page
    data = re.search(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page).group(1)
    assert base64.b64decode(data) == png and png.startswith(PNG_SIGNATURE)
    markdown = render.render_markdown("T", [ReportSection("F", figure="fig", caption="cap")],
                                      figure_files={"fig": "fig.png"})
    assert "![cap](fig.png)" in markdown


def test_png_rendering_is_deterministic():
    fig = Figure(figsize=(2, 2))
    fig.subplots().plot([0, 1], [1, 0])
    assert figure_to_png(fig, dpi=30) == figure_to_png(fig, dpi=30)


# ----------------------------------------------------------------------------- figures

def _results(n=60, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for sid in range(n):
        for strategy, shift in (("fixed", 0.0), ("a", -0.5), ("b", 0.3)):
            rows.append({"scenario_id": sid, "strategy": strategy,
                         "delta_time_pct": 0.0 if shift == 0 else rng.normal(shift, 0.2),
                         "delta_distance_pct": rng.normal(), "delta_fuel_pct": rng.normal()})
    return pd.DataFrame(rows)


def test_distribution_figure_draws_the_fitted_normal_and_a_density():
    results = _results()
    metrics = metrics_for("climb", ["fixed", "a", "b"])
    fig = figures.delta_distribution_figure(results, metrics, ["a", "b"], reference="fixed",
                                           all_strategies=["fixed", "a", "b"])
    assert len(fig.axes) == 3 * 2  # a row per metric, a column per strategy
    for ax, strategy in zip(fig.axes[:2], ("a", "b"), strict=True):  # Δt [%]
        x = results.loc[results["strategy"] == strategy, "delta_time_pct"].to_numpy()
        (line,) = ax.lines
        peak = stats.norm.pdf(0.0, scale=x.std(ddof=1))  # 1 / (σ √(2π))
        assert line.get_ydata().max() == pytest.approx(peak, rel=2e-3)
        assert line.get_xdata()[np.argmax(line.get_ydata())] == pytest.approx(x.mean(),
                                                                             abs=0.02)
        area = sum(p.get_height() * p.get_width() for p in ax.patches)
        assert area == pytest.approx(1.0, rel=1e-9)


def test_distribution_of_identical_values_is_a_line():
    results = pd.DataFrame({"scenario_id": range(5), "strategy": "a",
                            "delta_time_pct": -2.0 + 1e-15 * np.arange(5)})
    metric = metrics_for("climb", ["fixed", "a"])[0]
    fig = figures.delta_distribution_figure(results, [metric], ["a"], reference="fixed",
                                           all_strategies=["fixed", "a"])
    (line,) = fig.axes[0].lines
    assert not fig.axes[0].patches and line.get_xdata()[0] == pytest.approx(-2.0)


def test_bar_figure_heights_are_the_differences():
    results = _results(n=12)
    metrics = metrics_for("climb", ["fixed", "a"])
    fig = figures.delta_bars_figure(results, metrics, ["a"], reference="fixed",
                                   all_strategies=["fixed", "a"], max_scenarios=10)
    (bars,) = fig.axes[0].collections  # one collection: a polygon from 0 per bar
    heights = [path.vertices[1, 1] for path in bars.get_paths()]
    assert all(path.vertices[0, 1] == 0.0 for path in bars.get_paths())
    expected = results.loc[results["strategy"] == "a", "delta_time_pct"].to_numpy()[:10]
    np.testing.assert_allclose(heights, expected, rtol=1e-15)
    assert "first 10 of 12" in fig.get_suptitle()


def test_cruise_map_lines_are_means_per_altitude():
    rows = []
    for mass in (22680.0, 31751.0):
        for mach in (0.72, 0.78):
            for alt in (30000.0, 32000.0, 34000.0):
                for rep in range(2):  # repeated points are averaged
                    rows.append({"strategy": "min_fuel", "mass_kg": mass, "mach": mach,
                                 "cruise_alt_ft": alt, "delta_fuel_rate_pct":
                                 -0.1 * mach - alt / 1e5 + rep * 0.01 + mass / 1e6})
    results = pd.DataFrame(rows)
    metric = metrics_for("cruise", ["fixed", "min_fuel"])[-1]
    fig = figures.cruise_map_figure(results, metric, ["min_fuel"], reference="fixed")
    assert len(fig.axes) == 2
    line = fig.axes[1].lines[1]  # heaviest mass, M 0.78
    expected = [-0.078 - alt / 1e5 + 0.005 + 31751.0 / 1e6 for alt in (30000, 32000, 34000)]
    np.testing.assert_allclose(line.get_ydata(), expected, rtol=1e-12)
    assert figures.cruise_map_figure(results.drop(columns="mach"), metric, ["min_fuel"],
                                    reference="fixed") is None


def test_example_flight_figure_has_altitude_and_twist_per_strategy():
    history = pd.DataFrame({"distance_km": [0.0, 50.0, 120.0], "altitude_ft": [5e3, 2e4, 3.5e4],
                            "twist_deg": [-2.67, 3.0, 5.0]})
    histories = pd.concat([history.assign(strategy=s) for s in ("fixed", "min_time")])
    fig = figures.example_flight_figure(histories, ["fixed", "min_time"], title="t")
    ax_alt, ax_twist = fig.axes
    assert len(ax_alt.lines) == len(ax_twist.lines) == 2
    np.testing.assert_array_equal(ax_twist.lines[1].get_ydata(), history["twist_deg"])
