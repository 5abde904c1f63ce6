"""Emissions along flown flights: per-node columns of the histories, per-flight totals.

At every swept node the emission indices of :mod:`perfbox.aircraft.emissions`
are evaluated at the node's altitude, Mach, ΔISA and fuel flow per engine
(BFFM2 for NOx, CO and HC); the emitted masses are the integrals of EI over
the fuel burned, by the trapezoidal rule between a segment's nodes (CO₂, H₂O
and SO₂ are EI × fuel exactly). The totals therefore follow the flight's own
fuel quadrature and cover every segment the flight flies.

:class:`EmissionsHistory` is the flight history that does this while the
segments are swept: it keeps the running totals of every scenario (whether
or not the histories are kept) and adds the columns :data:`HISTORY_COLUMNS`
to each history frame; :data:`SUMMARY_COLUMNS` are the summary's totals.
A flight flown on a database, or by an aircraft without databank points, has
NaN NOx, CO and HC.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox.aircraft.emissions import (
    RELATIVE_HUMIDITY,
    SPECIES,
    EmissionsData,
    flown_indices,
    fuel_indices,
)
from perfbox.flight.sequence import COLUMNS, History
from perfbox.flight.sweep import SweptSegment
from perfbox.units import FT

FloatArray = npt.NDArray[np.float64]

BFFM2_SPECIES = ("nox", "co", "hc")
HISTORY_COLUMNS = (*(f"ei_{s}_g_per_kg" for s in BFFM2_SPECIES), *(f"{s}_kg" for s in SPECIES))
"""Columns added to a flight history: BFFM2 indices [g/kg] and the emitted masses so far [kg]."""
SUMMARY_COLUMNS = tuple(f"{s}_kg" for s in SPECIES)
"""Summary columns: each species' emitted mass over the flight [kg]."""


@dataclass(frozen=True)
class _Segment:
    """What a swept segment's emissions are made of: its nodes (flat, with their rows,
    columns and scenarios), the fuel burned to each within it [kg], the fuel flow per
    engine [kg/s], altitude [ft] and Mach."""

    ids: npt.NDArray[np.intp]
    rows: npt.NDArray[np.intp]
    cols: npt.NDArray[np.intp]
    shape: tuple[int, int]
    burned: FloatArray
    inner: npt.NDArray[np.bool_]
    fuel_flow: FloatArray
    altitude_ft: FloatArray
    mach: FloatArray


class EmissionsHistory(History):
    """A flight history that also integrates the emissions of every scenario.

    Parameters
    ----------
    enabled : bool
        Keep the history frames (the totals are kept either way).
    n : int
        Number of scenarios.
    data : EmissionsData or None
        The engine's databank points (None: NaN NOx, CO, HC).
    engine_count : int
        Engines on the aircraft (the node fuel flows are totals).
    isa_dev_K : ndarray
        Each scenario's ΔISA [K].
    relative_humidity : float
        Ambient relative humidity for the NOx humidity term [-].
    """

    def __init__(self, enabled: bool, n: int, *, data: EmissionsData | None, engine_count: int,
                 isa_dev_K: FloatArray, relative_humidity: float = RELATIVE_HUMIDITY) -> None:
        super().__init__(enabled, n)
        self.data = data
        self.engine_count = max(int(engine_count), 1)
        self.isa_dev_K = np.asarray(isa_dev_K, dtype=float)
        self.relative_humidity = relative_humidity
        self.totals = np.zeros((len(BFFM2_SPECIES), n))  # (species, scenarios) [kg]
        self.node_chunks: list[FloatArray] = []
        self.node_final: dict[int, FloatArray] = {}
        self._pending: list[_Segment] = []

    def record(self, sw: SweptSegment, fuel0: FloatArray) -> None:
        r, k = sw.rows, sw.cols
        if r.size:
            # kept for one evaluation of the indices over every segment (see _evaluate)
            c = sw.nodes.condition
            self._pending.append(_Segment(
                ids=sw.idx[r], rows=r, cols=k, shape=sw.s.shape,
                burned=sw.y.mass[r, 0] - sw.y.mass[r, k], inner=k < sw.last[r],
                fuel_flow=sw.trimmed.fuel_flow / self.engine_count,
                altitude_ft=c.altitude / FT, mach=c.mach))
        super().record(sw, fuel0)

    def _evaluate(self) -> None:
        """The indices at every recorded node in one evaluation, then the emitted masses
        of every recorded segment in one integration (:meth:`_integrate`)."""
        pending, self._pending = self._pending, []
        if not pending:
            return
        ids = np.concatenate([p.ids for p in pending])
        ei_all = flown_indices(
            self.data, np.concatenate([p.fuel_flow for p in pending]),
            np.concatenate([p.altitude_ft for p in pending]),
            np.concatenate([p.mach for p in pending]), self.isa_dev_K[ids],
            self.relative_humidity)
        self._integrate(pending, ids, np.stack([ei_all[s] for s in BFFM2_SPECIES]))

    def _integrate(self, pending: list[_Segment], ids: npt.NDArray[np.intp],
                   e: FloatArray) -> None:
        """The segments' emitted masses by the trapezoidal rule over the fuel burned, in
        the order flown: ``e`` (species, nodes) holds the indices at the segments' nodes
        one after the other (``ids`` their scenarios). Each row of a segment is summed on
        its own, node by node; the totals run on from segment to segment."""
        offsets = np.cumsum([0, *(p.ids.size for p in pending)])
        # the segments' rows one after the other (numbered apart), each row's nodes in turn
        first_row = np.cumsum([0, *(p.shape[0] for p in pending)])
        rows = np.concatenate([p.rows + first_row[j] for j, p in enumerate(pending)])
        same = np.zeros(rows.size, dtype=bool)
        same[1:] = rows[1:] == rows[:-1]  # (a row's first node starts at 0)
        dm = np.diff(np.concatenate([p.burned for p in pending]))
        inc = np.zeros(e.shape)
        inc[:, 1:] = 0.5 * (e[:, 1:] + e[:, :-1]) * dm
        inc[:, ~same] = 0.0
        last = np.append(np.flatnonzero(~same)[1:] - 1, rows.size - 1)  # each row's end
        ends = np.searchsorted(offsets, last, side="right") - 1  # (their segments)
        cum = np.empty(e.shape)
        totals = self.totals
        for j, p in enumerate(pending):  # segment after segment, the totals running on
            at = slice(offsets[j], offsets[j + 1])
            grid = np.zeros((len(BFFM2_SPECIES), *p.shape))  # (species, rows, nodes)
            grid[:, p.rows, p.cols] = inc[:, at]
            cum[:, at] = totals[:, ids[at]] + np.cumsum(grid, axis=2)[:, p.rows, p.cols]
            final = last[ends == j]
            totals[:, ids[final]] = cum[:, final]
        if self.enabled:
            values = np.concatenate((1e3 * e, cum)).T
            inner = np.concatenate([p.inner for p in pending])
            self.node_chunks.append(values[inner])
            for j in np.flatnonzero(~inner):
                self.node_final[int(ids[j])] = values[j]

    def extra_columns(self) -> tuple[str, ...]:
        return HISTORY_COLUMNS if self.enabled else ()

    def extra_rows(self, rows: FloatArray) -> FloatArray | None:
        """The BFFM2 indices and emitted masses of the history ``rows`` (same order)."""
        if not self.enabled:
            return None
        self._evaluate()
        chunks = list(self.node_chunks)
        chunks.extend(v[None, :] for _, v in sorted(self.node_final.items()))
        width = 2 * len(BFFM2_SPECIES)
        nodes = np.concatenate(chunks) if chunks else np.zeros((0, width))
        fuel = rows[:, COLUMNS.index("fuel_kg")]
        fixed = fuel_indices(self.data)
        by_fuel = [fixed[s] * fuel for s in ("co2", "h2o", "so2")]
        n = len(BFFM2_SPECIES)
        return np.column_stack([nodes[:, :n], *by_fuel, nodes[:, n:]])

    def summary(self, fuel_kg: FloatArray) -> dict[str, FloatArray]:
        """Each species' total [kg] per scenario, given the fuel burned [kg]."""
        self._evaluate()
        ei = fuel_indices(self.data)
        out: dict[str, Any] = {f"{s}_kg": ei[s] * np.asarray(fuel_kg, dtype=float)
                               for s in ("co2", "h2o", "so2")}
        for j, s in enumerate(BFFM2_SPECIES):
            out[f"{s}_kg"] = self.totals[j].copy() if self.data is not None else np.full(
                self.n, np.nan)
        return out
