"""Study reports: the compared quantities, statistics, tables, CSV files and sections.

Everything here works on plain pandas DataFrames (a study's results, one row per
scenario × strategy, and its tidy summary, one row per strategy × quantity with
the columns :data:`SUMMARY_COLUMNS`), so that it can be used on results read
back from ``results.csv``.

Compared quantities (:func:`metrics_for`, by study kind): ``climb`` compares
``climb_time_s, climb_distance_km, climb_fuel_kg``; ``cruise`` compares
``cruise_time_s, cruise_distance_km, cruise_fuel_kg`` and
``cruise_fuel_kg_per_km`` (cruise fuel / cruise distance: at the fixed cruise
Mach its relative difference is the relative fuel-flow difference);
``climb_cruise`` compares the totals ``time_s, distance_km, fuel_kg`` and, with
``min_cost`` among the strategies, ``cost_kg`` = fuel + CI · time. Per scenario,
Δx = x(strategy) − x(reference) and Δx% = 100 Δx / x(reference), computed only
when both runs have status ``"ok"`` (:func:`compare`). The summary gives per
strategy and quantity the count, mean, sample standard deviation (ddof = 1),
min, max and the 2.5 / 97.5 % percentiles (linear, as ``Series.quantile``).

The sections of a study report (:func:`study_sections`) are rendered to Markdown
and HTML by :mod:`perfbox.studies.render`. Every file is written atomically: a
temporary file in the target directory, flushed to disk, then ``os.replace`` over
the target, so that an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from perfbox.files import atomic_write_text
from perfbox.studies.render import ReportSection
from perfbox.units import MINUTE

if TYPE_CHECKING:
    from perfbox.studies.sampling import Study

SUMMARY_COLUMNS = ("strategy", "quantity", "column", "n", "mean", "std", "min", "p2_5",
                   "p97_5", "max")
"""Columns of a tidy study summary (``std`` with ddof = 1; percentiles linear)."""
EMISSION_COLUMNS = ("co2_kg", "nox_kg", "co_kg", "hc_kg")
"""Flight emission totals [kg] that :func:`compare` also differences against the reference
(``delta_co2_kg``, ``delta_co2_pct`` …) when the flown results hold them."""



# -------------------------------------------------------------------------- statistics

@dataclass(frozen=True)
class Metric:
    """One compared quantity: its results column and the Δ columns derived from it."""

    key: str
    label: str
    unit: str
    column: str
    delta_col: str
    pct_col: str


def metrics_for(kind: str, strategies: Sequence[str]) -> tuple[Metric, ...]:
    """Return the quantities a study of ``kind`` compares (see the module docstring)."""
    prefix = {"climb": "climb_", "cruise": "cruise_", "climb_cruise": ""}[str(kind)]
    metrics = [
        Metric("time", "Δt", "s", f"{prefix}time_s", "delta_time_s", "delta_time_pct"),
        Metric("distance", "Δd", "km", f"{prefix}distance_km", "delta_distance_km",
               "delta_distance_pct"),
        Metric("fuel", "Δfuel", "kg", f"{prefix}fuel_kg", "delta_fuel_kg", "delta_fuel_pct"),
    ]
    if kind == "cruise":
        metrics.append(Metric("fuel_rate", "Δ(fuel/d)", "kg/km", "cruise_fuel_kg_per_km",
                              "delta_fuel_rate_kg_per_km", "delta_fuel_rate_pct"))
    if kind == "climb_cruise" and "min_cost" in strategies:
        metrics.append(Metric("cost", "Δcost", "kg", "cost_kg", "delta_cost_kg",
                              "delta_cost_pct"))
    return tuple(metrics)


TRIP_METRICS = (
    Metric("trip_fuel", "Δtrip fuel", "kg", "trip_fuel_kg", "delta_trip_fuel_kg",
           "delta_trip_fuel_pct"),
    Metric("trip_time", "Δtrip time", "s", "trip_time_s", "delta_trip_time_s",
           "delta_trip_time_pct"),
    Metric("descent_fuel", "Δdescent fuel", "kg", "descent_fuel_kg", "delta_descent_fuel_kg",
           "delta_descent_fuel_pct"),
    Metric("descent_time", "Δdescent time", "s", "descent_time_s", "delta_descent_time_s",
           "delta_descent_time_pct"),
    Metric("tod_distance", "ΔTOD distance", "km", "tod_distance_km",
           "delta_tod_distance_km", "delta_tod_distance_pct"),
)
"""The trip quantities of a study that descends to a destination, which :func:`compare`
differences against the reference when the flown results hold them (the TOD
distance is the ground distance from the start to the top of descent)."""
TRIP_VALUES = {"trip_fuel_kg": "trip fuel [kg]", "trip_time_s": "trip time [s]",
               "descent_fuel_kg": "descent fuel [kg]", "descent_time_s": "descent time [s]",
               "descent_distance_km": "descent distance [km]",
               "tod_distance_km": "TOD distance [km]", "tod_alt_ft": "TOD altitude [ft]"}
"""The trip quantities a descending study's report shows per strategy (those of
:data:`TRIP_METRICS` also as differences), with their labels."""


def compare(flown: pd.DataFrame, *, metrics: Sequence[Metric], reference: str) -> pd.DataFrame:
    """Add the compared quantities and their differences to the reference strategy.

    Parameters
    ----------
    flown : pandas.DataFrame
        A row per scenario × strategy: ``scenario_id, strategy``, the ``fly_batch``
        outputs (and ``cost_index_kg_min`` [kg/min] when given).
    metrics : sequence of Metric
    reference : str
        The reference strategy.

    Returns
    -------
    pandas.DataFrame
        ``flown`` plus the derived columns ``cruise_fuel_kg_per_km`` [kg/km] or
        ``cost_kg`` [kg] when a metric needs them, and per metric its Δ and Δ%
        columns (NaN unless the run and its reference run have status ``"ok"``);
        likewise for each of :data:`EMISSION_COLUMNS` and of the trip quantities
        (:data:`TRIP_METRICS`) the results hold.
    """
    frame = flown
    columns = {m.column for m in metrics}
    added: dict[str, np.ndarray] = {}
    if "cruise_fuel_kg_per_km" in columns:
        distance = frame["cruise_distance_km"].to_numpy(float)
        added["cruise_fuel_kg_per_km"] = frame["cruise_fuel_kg"].to_numpy(float) / np.where(
            distance > 0, distance, np.nan)
    if "cost_kg" in columns and "cost_kg" not in frame:
        index = (frame["cost_index_kg_min"].to_numpy(float) if "cost_index_kg_min" in frame
                 else 0.0)
        added["cost_kg"] = (frame["fuel_kg"].to_numpy(float)
                            + index * frame["time_s"].to_numpy(float) / MINUTE)
    ok = (frame["status"] == "ok").to_numpy()
    ids = frame["scenario_id"].to_numpy()
    is_ref = ok & (frame["strategy"] == reference).to_numpy()
    ref_ids, first = np.unique(ids[is_ref], return_index=True)  # sorted, one per scenario
    slot = np.minimum(np.searchsorted(ref_ids, ids), max(len(ref_ids) - 1, 0))
    found = ok & (ref_ids[slot] == ids) if len(ref_ids) else np.zeros(len(ids), dtype=bool)
    ref_rows = np.flatnonzero(is_ref)[first]

    def differences(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ref = np.full(len(values), np.nan)
        if len(ref_ids):
            ref[found] = values[ref_rows][slot[found]]
        delta = values - ref
        return delta, 100.0 * delta / np.where(ref != 0.0, ref, np.nan)

    for metric in metrics:
        values = (added[metric.column] if metric.column in added
                  else frame[metric.column].to_numpy(float))
        added[metric.delta_col], added[metric.pct_col] = differences(values)
    for column in EMISSION_COLUMNS:
        if column in frame:
            species = column.removesuffix("_kg")
            added[f"delta_{species}_kg"], added[f"delta_{species}_pct"] = differences(
                frame[column].to_numpy(float))
    for metric in TRIP_METRICS:
        if metric.column in frame:
            added[metric.delta_col], added[metric.pct_col] = differences(
                frame[metric.column].to_numpy(float))
    kept = frame.drop(columns=[c for c in added if c in frame.columns])
    return pd.concat([kept, pd.DataFrame(added, index=frame.index)], axis=1)


def _statistics(values: np.ndarray) -> dict[str, Any]:
    n = values.size
    if n == 0:
        return {"n": 0, **dict.fromkeys(SUMMARY_COLUMNS[4:], np.nan)}
    low, high = np.percentile(values, [2.5, 97.5])
    return {"n": n, "mean": float(np.mean(values)),
            "std": float(np.std(values, ddof=1)) if n > 1 else np.nan,
            "min": float(np.min(values)), "p2_5": float(low), "p97_5": float(high),
            "max": float(np.max(values))}


def summarize(results: pd.DataFrame, *, metrics: Sequence[Metric],
              strategies: Sequence[str]) -> pd.DataFrame:
    """Return the tidy summary of :func:`compare`'s output: a row per strategy
    (of ``strategies``) × quantity (``Δt [s], Δt [%], Δd [km], ...``) with the
    columns :data:`SUMMARY_COLUMNS`."""
    rows = []
    for strategy in strategies:
        part = results[results["strategy"] == strategy]
        for metric in metrics:
            for column, quantity in ((metric.delta_col, f"{metric.label} [{metric.unit}]"),
                                     (metric.pct_col, f"{metric.label} [%]")):
                values = part[column].dropna().to_numpy(dtype=float)
                rows.append({"strategy": strategy, "quantity": quantity, "column": column,
                             **_statistics(values)})
    summary = pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))
    summary["n"] = summary["n"].astype(int)
    return summary


# ------------------------------------------------------------------------ atomic writes

def write_csv(frame: pd.DataFrame, path: str | Path, *, index: bool = False) -> Path:
    """Write a DataFrame as CSV atomically (floats round-trip exactly)."""
    return atomic_write_text(path, frame.to_csv(index=index, lineterminator="\n"))


# pandas 3 parses floats exactly by default and deprecates the option.
_ROUND_TRIP = {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}


def read_csv(path: str | Path, *, text_columns: Sequence[str] = ()) -> pd.DataFrame:
    """Read a CSV written by :func:`write_csv` with exact float round trip;
    ``text_columns`` are read as strings, empty fields as ``""``."""
    frame = pd.read_csv(path, dtype={name: str for name in text_columns}, **_ROUND_TRIP)
    for name in text_columns:
        if name in frame:
            frame[name] = frame[name].fillna("")
    return frame


# ------------------------------------------------------------------------------ tables

ROUND_OFF = 1e-9
"""Differences smaller than this in magnitude are round-off and print as 0."""


def format_number(value: float, *, digits: int = 4) -> str:
    """Format a number with ``digits`` significant digits ("" for NaN)."""
    if value is None or not np.isfinite(value):
        return ""
    if abs(value) < ROUND_OFF:
        return "0"
    return f"{value:.{digits}g}"


def format_mean_std(mean: float, std: float) -> str:
    """Format "mean ± std": rounded to the std's second significant digit, but to no
    more than four significant digits of the mean."""
    if not np.isfinite(mean):
        return ""
    if abs(mean) < ROUND_OFF and not (np.isfinite(std) and std >= ROUND_OFF):
        return "0"  # a difference at round-off level (e.g. time in a cruise at fixed Mach)
    if not np.isfinite(std) or std == 0.0:
        return f"{mean:.4g}"
    decimals = max(0, 1 - int(np.floor(np.log10(abs(std)))))
    if mean != 0.0:
        decimals = min(decimals, max(0, 3 - int(np.floor(np.log10(abs(mean))))))
    if decimals > 6:  # round-off level differences: keep them readable
        return f"{mean:.2g} ± {std:.2g}"
    return f"{mean:.{decimals}f} ± {std:.{decimals}f}"


def mean_std_table(summary: pd.DataFrame, strategies: Sequence[str]) -> pd.DataFrame:
    """Return the paper-style table: a row per quantity, a column per strategy
    (headed with its scenario count), cells "mean ± std"."""
    quantities = list(dict.fromkeys(summary["quantity"]))
    table = pd.DataFrame(index=pd.Index(quantities, name="quantity"))
    for strategy in strategies:
        part = summary[summary["strategy"] == strategy].set_index("quantity")
        n = int(part["n"].min()) if len(part) else 0
        cells = [format_mean_std(part.at[q, "mean"], part.at[q, "std"]) if q in part.index
                 else "" for q in quantities]
        table[f"{strategy} (n={n})"] = cells
    return table


def baseline_table(results: pd.DataFrame, metrics: Sequence[Metric],
                   reference: str) -> pd.DataFrame:
    """Return the reference strategy's own values of the compared quantities: a row per
    quantity (with its unit), "mean ± std", min and max over its runs with status ok."""
    part = results[(results["strategy"] == reference) & (results["status"] == "ok")]
    return baseline_from_values({m.column: part[m.column].to_numpy(dtype=float)
                                 for m in metrics if m.column in part})


def baseline_from_values(values: Mapping[str, np.ndarray]) -> pd.DataFrame:
    """:func:`baseline_table` from the reference's values of each quantity (NaN: not ok)."""
    rows = {}
    for column, given in values.items():
        x = given[np.isfinite(given)]
        std = float(np.std(x, ddof=1)) if x.size > 1 else float("nan")
        rows[f"{column}"] = {
            "mean ± std": format_mean_std(float(np.mean(x)) if x.size else float("nan"), std),
            "min": format_number(float(x.min())) if x.size else "",
            "max": format_number(float(x.max())) if x.size else "", "n": str(x.size)}
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("quantity")


def trip_table(values: Mapping[tuple[str, str], np.ndarray], strategies: Sequence[str],
               reference: str) -> pd.DataFrame:
    """Return the trip figures of a descending study: a row per trip quantity
    (:data:`TRIP_VALUES` held by ``values``), "mean ± std" of each strategy's own
    values over its runs with status ok, then per compared strategy the mean ± std of
    its difference to the reference and of the relative difference (the quantities of
    :data:`TRIP_METRICS`; blank for the others).

    ``values`` maps ``(strategy, column)`` to the values in scenario order (NaN: not
    ok or not compared): a trip column for every strategy and its Δ, Δ% columns
    (``delta_trip_fuel_kg``, ``delta_trip_fuel_pct``) for the compared ones.
    """
    deltas = {m.column: m for m in TRIP_METRICS}
    columns = [c for c in TRIP_VALUES if (reference, c) in values]
    table = pd.DataFrame(index=pd.Index([TRIP_VALUES[c] for c in columns], name="quantity"))

    def cell(key: tuple[str, str]) -> tuple[str, int]:
        if key not in values:
            return "", 0
        x = values[key][np.isfinite(values[key])]
        return format_mean_std(float(np.mean(x)) if x.size else float("nan"),
                               float(np.std(x, ddof=1)) if x.size > 1 else float("nan")), x.size

    for strategy in strategies:
        cells = [cell((strategy, c)) for c in columns]
        table[f"{strategy} (n={min((n for _, n in cells), default=0)})"] = [
            text for text, _ in cells]
    for strategy in (s for s in strategies if s != reference):
        for suffix, name in (("", "delta_col"), (" [%]", "pct_col")):
            table[f"Δ {strategy}{suffix}"] = [
                cell((strategy, getattr(deltas[c], name)))[0] if c in deltas else ""
                for c in columns]
    return table


def twist_limit_table(held: Mapping[str, np.ndarray], strategies: Sequence[str]
                      ) -> pd.DataFrame:
    """Return the time on a twist actuator limit per strategy: mean ± std, largest and the
    share of the runs that reach a limit at all (over the runs with status ok)."""
    rows = {}
    for strategy in strategies:
        x = held.get(strategy, np.full(0, np.nan))
        x = x[np.isfinite(x)]
        rows[strategy] = {
            "time on a limit [s]": format_mean_std(
                float(np.mean(x)) if x.size else float("nan"),
                float(np.std(x, ddof=1)) if x.size > 1 else float("nan")),
            "largest [s]": format_number(float(x.max())) if x.size else "",
            "runs on a limit [%]": format_number(100.0 * float(np.mean(x > 0.0)))
            if x.size else "",
            "n": str(x.size)}
    return pd.DataFrame(rows).T.rename_axis("strategy")


DELAY_QUANTITIES = (("delay_time_s", "time [s]"), ("delay_fuel_kg", "fuel [kg]"),
                    ("delay_distance_km", "distance [km]"),
                    ("delay_overshoot_10k_nm", "overshoot, 250 kt at 10,000 ft [NM]"),
                    ("delay_overshoot_approach_nm", "overshoot, approach speed [NM]"))
"""The pilot-delay columns of the report's table, with their titles."""


def delay_table(delay: Mapping[tuple[str, str], np.ndarray], strategies: Sequence[str]
                ) -> pd.DataFrame:
    """Return the changes a pilot response delay makes to each strategy's arrival: mean
    ± std of :data:`DELAY_QUANTITIES` over the runs whose delayed arrival is ok, their
    number, and the share of the runs ok whose delayed arrival is not (a constraint
    missed or an arrival that cannot be flown delayed)."""
    rows = {}
    for strategy in strategies:
        row = {}
        for column, title in DELAY_QUANTITIES:
            x = delay.get((strategy, column), np.full(0, np.nan))
            x = x[np.isfinite(x)]
            row[title] = format_mean_std(
                float(np.mean(x)) if x.size else float("nan"),
                float(np.std(x, ddof=1)) if x.size > 1 else float("nan"))
        flag = delay.get((strategy, "delay_ok"), np.full(0, np.nan))
        flag = flag[np.isfinite(flag)]
        row["n"] = str(int(flag.sum()))
        row["not flown delayed [%]"] = (format_number(100.0 * float(np.mean(flag == 0.0)))
                                        if flag.size else "")
        rows[strategy] = row
    return pd.DataFrame(rows).T.rename_axis("strategy")


def spread_table(summary: pd.DataFrame, strategy: str) -> pd.DataFrame:
    """Return one strategy's statistics per quantity, formatted: mean, std, min,
    2.5 % and 97.5 % percentiles, max and the number of compared scenarios."""
    part = summary[summary["strategy"] == strategy].set_index("quantity")
    table = pd.DataFrame(index=pd.Index(part.index, name="quantity"))
    for column, title in (("mean", "mean"), ("std", "std"), ("min", "min"),
                          ("p2_5", "2.5 %"), ("p97_5", "97.5 %"), ("max", "max")):
        table[title] = [format_number(v) for v in part[column]]
    table["n"] = [str(int(v)) for v in part["n"]]
    return table


FIGURE_TITLES = {
    "example_flight": "Example flight",
    "delta_pct_bars": "Relative differences per scenario",
    "trajectories": "Every scenario's flight and twist schedule",
    "delta_distributions": "Distributions of the differences",
    "delta_boxes": "Box plots of the differences",
    "delta_inputs": "Differences against the scenario inputs",
    "cruise_fuel_map": "Cruise fuel difference by altitude and Mach",
    "delta_fuel_time": "Fuel and time differences per scenario",
}
"""Section title of each study figure."""


def study_sections(study: Study, *, summary: pd.DataFrame, failures: pd.DataFrame,
                   metrics: Sequence[Metric], n_scenarios: int, figures: Sequence[str],
                   notes: Sequence[str] = (), version: str = "",
                   baseline: pd.DataFrame | None = None,
                   trip: pd.DataFrame | None = None,
                   twist_limit: pd.DataFrame | None = None,
                   delay: pd.DataFrame | None = None) -> list[ReportSection]:
    """Return the sections of a study report (for :func:`render_markdown` and
    :func:`render_html`); ``trip`` (:func:`trip_table`) adds the trip section of a
    study that descends to a destination, ``twist_limit`` (:func:`twist_limit_table`)
    the twist actuation section of a study with a twist actuator limit, ``delay``
    (:func:`delay_table`) the pilot response delay section of one with a delay."""
    summary = summary[summary["column"].isin(
        [c for m in metrics for c in (m.delta_col, m.pct_col)])]
    ref = study.reference
    compared = [s for s in study.strategies if s != ref]
    run = study.run
    items = (
        ("aircraft", study.aircraft),
        ("kind", f"{study.kind} (compares {', '.join(m.column for m in metrics)})"),
        ("scenarios", f"{n_scenarios} of {study.total_scenarios}"),
        ("strategies", ", ".join(study.strategies)), ("reference", ref),
        ("seed", str(study.seed)),
        ("integration", f"{run.integrator}, climb step {run.climb_step_ft:g} ft, acceleration "
                        f"step {run.accel_step_s:g} s, cruise step {run.cruise_step_nmi:g} NM"),
        ("runs not ok", str(len(failures))), ("content hash", study.content_hash),
        ("perfbox", version))
    sections = [ReportSection("Study", items=items, paragraphs=tuple(
        p for p in (study.description,) if p))]
    sections.append(ReportSection("Results", table=mean_std_table(summary, compared), paragraphs=(
        f"Differences to the reference strategy {ref}, mean ± standard deviation (ddof = 1) "
        f"over the compared scenarios: Δx = x(strategy) − x({ref}), Δx [%] = 100 Δx / "
        f"x({ref}). A scenario is compared when both runs have status ok.",)))
    if baseline is not None and len(baseline):
        sections.append(ReportSection(f"Reference values: {ref}", table=baseline, paragraphs=(
            f"The quantities compared, as flown with the reference strategy {ref} (runs with "
            "status ok): the base of the relative differences.",)))
    if trip is not None and len(trip):
        sections.append(ReportSection("Trip: gate to gate", table=trip, paragraphs=(
            "Every flight descends to the destination: the trip is the climb, cruise and "
            "descent to the threshold, the descent begins at the top of descent (TOD, its "
            "ground distance from the start). Each strategy's own values, mean ± standard "
            "deviation over its runs with status ok; then, per compared strategy, the "
            f"difference to {ref} (Δx = x(strategy) − x({ref}), Δx [%] = 100 Δx / x({ref})) "
            "over the scenarios whose both runs are ok.",)))
    if twist_limit is not None and len(twist_limit):
        sections.append(ReportSection("Twist actuation", table=twist_limit, paragraphs=(
            "The scenarios give the winglet's twist actuator a rate or travel limit: each "
            "strategy's twist schedule is flown as the actuator can follow it. The time on a "
            "limit is that of the flight's steps whose twist is held off the strategy's "
            "choice at both ends (runs with status ok).",)))
    if delay is not None and len(delay):
        sections.append(ReportSection("Pilot response delay", table=delay, paragraphs=(
            "The scenarios give the pilot a response delay on arrival: every deceleration "
            "and every flap or gear change of the arrival is made that long after the plan "
            "has it. Each figure is the delayed arrival's change against the same arrival "
            "flown without the delay, to the threshold: the time, fuel and ground distance "
            "to it, and how far past the undelayed flight's point each deceleration reaches "
            "its speed (the overshoots add up along the arrival). Mean ± standard "
            "deviation over the runs whose delayed arrival is ok (n).",)))
    sections += [ReportSection(f"Spread: {s}", table=spread_table(summary, s)) for s in compared]
    sections.append(ReportSection(
        "Runs not ok", table=failures.set_index("scenario_id") if len(failures) else None,
        paragraphs=() if len(failures) else ("Every run has status ok.",)))
    sections += [ReportSection("Note", paragraphs=(note,)) for note in notes]
    captions = {
        "example_flight": "Altitude and winglet twist schedule against ground distance, one "
                          "line per strategy.",
        "delta_pct_bars": f"Relative difference to {ref} for every scenario, each "
                          "strategy on its own scale (dashed: the mean).",
        "trajectories": "Flight path (altitude against distance) and twist schedule (twist "
                        "against altitude) of every plotted scenario, a column per strategy.",
        "delta_distributions": "Histograms of the relative differences with the normal pdf "
                               "of the same mean and standard deviation.",
        "delta_boxes": "Quartiles (box), every scenario (dots) and the mean with its 95 % "
                       "confidence interval, each strategy on its own scale.",
        "delta_inputs": "Relative difference against each scenario input that varies, with "
                        "the least-squares line and the correlation r.",
        "cruise_fuel_map": f"Relative cruise fuel per distance against {ref}.",
        "delta_fuel_time": f"Fuel [kg] and time [s] differences to {ref} per scenario.",
    }
    sections += [ReportSection(FIGURE_TITLES.get(name, name), figure=name,
                               caption=captions.get(name, name)) for name in figures]
    return sections
