"""The uncertainty analysis of a study's results: intervals, convergence, sensitivity.

For every compared strategy and Δ column (``delta_fuel_pct`` ...) over the
compared scenarios (both runs ``ok``):

- ``intervals``: n, mean, standard deviation (ddof = 1), the 5 / 50 / 95 %
  percentiles (linear) and the 95 % confidence interval of the mean
  (:func:`perfbox.studies.statistics.best_interval`: t-based, or BCa bootstrap
  for a small sample whose normality is rejected; ``ci_method`` says which);
- ``convergence``: the running mean of each Δ% and its 95 % t interval against
  the number of scenarios (in scenario order);
- ``sensitivity``: the standardised regression coefficient of each Δ% on each
  varied input (random and grid fields), and with a Saltelli design
  (``sampling.sobol_indices``) the first-order and total Sobol indices ``S1``,
  ``ST`` (:func:`perfbox.studies.statistics.sobol_indices`; only when every
  scenario of the design was run: a ``max_scenarios`` cut breaks the design).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from perfbox.plots import distributions as plots
from perfbox.plots.figures import FigureSet
from perfbox.studies.columns import ResultColumns
from perfbox.studies.figures import strategy_colors
from perfbox.studies.outputs import FLIGHT_OUTPUTS
from perfbox.studies.render import ReportSection
from perfbox.studies.report import Metric
from perfbox.studies.spec import WIND_ERROR_COLUMNS, Study
from perfbox.studies.statistics import best_interval, running_mean, sobol_indices
from perfbox.studies.statistics import standardised_regression as src

INTERVAL_COLUMNS = ("strategy", "quantity", "column", "n", "mean", "std", "p5", "p50", "p95",
                    "ci_low", "ci_high", "ci_method")
"""Columns of :attr:`Analysis.intervals`."""
FIGURES = {
    "strategy_distributions": ("Distributions per strategy",
                               "Histogram and box plot (median, quartiles, 5–95 % whiskers "
                               "hidden outliers) of each relative difference, every panel on "
                               "its own scale; the black line is the mean."),
    "convergence": ("Convergence of the mean",
                    "Running mean of each relative difference and its 95 % t interval "
                    "against the number of scenarios; the dashed line is the final mean."),
    "sensitivity": ("Sensitivity of the differences",
                    "Standardised regression coefficients (and Sobol indices S1, ST with a "
                    "Saltelli design) of each relative difference on each input."),
}
"""Figure name -> (section title, caption)."""


@dataclass(frozen=True)
class Analysis:
    """The tables of the uncertainty analysis (see the module docstring)."""

    intervals: pd.DataFrame = field(repr=False)
    convergence: pd.DataFrame = field(repr=False)
    sensitivity: pd.DataFrame = field(repr=False)
    inputs: tuple[str, ...] = ()


def input_columns(study: Study, columns: ResultColumns) -> tuple[str, ...]:
    """The results columns of the study's varied inputs (random and grid fields, and the
    forecast errors of ``[wind_error]``) that take more than one value."""
    names = [f.name for f in study.fields if f.is_random or f.is_grid]
    if study.wind_error is not None:
        names += list(WIND_ERROR_COLUMNS)
    return columns.varying_inputs([f"input_{n}" if n in FLIGHT_OUTPUTS else n
                                   for n in names])


def analyse(study: Study, columns: ResultColumns, metrics: Sequence[Metric],
            strategies: Sequence[str]) -> Analysis:
    """Compute the :class:`Analysis` from a study's kept columns
    (:class:`perfbox.studies.columns.ResultColumns`)."""
    inputs = input_columns(study, columns)
    intervals, curves, sensitivity = [], [], []
    sobol = _sobol_blocks(study, columns)
    x = [columns.input(name) for name in inputs]
    for strategy in strategies:
        for metric in metrics:
            for column, quantity in ((metric.delta_col, f"{metric.label} [{metric.unit}]"),
                                     (metric.pct_col, f"{metric.label} [%]")):
                values = columns.column(strategy, column)
                intervals.append({"strategy": strategy, "quantity": quantity,
                                  "column": column, **_interval(values)})
            pct = columns.column(strategy, metric.pct_col)
            curve = running_mean(pct)
            curves.append(pd.DataFrame({"strategy": strategy,
                                        "quantity": f"{metric.label} [%]", **curve}))
            coefficients = src(x, pct) if inputs else np.zeros(0)
            row = {"strategy": strategy, "quantity": f"{metric.label} [%]"}
            first = total = np.full(len(inputs), np.nan)
            if sobol is not None:
                blocks = pct.reshape(-1, sobol)
                first, total = sobol_indices(blocks[0], blocks[1], blocks[2:])
            for j, name in enumerate(inputs):
                sensitivity.append({**row, "input": name, "src": float(coefficients[j]),
                                    "S1": float(first[j]), "ST": float(total[j])})
    names = ["strategy", "quantity", "input", "src", "S1", "ST"]
    return Analysis(intervals=pd.DataFrame(intervals, columns=list(INTERVAL_COLUMNS)),
                    convergence=(pd.concat(curves, ignore_index=True) if curves
                                 else pd.DataFrame()),
                    sensitivity=pd.DataFrame(sensitivity, columns=names), inputs=inputs)


def _interval(values: np.ndarray) -> dict[str, object]:
    x = values[np.isfinite(values)]
    if len(x) == 0:
        return {"n": 0, **dict.fromkeys(INTERVAL_COLUMNS[4:11], np.nan), "ci_method": ""}
    ci = best_interval(x)
    p5, p50, p95 = np.percentile(x, [5, 50, 95])
    return {"n": len(x), "mean": float(np.mean(x)),
            "std": float(np.std(x, ddof=1)) if len(x) > 1 else np.nan,
            "p5": float(p5), "p50": float(p50), "p95": float(p95),
            "ci_low": ci.low, "ci_high": ci.high, "ci_method": ci.method}


def _sobol_blocks(study: Study, columns: ResultColumns) -> int | None:
    """Rows per block of a complete Saltelli design, or None."""
    if not study.sampling.sobol_indices or columns.n != study.total_scenarios:
        return None
    return study.n_scenarios


def figures(study: Study, columns: ResultColumns, analysis: Analysis,
            metrics: Sequence[Metric], strategies: Sequence[str]) -> FigureSet:
    """The figures of :data:`FIGURES`, each made when first asked for (the sensitivity
    bars only when an input varies; each Δ% against each input is the study's own
    ``delta_inputs`` figure)."""
    colors = strategy_colors(study.strategies)
    samples = {f"{m.label} [%]": {s: columns.column(s, m.pct_col)  # the figure drops NaNs
                                  for s in strategies} for m in metrics}
    out = FigureSet()
    out.add("strategy_distributions", lambda: plots.distributions_figure(samples, colors),
            weight=len(samples) * len(strategies))
    curves, curve_colors = {}, {}
    for (strategy, quantity), part in analysis.convergence.groupby(
            ["strategy", "quantity"], sort=False):
        curves[f"{strategy}: {quantity}"] = {k: part[k].to_numpy(float)
                                            for k in ("n", "mean", "low", "high")}
        curve_colors[f"{strategy}: {quantity}"] = colors[str(strategy)]
    out.add("convergence", lambda: plots.convergence_figure(curves, label="Δ [%]",
                                                            colors=curve_colors),
            weight=len(curves))
    if analysis.inputs:
        table = analysis.sensitivity.assign(
            panel=analysis.sensitivity["strategy"] + ": " + analysis.sensitivity["quantity"])
        values = ["src"] + ([c for c in ("S1", "ST") if table[c].notna().any()])
        shown = table.groupby("panel", sort=False)["src"].transform(lambda v: v.abs().max())
        table = table[shown > 0.0]  # a quantity that does not vary has nothing to show
        if len(table):
            out.add("sensitivity", lambda: plots.sensitivity_figure(
                table, value_columns=values, panel="panel"), weight=table["panel"].nunique())
    return out


def sections(analysis: Analysis, figure_names: Sequence[str]) -> list[ReportSection]:
    """The report sections of the analysis: its tables, then its figures."""
    table = analysis.intervals.copy()
    shown = pd.DataFrame({
        "strategy": table["strategy"], "quantity": table["quantity"], "n": table["n"],
        "mean ± s.d.": [f"{m:.4g} ± {s:.3g}" for m, s in zip(table["mean"], table["std"],
                                                          strict=True)],
        "p5 / p50 / p95": [f"{a:.4g} / {b:.4g} / {c:.4g}" for a, b, c in
                           zip(table["p5"], table["p50"], table["p95"], strict=True)],
        "95 % CI of the mean": [f"[{lo:.4g}, {hi:.4g}] ({how})" for lo, hi, how in
                                zip(table["ci_low"], table["ci_high"], table["ci_method"],
                                    strict=True)],
    }).set_index(["strategy", "quantity"])
    out = [ReportSection("Uncertainty of the differences", table=shown, paragraphs=(
        "Per strategy: mean ± standard deviation (ddof = 1), percentiles 5 / 50 / 95 % and "
        "the 95 % confidence interval of the mean (t: Student's t; bootstrap: BCa, "
        "scipy.stats.bootstrap, for up to 5,000 values whose normality D'Agostino–Pearson "
        "rejects at 1 %).",))]
    if len(analysis.sensitivity):
        sens = analysis.sensitivity.dropna(axis=1, how="all").set_index(
            ["strategy", "quantity", "input"]).round(3)
        out.append(ReportSection("Sensitivity to the inputs", table=sens, paragraphs=(
            "src: standardised regression coefficient (Σ src² ≈ R² of a linear fit); S1, "
            "ST: first-order and total Sobol indices (Saltelli 2010, Jansen 1999).",)))
    out += [ReportSection(FIGURES[name][0], figure=name, caption=FIGURES[name][1])
            for name in figure_names if name in FIGURES]
    return out
