"""A study's results column by column, in scenario order, filled chunk by chunk.

The final statistics of a study (summary, intervals, convergence, sensitivity)
need, per strategy, its differences to the reference in scenario order, the
reference's own values and the scenario inputs, never the whole table of runs.
:class:`Collector` takes each flown chunk as it completes (in any order), adds
the differences (:func:`perfbox.studies.report.compare`, a chunk holds every
strategy of its scenarios) and writes them into preallocated arrays at the
chunk's scenario positions, so the memory held is 8 bytes per scenario and
column kept (a climb study of 3 strategies keeps 15 columns and the inputs that
vary: about 0.2 GB per million scenarios), whatever the chunking and the
completion order. A study that descends to a destination also keeps the trip
quantities (:data:`perfbox.studies.report.TRIP_VALUES`) of every strategy and
the differences of those compared (:data:`perfbox.studies.report.TRIP_METRICS`).
An input column is stored as one number until a second value appears in it.
Each column of 1 MiB or more is an anonymous memory map of its own
(:func:`column_array`), so that the run frees its pages at once when it drops
the columns, before it writes the final files and draws the figures.

:meth:`ResultColumns.frame` rebuilds the runs of a subset of the scenarios as a
DataFrame for the figures (:data:`FIGURE_SCENARIOS`, evenly spaced, in a large
study).
"""

from __future__ import annotations

import mmap
import sys
from collections.abc import MutableMapping, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
import numpy.typing as npt
import pandas as pd

from perfbox.studies.outputs import (
    DELAY_OUTPUTS,
    DESCENT_OUTPUTS,
    EMISSION_OUTPUTS,
    FLIGHT_OUTPUTS,
    TEXT_COLUMNS,
    TWIST_OUTPUTS,
)
from perfbox.studies.report import (
    SUMMARY_COLUMNS,
    TRIP_METRICS,
    TRIP_VALUES,
    Metric,
    _statistics,
    compare,
)

FloatArray = npt.NDArray[np.float64]
FAILURE_COLUMNS = ("scenario_id", "strategy", "status", "error")
FIGURE_SCENARIOS = 20_000
"""Scenarios the study figures draw at most (an evenly spaced subset beyond)."""
_NOT_INPUTS = {"run_id", "scenario_id", "strategy", "status", "error"}
MAPPED_BYTES = 1 << 20
"""Columns of at least this size [bytes] are each held in an anonymous memory map."""
_Key = TypeVar("_Key")


def column_array(n: int, fill: float | bool, dtype: npt.DTypeLike = np.float64) -> npt.NDArray:
    """``n`` values ``fill`` of ``dtype``, in an anonymous memory map of their own when
    they take at least :data:`MAPPED_BYTES`: freeing the array returns its pages to the
    system at once, whereas the heap may keep them (an allocator that has raised its
    mapping threshold serves such sizes from the heap, and a heap gives back only the
    pages at its top). The values are those of ``numpy.full``."""
    kind = np.dtype(dtype)
    size = n * kind.itemsize
    if size < MAPPED_BYTES:
        return np.full(n, fill, dtype=kind)
    if sys.platform == "win32":
        buffer = mmap.mmap(-1, size)
    else:
        buffer = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    array = np.frombuffer(buffer, dtype=kind, count=n)
    array[:] = fill
    return array


def _column(store: MutableMapping[_Key, FloatArray], key: _Key, n: int) -> FloatArray:
    """``store[key]``, a column of NaN made on first use."""
    array = store.get(key)
    if array is None:
        array = store[key] = column_array(n, np.nan)
    return array


class _Input:
    """One input column: a single number until a second value is seen, then an array."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.constant: float | None = None
        self.array: FloatArray | None = None

    def put(self, positions: npt.NDArray[np.intp], values: FloatArray) -> None:
        if self.array is None:
            if self.constant is None and len(values):
                self.constant = float(values[0])
            if np.all(values == self.constant):  # (NaN never equals: an array)
                return
            self.array = column_array(self.n, np.nan if self.constant is None
                                      else self.constant)
        self.array[positions] = values

    def values(self, positions: npt.NDArray[np.intp] | None = None) -> FloatArray:
        if self.array is not None:
            return self.array if positions is None else self.array[positions]
        size = self.n if positions is None else len(positions)
        return np.full(size, np.nan if self.constant is None else self.constant)

    @property
    def varies(self) -> bool:
        return self.array is not None and bool(np.any(self.array != self.array[0]))


@dataclass
class ResultColumns:
    """The kept columns of a study's results (see the module docstring).

    Attributes
    ----------
    n : int
        Scenarios (positions 0 to n − 1 are the scenario ids).
    strategies : tuple of str
        Every strategy, the reference among them.
    reference : str
    ok : dict
        Strategy -> bool array: the run's status is ``"ok"``.
    values : dict
        ``(strategy, column)`` -> float array (NaN where not compared): the Δ and Δ%
        columns of the compared strategies and the metric columns of the reference.
    failures : pandas.DataFrame
        ``scenario_id, strategy, status, error`` of every run not ok, in run order.
    trip : dict
        ``(strategy, column)`` -> float array, when the study descends (else empty):
        each strategy's trip quantities (NaN where not ok) and, for the compared
        strategies, their Δ and Δ% columns (``delta_trip_fuel_kg`` …).
    twist_held : dict
        Strategy -> the time on a twist actuator limit [s] of each scenario (NaN where
        not ok), when the scenarios have a limit (else empty).
    delay : dict
        ``(strategy, column)`` -> float array, when the scenarios give a pilot response
        delay on arrival (else empty): the numeric delay columns (``delay_time_s`` …;
        NaN where the run or its delayed arrival is not ok), and ``(strategy,
        "delay_ok")`` 1.0 / 0.0 whether the delayed arrival is ok (NaN where the run
        is not ok).
    """

    n: int
    strategies: tuple[str, ...]
    reference: str
    ok: dict[str, npt.NDArray[np.bool_]]
    values: dict[tuple[str, str], FloatArray]
    inputs: dict[str, _Input] = field(repr=False)
    failures: pd.DataFrame = field(repr=False)
    columns: tuple[str, ...] = ()
    trip: dict[tuple[str, str], FloatArray] = field(default_factory=dict, repr=False)
    twist_held: dict[str, FloatArray] = field(default_factory=dict, repr=False)
    delay: dict[tuple[str, str], FloatArray] = field(default_factory=dict, repr=False)

    def column(self, strategy: str, name: str) -> FloatArray:
        """A kept results column of ``strategy`` in scenario order."""
        return self.values[(strategy, name)]

    def input(self, name: str) -> FloatArray:
        """An input column in scenario order (a full array even when constant)."""
        return self.inputs[name].values()

    def varying_inputs(self, names: Sequence[str]) -> tuple[str, ...]:
        """Those of ``names`` that take more than one value."""
        return tuple(n for n in names if n in self.inputs and self.inputs[n].varies)

    def all_ok(self) -> npt.NDArray[np.bool_]:
        """Scenarios whose every run is ok."""
        return np.logical_and.reduce([self.ok[s] for s in self.strategies])

    def figure_ids(self, first: int = 0) -> npt.NDArray[np.intp]:
        """The scenarios the figures draw: all, or :data:`FIGURE_SCENARIOS` evenly spaced,
        with the first ``first`` scenarios always among them."""
        if self.n <= FIGURE_SCENARIOS:
            return np.arange(self.n)
        spaced = np.linspace(0, self.n - 1, FIGURE_SCENARIOS).round().astype(np.intp)
        return np.union1d(np.arange(min(first, self.n)), spaced)

    def frame(self, ids: npt.NDArray[np.intp]) -> pd.DataFrame:
        """The runs of scenarios ``ids`` (a row per scenario × strategy, in run order):
        ``scenario_id, strategy, status`` (``ok`` or ``not ok``), the inputs and the kept
        columns (NaN where a strategy does not keep one)."""
        k = len(self.strategies)
        rows = np.repeat(ids, k)
        which = np.tile(np.arange(k), len(ids))
        data: dict[str, object] = {
            "scenario_id": rows,
            "strategy": np.asarray(self.strategies, dtype=object)[which].astype(str),
            "status": np.where(np.concatenate([self.ok[s][ids][:, None] for s in
                                               self.strategies], axis=1).ravel(),
                               "ok", "not ok")}
        for name, column in self.inputs.items():
            data[name] = np.repeat(column.values(ids), k)
        for name in self.columns:
            stacked = np.full((len(ids), k), np.nan)
            for j, strategy in enumerate(self.strategies):
                if (strategy, name) in self.values:
                    stacked[:, j] = self.values[(strategy, name)][ids]
            data[name] = stacked.ravel()
        return pd.DataFrame(data)


class Collector:
    """Fill :class:`ResultColumns` from flown chunks (``add``), in any order.

    ``inputs`` names the input columns to keep (default: every numeric one).
    """

    def __init__(self, n: int, strategies: Sequence[str], reference: str,
                 metrics: Sequence[Metric], inputs: Sequence[str] | None = None) -> None:
        self.n = n
        self.wanted = None if inputs is None else set(inputs)
        self.metrics = tuple(metrics)
        self.strategies = tuple(strategies)
        self.reference = reference
        self.ok = {s: column_array(n, False, bool) for s in strategies}
        self.values: dict[tuple[str, str], FloatArray] = {}
        for strategy in strategies:
            names = ([m.column for m in metrics] if strategy == reference else
                     [c for m in metrics for c in (m.delta_col, m.pct_col)])
            for name in names:
                self.values[(strategy, name)] = column_array(n, np.nan)
        self.inputs: dict[str, _Input] = {}
        self.trip: dict[tuple[str, str], FloatArray] = {}
        self.twist_held: dict[str, FloatArray] = {}
        self.delay: dict[tuple[str, str], FloatArray] = {}
        self._failures: dict[int, pd.DataFrame] = {}

    def add(self, first: int, flown: pd.DataFrame) -> pd.DataFrame:
        """Take a flown chunk (its ``run_id`` column, inputs and outputs); return it
        with the compared quantities and differences, indexed by ``run_id``."""
        frame = compare(flown.set_index("run_id"), metrics=self.metrics,
                        reference=self.reference)
        ids = frame["scenario_id"].to_numpy(np.intp)
        strategy = frame["strategy"].to_numpy(object)
        status = frame["status"].to_numpy(object)
        for name in self.strategies:
            rows = strategy == name
            at = ids[rows]
            ok = status[rows] == "ok"
            self.ok[name][at] = ok
            for (owner, column), array in self.values.items():
                if owner == name:
                    values = frame[column].to_numpy(float)[rows]
                    array[at] = np.where(ok, values, np.nan) if name == self.reference \
                        else values
        self._add_trip(frame, ids, strategy, status)
        if TWIST_OUTPUTS[0] in frame:
            held = frame[TWIST_OUTPUTS[0]].to_numpy(float)
            for name in self.strategies:
                rows = strategy == name
                array = _column(self.twist_held, name, self.n)
                array[ids[rows]] = np.where(status[rows] == "ok", held[rows], np.nan)
        if "delay_status" in frame:
            self._add_delay(frame, ids, strategy, status)
        rows = strategy == self.strategies[0]
        at = ids[rows]
        for name in frame.columns:
            if name in _NOT_INPUTS or name in self._derived() or (
                    self.wanted is not None and name not in self.wanted):
                continue
            values = frame[name].to_numpy()[rows]
            if values.dtype.kind not in "fiub":
                continue
            self.inputs.setdefault(name, _Input(self.n)).put(at, values.astype(float))
        bad = status != "ok"
        if bad.any():
            self._failures[first] = frame.loc[bad, list(FAILURE_COLUMNS)]
        return frame

    def _add_trip(self, frame: pd.DataFrame, ids: npt.NDArray[np.intp],
                  strategy: npt.NDArray[np.object_], status: npt.NDArray[np.object_]) -> None:
        """Keep the trip quantities of a chunk that descends (allocated at the first)."""
        deltas = [c for m in TRIP_METRICS if m.column in frame for c in (m.delta_col,
                                                                          m.pct_col)]
        own = [c for c in TRIP_VALUES if c in frame]
        for name in self.strategies:
            rows = strategy == name
            at = ids[rows]
            ok = status[rows] == "ok"
            for column in (own if name == self.reference else [*own, *deltas]):
                array = _column(self.trip, (name, column), self.n)
                values = frame[column].to_numpy(float)[rows]
                array[at] = np.where(ok, values, np.nan) if column in own else values

    def _add_delay(self, frame: pd.DataFrame, ids: npt.NDArray[np.intp],
                   strategy: npt.NDArray[np.object_], status: npt.NDArray[np.object_]
                   ) -> None:
        """Keep the delay columns of the runs, per strategy (see :class:`ResultColumns`)."""
        delay_ok = frame["delay_status"].to_numpy(object) == "ok"
        numeric = [c for c in DELAY_OUTPUTS if c in frame and c not in TEXT_COLUMNS]
        for name in self.strategies:
            rows = strategy == name
            at = ids[rows]
            ok = status[rows] == "ok"
            flag = _column(self.delay, (name, "delay_ok"), self.n)
            flag[at] = np.where(ok, delay_ok[rows].astype(float), np.nan)
            for column in numeric:
                array = _column(self.delay, (name, column), self.n)
                values = frame[column].to_numpy(float)[rows]
                array[at] = np.where(ok & delay_ok[rows], values, np.nan)

    def _derived(self) -> set[str]:
        """Output columns (not inputs): the flight outputs and the compared quantities."""
        names = (set(FLIGHT_OUTPUTS) | set(EMISSION_OUTPUTS) | set(DESCENT_OUTPUTS)
                 | set(TWIST_OUTPUTS) | set(DELAY_OUTPUTS)) | {
            "cruise_fuel_kg_per_km", "cost_kg"}
        for column in EMISSION_OUTPUTS:
            species = column.removesuffix("_kg")
            names |= {f"delta_{species}_kg", f"delta_{species}_pct"}
        for m in (*self.metrics, *TRIP_METRICS):
            names |= {m.column, m.delta_col, m.pct_col}
        return names

    def finish(self) -> ResultColumns:
        failures = (pd.concat([self._failures[k] for k in sorted(self._failures)])
                    .reset_index(drop=True) if self._failures
                    else pd.DataFrame({c: pd.Series(dtype=int if c == "scenario_id" else str)
                                       for c in FAILURE_COLUMNS}))
        names = tuple(dict.fromkeys(c for _, c in self.values))
        return ResultColumns(n=self.n, strategies=self.strategies, reference=self.reference,
                             ok=self.ok, values=self.values, inputs=self.inputs,
                             failures=failures, columns=names, trip=self.trip,
                             twist_held=self.twist_held, delay=self.delay)


def summarize_columns(columns: ResultColumns, metrics: Sequence[Metric],
                      strategies: Sequence[str]) -> pd.DataFrame:
    """The tidy summary (:func:`perfbox.studies.report.summarize`) from the kept columns;
    a study that descends adds the rows of the trip quantities
    (:data:`perfbox.studies.report.TRIP_METRICS`: ``Δtrip fuel [kg]`` …)."""
    rows = []
    trip = [m for m in TRIP_METRICS if any((s, m.delta_col) in columns.trip
                                           for s in strategies)]
    for strategy in strategies:
        for metric in metrics:
            for column, quantity in ((metric.delta_col, f"{metric.label} [{metric.unit}]"),
                                     (metric.pct_col, f"{metric.label} [%]")):
                values = columns.column(strategy, column)
                rows.append({"strategy": strategy, "quantity": quantity, "column": column,
                             **_statistics(values[np.isfinite(values)])})
        for metric in trip:
            for column, quantity in ((metric.delta_col, f"{metric.label} [{metric.unit}]"),
                                     (metric.pct_col, f"{metric.label} [%]")):
                values = columns.trip.get((strategy, column), np.full(0, np.nan))
                rows.append({"strategy": strategy, "quantity": quantity, "column": column,
                             **_statistics(values[np.isfinite(values)])})
    summary = pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))
    summary["n"] = summary["n"].astype(int)
    return summary
