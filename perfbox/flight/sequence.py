"""The standard profile as a sequence of segment sweeps, for a batch of scenarios.

Segments, in order (see :mod:`perfbox.flight.profile`): ``climb_cas1``,
``accel``, ``climb_cas2``, ``climb_mach``, ``accel_level`` (the top of climb
is its end), then ``cruise`` / ``step_climb`` pairs and the last ``cruise``.
Every running scenario flies every segment (one of zero extent has a single
node and changes nothing); each segment is one sweep of all of them
(:func:`perfbox.flight.sweep.sweep`).

At every node the flight-envelope guard (:class:`Guard`) holds: CAS ≤ Vmo,
Mach ≤ Mmo, altitude ≤ ceiling, mass ≥ the minimum and ≥ OEW, fuel burned ≤
capacity; a scenario that leaves it fails naming the segment, the node, the
quantity, the value and the limit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from perfbox import atmosphere as atm
from perfbox.flight.model import NodeModel
from perfbox.flight.segments import Accel, Climb, Level, NodeStates, Segment
from perfbox.flight.state import Scenarios
from perfbox.flight.sweep import Integrator, SweptSegment, sweep
from perfbox.units import DEG, FPM, FT, KT, NMI

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

COLUMNS = (
    "t_s", "distance_km", "altitude_ft", "cas_kt", "tas_kt", "mach", "gs_kt", "mass_kg",
    "fuel_kg", "alpha_deg", "dstab_deg", "gamma_deg", "thrust_N", "n1_pct", "fuel_flow_kgps",
    "roc_fpm", "twist_deg",
)
"""History columns (and ``segment``)."""
CONFIG_COLUMNS = ("flap_deg", "gear_down", "speedbrake_deg")
"""History columns of the configuration (a descending batch's histories carry them)."""
TWIST_LIMIT_COLUMNS = ("twist_limited",)
"""History column of a batch with a twist actuator limit: the node's twist is held off
the strategy's choice by it."""
PASSAGE_KEYS = ("t", "fuel", "h", "mass")
"""What is recorded at each waypoint."""


@dataclass(frozen=True)
class Steps:
    """Grid spacings and options of the sweeps (SI)."""

    climb: float = 1000 * FT
    accel: float = 2.0 * KT  # CAS spacing
    level: float = 25 * NMI
    integrator: Integrator = Integrator.TRAPEZOIDAL
    residual_roc: float = 300 * FPM
    altitude_nodes: tuple[float, ...] = ()  # of the node model's data [m]
    picard_passes: int | None = None  # most Picard passes of a sweep (None: converged)


@dataclass(frozen=True)
class Guard:
    """The flight envelope checked at every node (SI; None: no such limit)."""

    vmo: float
    mmo: float
    ceiling: float
    mass_min: float
    fuel_capacity: float | None

    def violation(self, cas: FloatArray, mach: FloatArray, h: FloatArray, mass: FloatArray,
                  fuel: FloatArray) -> tuple[npt.NDArray[np.bool_], list[tuple[str, Any, Any]]]:
        """Per node whether it leaves the envelope, and the checks (name, values, limit)."""
        checks = [("CAS", cas / KT, self.vmo / KT, "kt (Vmo)", cas > self.vmo * (1 + 1e-9)),
                  ("Mach", mach, self.mmo, "(Mmo)", mach > self.mmo * (1 + 1e-9)),
                  ("altitude", h / FT, self.ceiling / FT, "ft (ceiling)",
                   h > self.ceiling + 1e-6),
                  ("mass", mass, self.mass_min, "kg (minimum mass / OEW)",
                   mass < self.mass_min - 1e-9)]
        if self.fuel_capacity is not None:
            checks.append(("fuel burned", fuel, self.fuel_capacity, "kg (capacity)",
                           fuel > self.fuel_capacity + 1e-9))
        bad = np.zeros(np.shape(cas), dtype=bool)
        for *_, b in checks:
            bad |= b
        return bad, checks


@dataclass
class Flights:
    """The running state of a batch of flights (per scenario, SI) and what they recorded."""

    t: FloatArray
    x: FloatArray
    mass: FloatArray
    h: FloatArray
    cas: FloatArray
    status: npt.NDArray[np.object_]
    error: npt.NDArray[np.object_]
    mass0: FloatArray = field(init=False)
    toc: dict[str, FloatArray] = field(init=False)
    twist: FloatArray = field(init=False)
    twist_held_s: FloatArray = field(init=False)
    twist_pending_s: FloatArray = field(init=False)
    twist_pending_held: npt.NDArray[np.bool_] = field(init=False)
    twist_final_held: npt.NDArray[np.bool_] = field(init=False)
    passes: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.mass0 = self.mass.copy()
        self.toc = {k: np.full(self.t.size, np.nan) for k in ("t", "x", "fuel", "h")}
        self.twist = np.full(self.t.size, np.nan)  # at the last node flown [deg]
        self.twist_held_s = np.zeros(self.t.size)  # time on a twist actuator limit [s]
        self.twist_pending_s = np.zeros(self.t.size)  # the latest segment's last step [s]
        self.twist_pending_held = np.zeros(self.t.size, dtype=bool)  # ... starts held
        self.twist_final_held = np.zeros(self.t.size, dtype=bool)  # the last node flown

    @property
    def fuel(self) -> FloatArray:
        return self.mass0 - self.mass

    def running(self) -> IntArray:
        return np.flatnonzero(self.status == "running")

    def fail(self, idx: IntArray, status: str, message: Any) -> None:
        self.status[idx] = status
        self.error[idx] = message


class History:
    """History rows of every scenario: all nodes but each segment's last, then the final node."""

    def __init__(self, enabled: bool, n: int, configuration: bool = False) -> None:
        self.enabled = enabled
        self.configuration = configuration  # add CONFIG_COLUMNS
        self.twist_limit = False  # add TWIST_LIMIT_COLUMNS
        self.chunks: list[tuple[IntArray, FloatArray, npt.NDArray[np.object_]]] = []
        self.final: dict[int, tuple[FloatArray, str]] = {}
        self.n = n

    def record(self, sw: SweptSegment, fuel0: FloatArray) -> None:
        if not self.enabled:
            return
        tr, c = sw.trimmed, sw.nodes.condition
        r, k = sw.rows, sw.cols
        att = tr.attitude
        nan = np.full(r.size, np.nan)
        data = np.stack((
            sw.y.t[r, k], sw.y.x[r, k] / 1000.0, sw.y.h[r, k] / FT, c.cas / KT, c.tas / KT,
            c.mach, tr.gs / KT, sw.y.mass[r, k], fuel0[r] + (sw.y.mass[r, 0] - sw.y.mass[r, k]),
            nan if att is None else att.alpha / DEG, nan if att is None else att.dstab / DEG,
            tr.gamma / DEG, tr.thrust, nan if att is None else att.n1_pct, tr.fuel_flow,
            tr.roc_p / FPM, tr.twist_deg), axis=1)
        if self.configuration:
            data = np.concatenate((data, _configuration(sw)), axis=1)
        if self.twist_limit:
            held = sw.trimmed.twist_limited
            data = np.concatenate((data, np.zeros((r.size, 1)) if held is None
                                   else held[:, None].astype(float)), axis=1)
        inner = k < sw.last[r]
        self.chunks.append((sw.idx[r[inner]], data[inner],
                            np.full(int(inner.sum()), sw.segment.label, dtype=object)))
        for j in np.flatnonzero(~inner):
            self.final[int(sw.idx[r[j]])] = (data[j], sw.segment.label)

    def extra_columns(self) -> tuple[str, ...]:
        """Names of the columns :meth:`extra_rows` adds after ``segment`` (none here)."""
        return ()

    def extra_rows(self, rows: FloatArray) -> FloatArray | None:
        """Values of :meth:`extra_columns` for the history ``rows`` (the recorded chunks,
        then the final nodes by scenario, in that order), shape (rows, extra)."""
        return None

    def _table(self) -> tuple[FloatArray, npt.NDArray[np.object_], IntArray] | None:
        """Every recorded row, scenario after scenario (each in the order flown): its
        values (numeric columns then :meth:`extra_columns`), its segment label, and where
        each of the ``n`` scenarios' rows start (n + 1 bounds); None when nothing was
        recorded."""
        chunks = list(self.chunks)
        for i, (row, label) in sorted(self.final.items()):
            chunks.append((np.array([i]), row[None, :], np.array([label], dtype=object)))
        if not chunks:
            return None
        ids = np.concatenate([c[0] for c in chunks])
        rows = np.concatenate([c[1] for c in chunks])
        labels = np.concatenate([c[2] for c in chunks])
        added = self.extra_rows(rows)
        if added is not None:
            rows = np.concatenate((rows, added), axis=1)
        order = np.argsort(ids, kind="stable")
        ids, rows, labels = ids[order], rows[order], labels[order]
        return rows, labels, np.searchsorted(ids, np.arange(self.n + 1))

    def _columns(self) -> list[str]:
        """The numeric columns, before ``segment`` and :meth:`extra_columns`."""
        return [*COLUMNS, *(CONFIG_COLUMNS if self.configuration else ()),
                *(TWIST_LIMIT_COLUMNS if self.twist_limit else ())]

    def _frame(self, rows: FloatArray, labels: npt.NDArray[np.object_]) -> pd.DataFrame:
        """The history frame of ``rows``: one frame of every numeric column, then the
        flags and the segment labels in their place (a few pandas operations, however
        many rows and columns)."""
        columns = self._columns()
        frame = pd.DataFrame(rows, columns=[*columns, *self.extra_columns()])
        if self.configuration:
            frame["gear_down"] = frame["gear_down"] > 0.5
        if self.twist_limit:
            frame["twist_limited"] = frame["twist_limited"] > 0.5
        frame.insert(len(columns), "segment", labels)
        return frame

    def frames(self) -> list[pd.DataFrame]:
        """Each scenario's history frame, in order (a fresh index each)."""
        table = self._table()
        if table is None:
            columns = [*self._columns(), "segment", *self.extra_columns()]
            return [pd.DataFrame(columns=columns) for _ in range(self.n)]
        rows, labels, bounds = table
        return [self._frame(rows[bounds[k]:bounds[k + 1]], labels[bounds[k]:bounds[k + 1]])
                for k in range(self.n)]

    def long_frame(self, index: pd.Index) -> pd.DataFrame:
        """Every scenario's history in one frame indexed by (``scenario``, ``node``), the
        scenarios labelled by ``index`` (n labels), in its order; made at once, not
        scenario by scenario."""
        table = self._table()
        if table is None:
            frames = self.frames()
            return pd.concat(frames, keys=list(index), names=["scenario", "node"])
        rows, labels, bounds = table
        counts = np.diff(bounds)
        frame = self._frame(rows, labels)
        node = np.arange(rows.shape[0]) - np.repeat(bounds[:-1], counts)
        # every scenario a level, those without a node too, in the batch's order (as
        # pd.concat of the frames with the labels as keys makes it)
        frame.index = pd.MultiIndex(
            levels=[pd.Index(index), np.arange(counts.max(initial=0))],
            codes=[np.repeat(np.arange(self.n), counts), node], names=["scenario", "node"])
        return frame


def _configuration(sw: SweptSegment) -> FloatArray:
    """Flaps [deg], gear (1: down) and speedbrakes [deg] at a swept segment's nodes."""
    n = sw.rows.size
    config = getattr(sw.nodes.condition, "config", None)
    out = np.zeros((n, 3))
    if config is not None:
        c = config.broadcast(n)
        out[:, 0], out[:, 1], out[:, 2] = c.flap_deg, c.gear_down, c.speedbrake_deg
    sb = getattr(sw.trimmed, "speedbrake_deg", None)
    if sb is not None:
        out[:, 2] = np.nan_to_num(np.asarray(sb, dtype=float))
    return out


class Passages:
    """Time, fuel, altitude and mass when each scenario passes each waypoint distance."""

    def __init__(self, distance: FloatArray, n: int) -> None:
        self.distance = np.asarray(distance, dtype=float)
        self.values = {k: np.full((n, self.distance.size), np.nan) for k in PASSAGE_KEYS}

    def record(self, sw: SweptSegment, fuel0: FloatArray) -> None:
        """Interpolate, linearly in distance between nodes, where the segment passes a mark
        (every scenario and mark at once; the numbers of :func:`numpy.interp` on each
        scenario's nodes)."""
        y = sw.y
        m = sw.idx.size
        if m == 0 or self.distance.size == 0:
            return
        r_all = np.arange(m)
        x_first, x_last = y.x[:, 0], y.x[r_all, sw.last]
        d = self.distance[None, :]
        todo = (~np.isfinite(self.values["t"][sw.idx]) & (x_first[:, None] - 1e-6 <= d)
                & (d <= x_last[:, None] + 1e-6))
        r, j = np.nonzero(todo)
        if r.size == 0:
            return
        dv = self.distance[j]
        last = sw.last[r]
        x = y.x[r]
        valid = np.arange(x.shape[1])[None, :] <= last[:, None]
        # np.interp's cell: the last node at or before the mark (inside the span)
        k = np.clip((valid & (x <= dv[:, None])).sum(axis=1) - 1, 0, np.maximum(last - 1, 0))
        k1 = np.minimum(k + 1, last)
        below, above = dv < x[:, 0], dv >= x[np.arange(r.size), last]
        xk, xk1 = np.take_along_axis(x, k[:, None], 1)[:, 0], np.take_along_axis(
            x, k1[:, None], 1)[:, 0]
        mass0 = y.mass[r, 0]
        for key, arr in (("t", y.t), ("fuel", None), ("h", y.h), ("mass", y.mass)):
            f = fuel0[r, None] + (mass0[:, None] - y.mass[r]) if arr is None else arr[r]
            fk = np.take_along_axis(f, k[:, None], 1)[:, 0]
            fk1 = np.take_along_axis(f, k1[:, None], 1)[:, 0]
            f_last = f[np.arange(r.size), last]
            with np.errstate(divide="ignore", invalid="ignore"):
                slope = (fk1 - fk) / (xk1 - xk)
                value = slope * (dv - xk) + fk
                again = np.isnan(value)
                if again.any():  # as np.interp: from the right end, then a flat step
                    value[again] = (slope * (dv - xk1) + fk1)[again]
                    flat = np.isnan(value) & (fk == fk1)
                    value[flat] = fk[flat]
            value = np.where(below, f[:, 0], np.where(above, f_last, value))
            value = np.where(last == 0, f[:, 0], value)
            self.values[key][sw.idx[r], j] = value


@dataclass
class Sequence:
    """Flies the standard profile for a batch (see the module docstring)."""

    model: NodeModel
    scenarios: Scenarios
    p: dict[str, Any]
    steps: Steps
    guard: Guard
    flights: Flights
    history: History
    passages: Passages | None = None
    descent: Any = None  # what the descent phase records (perfbox.flight.tod), if any
    crossover: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        n = self.flights.t.size
        self.crossover = np.full(n, np.nan)
        ok = self.flights.status == "running"
        if np.any(ok):
            self.crossover[ok] = atm.crossover_altitude(self.p["cas2_kt"][ok] * KT,
                                                        self.p["mach"][ok])

    def fly(self, segment_for: Any, label_s0: Any, idx: IntArray) -> None:
        """Sweep the segment built by ``segment_for(idx)`` from the flights' state."""
        f = self.flights
        if idx.size == 0:
            return
        segment: Segment = segment_for(idx)
        start = NodeStates(t=f.t[idx], x=f.x[idx], mass=f.mass[idx], h=f.h[idx])
        limited = self.scenarios.twist_limited
        sw = sweep(segment, self.model, self.scenarios, idx, start, label_s0(idx),
                   integrator=self.steps.integrator, twist0=f.twist[idx] if limited else None)
        f.passes[segment.label] = max(f.passes.get(segment.label, 0), sw.passes)
        sw = self._guard(sw)
        self.history.record(sw, f.fuel[idx])
        if self.passages is not None:
            self.passages.record(sw, f.fuel[idx])
        end = sw.end()
        f.t[idx], f.x[idx], f.mass[idx], f.h[idx] = end.t, end.x, end.mass, end.h
        final = np.searchsorted(sw.rows, np.arange(idx.size), side="right") - 1  # last nodes
        moved = sw.last > 0  # a segment of zero extent leaves the speed as it was
        f.cas[idx[moved]] = sw.nodes.condition.cas[final][moved]
        if limited:
            self._twist(sw, final)
        stopped = sw.stopped != ""
        for st in ("ceiling", "failed"):
            sel = sw.stopped == st
            if np.any(sel & (f.status[idx] == "running")):
                keep = sel & (f.status[idx] == "running")
                f.fail(idx[keep], st, sw.reason[keep])
        del stopped

    def _twist(self, sw: SweptSegment, final: IntArray) -> None:
        """Keep each flight's last twist (the next segment starts from it; ``final``: each
        row's last node) and add up the time on a twist actuator limit as the history
        shows it: the steps between two history rows that are both held (a segment's last
        node is the next one's first; a command that jumps at a node holds it for no
        time)."""
        f = self.flights
        if sw.rows.size == 0:
            return
        f.twist[sw.idx] = sw.trimmed.twist_deg[final]
        held = sw.trimmed.twist_limited
        if held is None:
            return
        t = sw.y.t[sw.rows, sw.cols]
        step = np.zeros(t.size)
        step[1:] = np.abs(np.diff(t))
        both = np.zeros(t.size, dtype=bool)
        both[1:] = held[1:] & held[:-1]
        inner = (sw.cols > 0) & (sw.cols < sw.last[sw.rows])
        ids = sw.idx[sw.rows]
        np.add.at(f.twist_held_s, ids[inner], np.where(both[inner], step[inner], 0.0))
        # the previous segment's last step ends on this segment's first node
        moved = sw.last > 0
        start = (final - sw.last)[moved]
        ends = sw.idx[moved]
        f.twist_held_s[ends] += np.where(f.twist_pending_held[ends] & held[start],
                                         f.twist_pending_s[ends], 0.0)
        f.twist_pending_s[ends] = step[final[moved]]
        f.twist_pending_held[ends] = held[final[moved] - 1]
        f.twist_final_held[sw.idx] = held[final]

    def twist_limited_time(self) -> FloatArray:
        """Time each flight's twist spent on an actuator limit [s] (see :meth:`_twist`)."""
        f = self.flights
        return f.twist_held_s + np.where(f.twist_pending_held & f.twist_final_held,
                                         f.twist_pending_s, 0.0)

    def _guard(self, sw: SweptSegment) -> SweptSegment:
        """Fail the flights that leave the envelope, cut at the first node beyond it."""
        f = self.flights
        c = sw.nodes.condition
        fuel = f.fuel[sw.idx][sw.rows] + (sw.y.mass[sw.rows, 0] - c.mass)
        bad, checks = self.guard.violation(c.cas, c.mach, c.altitude, c.mass, fuel)
        last = sw.last.copy()
        for j in np.flatnonzero(bad):
            i = sw.idx[sw.rows[j]]
            if f.status[i] != "running":
                continue
            name, values, limit, unit, b = next(ch for ch in checks if ch[4][j])
            f.fail(np.array([i]), "failed",
                   f"flight envelope left in {sw.segment.label} at node {sw.cols[j]} "
                   f"({c.altitude[j] / FT:.0f} ft, {sw.nodes.distance[j] / 1000.0:.3f} km): "
                   f"{name} = {values[j]:.6g} beyond the limit {limit:.6g} {unit}")
            last[sw.rows[j]] = sw.cols[j]
        return sw if np.array_equal(last, sw.last) else sw.truncated(last)


def climb(label: str, on_mach: bool, speed: FloatArray, end: FloatArray, steps: Steps) -> Climb:
    return Climb(label=label, on_mach=on_mach, speed=speed, end=end, step=steps.climb,
                 residual_roc=steps.residual_roc, breaks=steps.altitude_nodes)


def accel(label: str, target: FloatArray, vs: FloatArray, dvdt: FloatArray, by_dvdt: bool,
          steps: Steps) -> Accel:
    return Accel(label=label, target=target, vs=vs, dvdt=dvdt, by_dvdt=by_dvdt, step=steps.accel)


def level(label: str, mach: FloatArray, end: FloatArray, steps: Steps,
          marks: FloatArray | None) -> Level:
    return Level(label=label, mach=mach, end=end, step=steps.level, marks=marks)
