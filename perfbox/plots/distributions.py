"""Figures of sampled quantities: distributions, trends, convergence and sensitivity.

Every function takes plain arrays and frames (no study types) and returns a
:class:`matplotlib.figure.Figure` on the Agg canvas (no pyplot state).

* :func:`distributions_figure`: a histogram with a box plot above it, one panel
  per quantity (row) and group (column), each on its own scale;
* :func:`convergence_figure`: a running mean and its confidence band against N;
* :func:`sensitivity_figure`: grouped horizontal bars of sensitivity indices.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib
import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.figure import Figure

from perfbox.plots.figures import new_figure, place_axes

_HORIZONTAL = ({"orientation": "horizontal"}
               if tuple(int(p) for p in matplotlib.__version__.split(".")[:2]) >= (3, 10)
               else {"vert": False})


def _figure(width: float, height: float) -> Figure:
    return new_figure(width, height)


def distributions_figure(samples: Mapping[str, Mapping[str, npt.ArrayLike]],
                         colors: Mapping[str, str] | None = None, *,
                         bins: int = 40) -> Figure:
    """Histograms with box plots: ``samples[quantity][group]`` is one panel.

    Parameters
    ----------
    samples : mapping
        Quantity label (a row, e.g. ``"Δt [%]"``) -> group (a column, e.g. a
        strategy) -> values. NaNs are dropped.
    colors : mapping, optional
        A colour per group.
    bins : int
        Histogram bins per panel.
    """
    rows = list(samples)
    groups = list(dict.fromkeys(g for q in rows for g in samples[q]))
    figure = _figure(3.6 * max(1, len(groups)), 2.6 * max(1, len(rows)))
    axes = figure.subplots(max(1, len(rows)), max(1, len(groups)), squeeze=False)
    for r, quantity in enumerate(rows):
        for c, group in enumerate(groups):
            ax = axes[r][c]
            x = np.asarray(samples[quantity].get(group, []), dtype=float)
            x = x[np.isfinite(x)]
            color = (colors or {}).get(group, "C0")
            if len(x) == 0:
                ax.text(0.5, 0.5, "no data", ha="center", transform=ax.transAxes)
                continue
            spread = np.ptp(x) > 1e-9 * max(1.0, float(np.abs(x).max()))
            ax.hist(x, bins=bins if spread else 1, color=color, alpha=0.7)
            box = ax.inset_axes((0.0, 1.02, 1.0, 0.18), sharex=ax)
            box.boxplot(x, **_HORIZONTAL, widths=0.7, showfliers=False,
                        patch_artist=True, boxprops={"facecolor": color, "alpha": 0.5},
                        medianprops={"color": "black"})
            box.axis("off")
            if r == 0:
                box.set_title(group)
            mean, p5, p95 = np.mean(x), *np.percentile(x, [5, 95])
            ax.axvline(mean, color="black", lw=1)
            ax.set_xlabel(quantity)
            ax.text(0.02, 0.97, f"mean {mean:.3g}\n5–95 %: {p5:.3g} … {p95:.3g}",
                    transform=ax.transAxes, va="top", fontsize=7,
                    bbox={"facecolor": "white", "alpha": 0.7, "lw": 0})
            if c == 0:
                ax.set_ylabel("scenarios")
    return place_axes(figure)


def convergence_figure(curves: Mapping[str, Mapping[str, npt.ArrayLike]], *, label: str,
                       colors: Mapping[str, str] | None = None) -> Figure:
    """Running means with their confidence bands against the number of scenarios.

    Parameters
    ----------
    curves : mapping
        Panel title -> ``{"n", "mean", "low", "high"}`` arrays
        (:func:`perfbox.studies.statistics.running_mean`), three panels a row.
    colors : mapping, optional
        A colour per panel title.
    label : str
        The quantity's axis label.
    """
    groups = list(curves)
    ncols = min(3, max(1, len(groups)))
    nrows = max(1, -(-len(groups) // ncols))
    figure = _figure(4.2 * ncols, 3.0 * nrows)
    axes = figure.subplots(nrows, ncols, squeeze=False).ravel()
    for ax in axes[len(groups):]:
        ax.set_visible(False)
    for ax, group in zip(axes, groups, strict=False):
        curve = curves[group]
        n = np.asarray(curve["n"], dtype=float)
        color = (colors or {}).get(group, "C0")
        ax.fill_between(n, curve["low"], curve["high"], color=color, alpha=0.25,
                        label="95 % interval")
        ax.plot(n, curve["mean"], color=color, label="running mean")
        if len(n):
            ax.axhline(np.asarray(curve["mean"])[-1], color="black", lw=0.8, ls="--")
            ax.set_xscale("log")
        ax.set_xlabel("scenarios N")
        ax.set_ylabel(label)
        ax.set_title(group)
        ax.legend(fontsize=8)
    return place_axes(figure)


def sensitivity_figure(table: pd.DataFrame, *, value_columns: Sequence[str],
                       panel: str, label: str = "index") -> Figure:
    """Horizontal bars of sensitivity indices, one panel per value of ``panel``.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``input``, ``panel`` and ``value_columns`` (e.g. ``src`` or
        ``S1, ST``).
    value_columns : sequence of str
        One bar per column and input.
    panel : str
        The column whose values are the panels (e.g. ``"panel"``).
    """
    panels = list(dict.fromkeys(table[panel]))
    ncols = min(3, max(1, len(panels)))
    nrows = max(1, -(-len(panels) // ncols))
    figure = _figure(4.0 * ncols, 2.6 * nrows)
    axes = figure.subplots(nrows, ncols, squeeze=False).ravel()
    width = 0.8 / max(1, len(value_columns))
    for ax, key in zip(axes, panels, strict=False):
        part = table[table[panel] == key]
        y = np.arange(len(part))
        for k, column in enumerate(value_columns):
            ax.barh(y + (k - (len(value_columns) - 1) / 2) * width, part[column], width,
                    label=column, color=f"C{k}")
        ax.set_yticks(y, part["input"])
        ax.axvline(0.0, color="black", lw=0.8)
        ax.set_title(str(key), fontsize=9)
        ax.set_xlabel(label)
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    if panels:
        axes[0].legend(fontsize=8)
    return place_axes(figure)
