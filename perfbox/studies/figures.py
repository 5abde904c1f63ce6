"""Study figures: differences per scenario, their spread and their dependence on
the scenario inputs, and the flights themselves.

Built on :class:`matplotlib.figure.Figure` directly (no pyplot state, no
display needed, the user's backend untouched). Every compared strategy is drawn
on its own scale (a panel per metric and strategy), so a −0.5 % difference is
not flattened next to a +9 % one; a panel whose differences are all at
round-off level (:data:`perfbox.studies.report.ROUND_OFF`) is not drawn as data
but says "no difference".
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from perfbox.plots.figures import new_figure, place_axes
from perfbox.studies.report import ROUND_OFF, Metric
from perfbox.units import LB

INPUT_COLUMNS = ("start_alt_ft", "cas1_kt", "accel_alt_ft", "cas2_kt", "mach", "cruise_alt_ft",
                 "mass_kg", "isa_dev_K", "cg_pct_mac", "accel_vs_fpm", "total_distance_km",
                 "input_cruise_distance_km", "cost_index_kg_min")
"""Scenario inputs a study may vary, in the order they are drawn."""
STYLES = ("-", "--", "-.", ":")


def strategy_colors(strategies: Sequence[str]) -> dict[str, str]:
    """Return a fixed matplotlib colour per strategy (by position)."""
    return {s: f"C{i % 10}" for i, s in enumerate(strategies)}


def degenerate(values: np.ndarray) -> bool:
    """True when there is nothing to draw: no values, or all at round-off level."""
    values = values[np.isfinite(values)]
    return values.size == 0 or bool(np.all(np.abs(values) < ROUND_OFF))


def _no_difference(ax: Axes, title: str, values: np.ndarray) -> None:
    ax.set_axis_off()
    finite = values[np.isfinite(values)]
    text = ("no compared scenarios" if finite.size == 0
            else f"no difference\n(|Δ| < {ROUND_OFF:g} in all {finite.size} scenarios)")
    ax.text(0.5, 0.5, f"{title}\n{text}", ha="center", va="center", fontsize="small",
            transform=ax.transAxes, color="0.35")


def _values(results: pd.DataFrame, strategy: str, column: str) -> np.ndarray:
    return results.loc[results["strategy"] == strategy, column].to_numpy(dtype=float)


def informative(results: pd.DataFrame, metrics: Sequence[Metric], strategies: Sequence[str],
                *, percent: bool = True) -> tuple[list[Metric], str]:
    """The metrics with a difference to draw for some strategy, and a note naming the
    others ("" when none is left out)."""
    kept, dropped = [], []
    for metric in metrics:
        column = metric.pct_col if percent else metric.delta_col
        if all(degenerate(_values(results, s, column)) for s in strategies):
            dropped.append(metric.label)
        else:
            kept.append(metric)
    note = (f"; no difference (|Δ| < {ROUND_OFF:g}) in {', '.join(dropped)}" if dropped
            else "")
    return kept, note


def _empty(title: str) -> Figure:
    fig = new_figure(6.0, 1.5)
    fig.text(0.5, 0.5, title, ha="center", va="center")
    return place_axes(fig)


def varying_inputs(results: pd.DataFrame) -> list[str]:
    """The scenario inputs that take more than one value in ``results``."""
    return [c for c in INPUT_COLUMNS if c in results and results[c].nunique() > 1]


def example_flight_figure(histories: pd.DataFrame, strategies: Sequence[str], *,
                          title: str) -> Figure:
    """Altitude and winglet twist against ground distance, one line per strategy.

    ``histories`` holds the time histories of one scenario with a ``strategy``
    column (``distance_km, altitude_ft, twist_deg``). The reference (first)
    strategy is drawn wide and pale underneath, the others in their own line
    style on top, so lines that coincide stay visible; the legend gives each
    strategy's final distance.
    """
    colors = strategy_colors(strategies)
    fig = new_figure(8.0, 6.5)
    ax_alt, ax_twist = fig.subplots(2, 1, sharex=True)
    for k, strategy in enumerate(strategies):
        part = histories[histories["strategy"] == strategy]
        if part.empty:
            continue
        style = {"color": colors[strategy], "linestyle": STYLES[k % len(STYLES)],
                 "linewidth": 4.0 if k == 0 else 1.6, "alpha": 0.45 if k == 0 else 1.0,
                 "zorder": 1 if k == 0 else 2 + k}
        label = f"{strategy}: {part['distance_km'].iloc[-1]:,.0f} km"
        if "t_s" in part and "fuel_kg" in part:
            label += (f", {part['t_s'].iloc[-1] / 60.0:,.1f} min, "
                      f"{part['fuel_kg'].iloc[-1]:,.0f} kg")
        ax_alt.plot(part["distance_km"], part["altitude_ft"], label=label, **style)
        ax_twist.plot(part["distance_km"], part["twist_deg"], drawstyle="steps-post",
                      label=strategy, **style)
    ax_alt.set_ylabel("pressure altitude [ft]")
    ax_twist.set_ylabel("winglet twist ξ [deg]")
    ax_twist.set_xlabel("ground distance [km]")
    # a flight that descends at the end has its lower right corner taken by the descent
    alt = histories["altitude_ft"].to_numpy(dtype=float)
    descends = alt.size > 0 and alt[-1] < 0.5 * np.nanmax(alt)
    ax_alt.legend(loc="lower center" if descends else "lower right", fontsize="small")
    for ax in (ax_alt, ax_twist):
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    return place_axes(fig)


def trajectories_figure(histories: pd.DataFrame, strategies: Sequence[str], *,
                        title: str, highlight: int | None = None) -> Figure:
    """Every scenario's flight path and twist schedule, a column per strategy.

    Top row: pressure altitude [ft] against ground distance [km]; bottom row:
    winglet twist [deg] against pressure altitude [ft] (the twist schedule).
    Scenario ``highlight`` is drawn in black.
    """
    colors = strategy_colors(strategies)
    fig = new_figure(3.8 * len(strategies) + 0.8, 7.0)
    axes = np.asarray(fig.subplots(2, len(strategies), sharex="row", sharey="row",
                                   squeeze=False))
    for col, strategy in enumerate(strategies):
        part = histories[histories["strategy"] == strategy]
        ax_path, ax_twist = axes[:, col]
        for sid, flight in part.groupby("scenario_id", sort=True):
            shown = sid == highlight
            style = {"color": "k" if shown else colors[strategy], "alpha": 1.0 if shown else 0.3,
                     "linewidth": 1.6 if shown else 0.8, "zorder": 3 if shown else 2}
            ax_path.plot(flight["distance_km"], flight["altitude_ft"], **style)
            ax_twist.plot(flight["altitude_ft"], flight["twist_deg"], **style)
        n = part["scenario_id"].nunique()
        ax_path.set_title(f"{strategy} ({n} scenarios)")
        ax_path.set_xlabel("ground distance [km]")
        ax_twist.set_xlabel("pressure altitude [ft]")
        for ax in (ax_path, ax_twist):
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelleft=col == 0)  # a row shares its vertical scale
    axes[0, 0].set_ylabel("pressure altitude [ft]")
    axes[1, 0].set_ylabel("winglet twist ξ [deg]")
    note = f"; scenario {highlight} in black" if highlight is not None else ""
    fig.suptitle(f"{title}{note}")
    return place_axes(fig)


def bars(ax: Axes, x: npt.NDArray[np.float64], heights: npt.NDArray[np.float64],
         width: float, color: str) -> PolyCollection:
    """Vertical bars of ``heights`` from 0, centred on ``x``, ``width`` wide (data units):
    one collection, not a patch per bar (as fast to lay out and draw for a hundred bars as
    for one); a bar of no finite height is not drawn. The vertical scale keeps 0 as an edge
    (as :meth:`~matplotlib.axes.Axes.bar`'s does)."""
    ok = np.isfinite(x) & np.isfinite(heights)
    x0, x1, h = x[ok] - 0.5 * width, x[ok] + 0.5 * width, heights[ok]
    zero = np.zeros_like(h)
    corners = np.stack((np.stack((x0, zero), -1), np.stack((x0, h), -1),
                        np.stack((x1, h), -1), np.stack((x1, zero), -1)), axis=1)
    collection = PolyCollection(corners, facecolors=color, edgecolors="none")
    collection.sticky_edges.y.append(0.0)
    ax.add_collection(collection, autolim=True)
    ax.autoscale_view()
    return collection


def delta_bars_figure(results: pd.DataFrame, metrics: Sequence[Metric],
                      strategies: Sequence[str], *, reference: str, all_strategies:
                      Sequence[str], max_scenarios: int = 100, percent: bool = True,
                      total: int | None = None) -> Figure:
    """Per-scenario bars of each metric's difference to the reference strategy,
    a row per metric and a column per strategy, each panel on its own scale
    (the first ``max_scenarios`` scenarios of ``results``, of ``total`` when
    ``results`` holds a subset)."""
    colors = strategy_colors(all_strategies)
    ids = np.sort(results["scenario_id"].unique())
    shown = ids[:max_scenarios]
    metrics, dropped = informative(results[results["scenario_id"].isin(shown)], metrics,
                                   strategies, percent=percent)
    if not metrics:
        return _empty(f"Difference to {reference} per scenario{dropped}")
    fig = new_figure(max(5.0, 0.09 * len(shown) + 2.5) * len(strategies) + 0.6,
                          2.3 * len(metrics) + 0.8)
    axes = np.asarray(fig.subplots(len(metrics), len(strategies), squeeze=False))
    for row, metric in enumerate(metrics):
        column = metric.pct_col if percent else metric.delta_col
        unit = "%" if percent else metric.unit
        for col, strategy in enumerate(strategies):
            ax = axes[row, col]
            part = results[results["strategy"] == strategy].set_index("scenario_id")
            values = part[column].reindex(shown).to_numpy(dtype=float)
            if degenerate(values):
                _no_difference(ax, f"{metric.label}, {strategy}", values)
                continue
            bars(ax, shown.astype(float), values, 0.8, colors[strategy])
            mean = float(np.nanmean(values))
            ax.axhline(mean, color="k", linewidth=0.8, linestyle="--",
                       label=f"mean {mean:.3g} {unit}")
            ax.axhline(0.0, color="k", linewidth=0.6)
            ax.ticklabel_format(axis="y", useOffset=False)
            ax.set_ylabel(f"{metric.label} [{unit}]")
            ax.set_title(f"{strategy} − {reference}", fontsize="medium")
            ax.grid(True, axis="y", alpha=0.3)
            ax.legend(loc="best", fontsize="x-small")
            ax.set_xlabel("scenario")
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    count = len(ids) if total is None else total
    note = f" (first {len(shown)} of {count:,} scenarios)" if len(shown) < count else ""
    fig.suptitle(f"Difference to {reference} per scenario{note}{dropped}")
    return place_axes(fig)


def delta_distribution_figure(results: pd.DataFrame, metrics: Sequence[Metric],
                              strategies: Sequence[str], *, reference: str,
                              all_strategies: Sequence[str]) -> Figure:
    """Histograms (density) of each metric's relative difference, a row per metric and
    a column per strategy, with the normal pdf of the same mean and standard deviation
    (ddof = 1) drawn over them (a vertical line when the spread is nil); no histogram
    for differences at round-off level."""
    colors = strategy_colors(all_strategies)
    metrics, dropped = informative(results, metrics, strategies)
    if not metrics:
        return _empty(f"Distribution of the differences{dropped}")
    fig = new_figure(3.4 * len(strategies) + 1.0, 2.4 * len(metrics) + 0.8)
    axes = np.asarray(fig.subplots(len(metrics), len(strategies), squeeze=False))
    for row, metric in enumerate(metrics):
        for col, strategy in enumerate(strategies):
            ax = axes[row, col]
            x = _values(results, strategy, metric.pct_col)
            x = x[np.isfinite(x)]
            if degenerate(x):
                _no_difference(ax, f"{metric.label}, {strategy}", x)
                continue
            ax.set_xlabel(f"{metric.label} [%] ({strategy} − {reference})")
            ax.grid(True, alpha=0.3)
            ax.ticklabel_format(useOffset=False)
            mean = float(np.mean(x))
            std = float(np.std(x, ddof=1)) if x.size > 1 else 0.0
            color = colors[strategy]
            if std <= 1e-9 * max(1.0, abs(mean)):
                ax.axvline(mean, color=color, linewidth=2.0, label=f"all {mean:.4g} (n={x.size})")
                ax.set_yticks([])
            else:
                edges = np.histogram_bin_edges(x, bins=min(30, max(5, int(np.sqrt(x.size)))))
                ax.hist(x, bins=edges, density=True, alpha=0.45, color=color,
                        label=f"n={x.size}")
                grid = np.linspace(min(edges[0], mean - 3 * std), max(edges[-1], mean + 3 * std),
                                   200)
                pdf = np.exp(-0.5 * ((grid - mean) / std) ** 2) / (std * np.sqrt(2.0 * np.pi))
                ax.plot(grid, pdf, color=color,
                        linewidth=1.5, label=f"normal μ={mean:.3g}, σ={std:.2g}")
            ax.legend(loc="best", fontsize="x-small")
        axes[row, 0].set_ylabel("density [1/%]")
    fig.suptitle(f"Distribution of the differences{dropped}")
    return place_axes(fig)


def delta_box_figure(results: pd.DataFrame, metrics: Sequence[Metric],
                     strategies: Sequence[str], *, reference: str,
                     all_strategies: Sequence[str]) -> Figure:
    """Box plots of each metric's relative difference, a panel per metric and
    strategy: the box (quartiles, whiskers at 1.5 IQR), every scenario as a dot and
    the mean with its 95 % confidence interval (± 1.96 σ/√n)."""
    colors = strategy_colors(all_strategies)
    metrics, dropped = informative(results, metrics, strategies)
    if not metrics:
        return _empty(f"Relative differences{dropped}")
    fig = new_figure(max(5.0, 2.6 * len(strategies) + 1.0), 2.6 * len(metrics) + 0.6)
    axes = np.asarray(fig.subplots(len(metrics), len(strategies), squeeze=False))
    rng = np.random.default_rng(0)  # the dots' horizontal jitter, the same every run
    for row, metric in enumerate(metrics):
        for col, strategy in enumerate(strategies):
            ax = axes[row, col]
            x = _values(results, strategy, metric.pct_col)
            x = x[np.isfinite(x)]
            if degenerate(x):
                _no_difference(ax, f"{metric.label}, {strategy}", x)
                continue
            ax.boxplot(x, widths=0.5, showfliers=False,
                       medianprops={"color": colors[strategy], "linewidth": 2})
            ax.plot(1 + rng.uniform(-0.12, 0.12, x.size), x, ".", color=colors[strategy],
                    alpha=0.5, ms=4)
            mean = float(np.mean(x))
            half = 1.96 * float(np.std(x, ddof=1)) / np.sqrt(x.size) if x.size > 1 else 0.0
            ax.errorbar([1.38], [mean], yerr=[half], fmt="D", color="k", ms=4, capsize=3,
                        label=f"mean {mean:.3g} ± {half:.2g}")
            ax.axhline(0.0, color="0.5", linewidth=0.6)
            ax.set_xticks([1], [f"{strategy} − {reference}"])
            ax.set_ylabel(f"{metric.label} [%]")
            ax.ticklabel_format(axis="y", useOffset=False)
            ax.grid(True, axis="y", alpha=0.3)
            ax.legend(loc="best", fontsize="x-small")
    fig.suptitle("Relative differences: quartiles, scenarios, mean ± 95 % CI"
                 + dropped.replace("; ", "\n"),
                 fontsize="medium")
    return place_axes(fig)


MAX_POINTS = 5000
"""Most points a scatter panel draws; a larger study shows an evenly spaced subset."""


def _thinned(index: npt.NDArray[np.intp]) -> npt.NDArray[np.intp]:
    """At most :data:`MAX_POINTS` of ``index``, evenly spaced (deterministic)."""
    if index.size <= MAX_POINTS:
        return index
    return index[np.linspace(0, index.size - 1, MAX_POINTS).round().astype(np.intp)]

def _input_rows(results: pd.DataFrame, metrics: Sequence[Metric],
                strategies: Sequence[str]) -> list[tuple[Metric, str]]:
    return [(m, s) for m in metrics for s in strategies
            if not degenerate(_values(results, s, m.pct_col))]


def delta_inputs_panels(results: pd.DataFrame, metrics: Sequence[Metric],
                        strategies: Sequence[str]) -> int:
    """The panels :func:`delta_inputs_figure` draws (0: it draws none, and is None)."""
    return len(varying_inputs(results)) * len(_input_rows(results, metrics, strategies))


def delta_inputs_figure(results: pd.DataFrame, metrics: Sequence[Metric],
                        strategies: Sequence[str], *, reference: str,
                        all_strategies: Sequence[str]) -> Figure | None:
    """Each metric's relative difference against each varied scenario input, a row
    per metric and strategy (its own scale), a column per input, with the
    least-squares line and the correlation r (of every scenario; a large study shows at most
    :data:`MAX_POINTS` of its points); None when no input varies."""
    inputs = varying_inputs(results)
    rows = _input_rows(results, metrics, strategies)
    if not inputs or not rows:
        return None
    colors = strategy_colors(all_strategies)
    fig = new_figure(2.9 * len(inputs) + 0.8, 2.2 * len(rows) + 0.8)
    # a column shares its input's scale, a row its difference's: tick labels on the
    # outer panels only
    axes = np.asarray(fig.subplots(len(rows), len(inputs), squeeze=False, sharex="col",
                                   sharey="row"))
    for r, (metric, strategy) in enumerate(rows):
        part = results[results["strategy"] == strategy]
        y = part[metric.pct_col].to_numpy(dtype=float)
        for c, name in enumerate(inputs):
            ax = axes[r, c]
            x = part[name].to_numpy(dtype=float)
            ok = np.isfinite(x) & np.isfinite(y)
            shown = _thinned(np.flatnonzero(ok))
            ax.plot(x[shown], y[shown], ".", color=colors[strategy],
                    ms=4 if shown.size < 2000 else 1.5, alpha=1.0 if shown.size < 2000 else 0.4)
            if ok.sum() > 2 and np.ptp(x[ok]) > 0:
                slope, intercept = np.polyfit(x[ok], y[ok], 1)
                grid = np.array([x[ok].min(), x[ok].max()])
                corr = np.corrcoef(x[ok], y[ok])[0, 1]
                ax.plot(grid, slope * grid + intercept, "k-", lw=0.8)
                ax.text(0.03, 0.92, f"r = {corr:+.2f}", transform=ax.transAxes,
                        fontsize="x-small")
            ax.grid(True, alpha=0.3)
            ax.ticklabel_format(useOffset=False)
            if r == len(rows) - 1:
                ax.set_xlabel(name)
            ax.label_outer()
        axes[r, 0].set_ylabel(f"{metric.label} [%]\n{strategy} − {reference}",
                              fontsize="small")
    sep = " " if len(inputs) > 1 else "\n"  # one narrow column: two lines, not clipped
    fig.suptitle(f"Relative difference to {reference}{sep}against each scenario input")
    return place_axes(fig)


def has_cruise_map(results: pd.DataFrame, metric: Metric) -> bool:
    """True when ``results`` has what :func:`cruise_map_figure` draws."""
    return {"mass_kg", "mach", "cruise_alt_ft", metric.pct_col}.issubset(results.columns)


def cruise_map_figure(results: pd.DataFrame, metric: Metric, strategies: Sequence[str], *,
                      reference: str) -> Figure | None:
    """Relative difference against cruise altitude, a line per Mach, a panel per mass
    (mean over repeated points); None when the results lack those columns."""
    if not has_cruise_map(results, metric):
        return None
    masses = np.unique(results["mass_kg"])
    machs = np.unique(results["mach"])
    gridded = len(masses) <= 6 and len(machs) <= 10
    n_cols = len(masses) if gridded else 1
    fig = new_figure(3.6 * n_cols + 1.0, 3.2 * len(strategies) + 0.8)
    axes = np.asarray(fig.subplots(len(strategies), n_cols, sharex=True, sharey="row",
                                   squeeze=False))
    for row, strategy in enumerate(strategies):
        part = results[results["strategy"] == strategy]
        if not gridded:
            ax = axes[row, 0]
            points = ax.scatter(part["cruise_alt_ft"], part[metric.pct_col], c=part["mach"],
                                s=12)
            fig.colorbar(points, ax=ax, label="Mach")
            ax.set_title(strategy)
            continue
        for col, mass in enumerate(masses):
            ax = axes[row, col]
            at_mass = part[part["mass_kg"] == mass]
            for mach in machs:
                line = (at_mass[at_mass["mach"] == mach].groupby("cruise_alt_ft")
                        [metric.pct_col].mean())
                ax.plot(line.index, line.to_numpy(), marker="o", markersize=3,
                        label=f"M {mach:.2f}")
            ax.set_title(f"{strategy}: {mass:,.0f} kg ({mass / LB:,.0f} lb)", fontsize="medium")
            ax.grid(True, alpha=0.3)
            ax.ticklabel_format(useOffset=False)
    for ax in axes[-1, :]:
        ax.set_xlabel("cruise altitude [ft]")
    for ax in axes[:, 0]:
        ax.set_ylabel(f"{metric.label} [%]")
    if gridded:
        for ax in axes.ravel():
            ax.label_outer()  # shared scales: tick labels on the outer panels
        axes[0, -1].legend(loc="best", fontsize="small")
    fig.suptitle(f"Relative cruise fuel difference to {reference}")
    return place_axes(fig)
