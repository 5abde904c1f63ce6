"""Pilot response delay on arrival: the planned descent law flown with every change late.

A descent is planned backwards (:mod:`perfbox.flight.tod`); a pilot then flies it
forwards and makes each change of the arrival a response delay τ [s] after the
plan has it: the start of every deceleration (``decel_tod``, ``decel_10k``,
``approach_decel``) and every configuration change of the approach (each flap
setting, the gear). :func:`fly_delayed_arrival` flies that, forwards, from the
plan's state at the start of its first deceleration:

- at the start of a deceleration the aircraft holds its speed and configuration
  for τ on the planned path there (level, or the deceleration's vertical speed;
  thrust the unknown), then decelerates by the planned law (idle, level or at
  that vertical speed) to the planned speed;
- in the approach deceleration, a configuration change the plan makes when the
  CAS passes a schedule speed is made τ after the flight passes it; meanwhile
  the deceleration goes on in the previous configuration. The configuration at
  time t is the planned one of the flight's own state at t − τ. A change still
  due when the approach speed is reached is made on the final path, τ after its
  cue; the final ends at the threshold's elevation in the landing configuration;
- between the changes the planned laws are flown from wherever the flight is:
  the idle descents at their CAS or Mach down to their planned end altitudes.

The same forward flight is flown with τ = 0 from the same state, and every figure
is the difference of the two: the delay's effect alone, the forward quadrature's
own difference from the backward plan cancelling (τ = 0 gives zero, exactly).
The figures (:data:`DELAY_COLUMNS`): the change in time, ground distance and
fuel to the threshold (the distance is how much further along the flight reaches
the threshold's elevation: the sum of the overshoots), and for each deceleration
the along-track overshoot of its target speed past the point the undelayed flight
reaches it (the plan's point, to 2e-6 of the arrival) [NM] and the CAS in excess of
the target there [kt]. With a route's
VNAV constraints, the delayed flight's altitude and CAS at every constrained
waypoint it flies are checked (:func:`perfbox.flight.vnav.violations`): a missed
one is named in ``delay_error`` (``delay_status`` ``constraint``).

A plan whose descent has segments of a VNAV-constrained path (level-offs,
geometric segments, speed-limit decelerations) is not flown delayed: its
``delay_status`` is ``failed``, saying so.

The forward flight itself is :class:`perfbox.flight.delayed.Flight`; this module
makes the figures of it and is the entry point.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from perfbox.errors import EnvelopeError
from perfbox.flight import vnav
from perfbox.flight.approach import configurations
from perfbox.flight.delayed import DECELS, Flight
from perfbox.flight.inputs import MAX_DELAY_S
from perfbox.flight.legs import Legs, legs_from_history
from perfbox.flight.prepare import flight_model, step_options
from perfbox.flight.state import Scenarios
from perfbox.flight.sweep import SweptSegment
from perfbox.flight.tod import _at_marks, descent_scenarios
from perfbox.flight.wind import Wind
from perfbox.trim import twist as strat
from perfbox.units import FT, KT, NMI

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

DELAY_COLUMNS = ("delay_time_s", "delay_distance_km", "delay_fuel_kg",
                 "delay_overshoot_tod_nm", "delay_excess_tod_kt",
                 "delay_overshoot_10k_nm", "delay_excess_10k_kt",
                 "delay_overshoot_approach_nm", "delay_excess_approach_kt",
                 "delay_status", "delay_error")
"""Summary columns of a batch with a ``pilot_delay_s`` column that descends."""
_SHORT = {"decel_tod": "tod", "decel_10k": "10k", "approach_decel": "approach"}


# ------------------------------------------------------------------ the figures

def _at(pieces: list[tuple[IntArray, SweptSegment]], m: int, xq: FloatArray
        ) -> FloatArray:
    """The CAS [m/s] of flight rows ``0..m-1`` at the ground distances ``xq`` [m] (one per
    row), linear in distance between nodes, from the first piece that spans it (NaN where
    none does)."""
    out = np.full(m, np.nan)
    for rows, sw in pieces:
        mine = rows < m
        if not np.any(mine):
            continue
        k = sw.s.shape[1]
        cas = np.full(sw.s.shape, np.nan)
        cas[sw.rows, sw.cols] = sw.nodes.condition.cas
        col = np.arange(k)[None, :]
        r = np.arange(rows.size)
        cas = np.where(col <= sw.last[:, None], cas, cas[r, sw.last][:, None])
        x = sw.y.x
        d = xq[np.minimum(rows, m - 1)]
        inside = mine & (x[:, 0] - 1e-6 <= d) & (d <= x[r, sw.last] + 1e-6) & np.isnan(
            out[np.minimum(rows, m - 1)])
        if not np.any(inside):
            continue
        lo = np.clip((x <= d[:, None]).sum(axis=1) - 1, 0, np.maximum(sw.last - 1, 0))
        hi = np.minimum(lo + 1, sw.last)
        span = x[r, hi] - x[r, lo]
        w = np.clip(np.where(span > 0, (d - x[r, lo]) / np.where(span > 0, span, 1.0), 0.0),
                    0.0, 1.0)
        out[rows[inside]] = ((1 - w) * cas[r, lo] + w * cas[r, hi])[inside]
    return out


def _constraints(pieces: list[tuple[IntArray, SweptSegment]], m: int,
                 constraints: tuple[tuple[str, ...], Any, FloatArray]
                 ) -> npt.NDArray[np.object_]:
    """Per flight row ``0..m-1``, the first VNAV constraint its flown pieces miss ('')."""
    idents, c, marks = constraints
    h = np.full((m, marks.size), np.nan)
    v = np.full((m, marks.size), np.nan)
    for rows, sw in pieces:
        mine = np.flatnonzero(rows < m)
        if mine.size == 0:
            continue
        hh, vv = _at_marks(sw, marks)
        r = rows[mine]
        h[r] = np.where(np.isnan(h[r]), hh[mine], h[r])
        v[r] = np.where(np.isnan(v[r]), vv[mine], v[r])
    return vnav.violations(idents, c, h / FT, v / KT)


def delay_figures(model: Any, scenarios: Scenarios, idx: IntArray, legs: Legs,
                  tau: FloatArray, steps: Any, configs: Any,
                  constraints: tuple[tuple[str, ...], Any, FloatArray] | None = None
                  ) -> tuple[dict[str, Any], Flight]:
    """The :data:`DELAY_COLUMNS` of scenarios ``idx`` (their planned ``legs``) for the
    delays ``tau`` [s]: the delayed forward flight less the same flight undelayed.

    Returns the columns (arrays of ``idx.size``) and the flight (rows ``0..m-1``
    delayed, ``m..2m-1`` undelayed)."""
    m = idx.size
    both = np.concatenate((np.arange(m), np.arange(m)))
    flight = Flight(model, scenarios, idx[both], legs.take(both),
                    np.concatenate((tau, np.zeros(m))), steps, configs)
    flight.run()
    a, b = np.arange(m), np.arange(m, 2 * m)
    out: dict[str, Any] = {
        "delay_time_s": flight.t[a] - flight.t[b],
        "delay_distance_km": (flight.x[a] - flight.x[b]) / 1000.0,
        "delay_fuel_kg": flight.mass[b] - flight.mass[a],
    }
    for label in DECELS:
        end = flight.decel_end_x[label]
        short = _SHORT[label]
        out[f"delay_overshoot_{short}_nm"] = (end[a] - end[b]) / NMI
        target = legs.values[label]["cas1"]
        out[f"delay_excess_{short}_kt"] = (_at(flight.pieces, m, end[b]) - target) / KT
    reason = np.where(flight.reason[a] != "", flight.reason[a], flight.reason[b])
    failed = reason != ""
    for name in list(out):
        out[name] = np.where(failed, np.nan, out[name])
    status = np.where(failed, "failed", "ok").astype(object)
    error = reason.astype(object)
    if constraints is not None:
        missed = _constraints(flight.pieces, m, constraints)
        bad = ~failed & (missed != "")
        status[bad] = "constraint"
        error[bad] = missed[bad]
    out["delay_status"] = status
    out["delay_error"] = error
    return out, flight


def check_delay(tau: Any, name: str = "pilot_delay_s") -> float:
    """A response delay [s] as a float, or a named error.

    Raises
    ------
    EnvelopeError
        If it is not a real number in [0, :data:`MAX_DELAY_S`] s.
    """
    try:
        value = float(tau)
    except (TypeError, ValueError):
        raise EnvelopeError(f"{name} must be a real number of seconds, got {tau!r}") from None
    if isinstance(tau, bool) or not 0.0 <= value <= MAX_DELAY_S:
        raise EnvelopeError(f"{name} = {value:.6g} s is outside [0, {MAX_DELAY_S:g}] s")
    return value


HISTORY_COLUMNS = ("t_s", "distance_km", "altitude_ft", "cas_kt", "mass_kg", "thrust_N",
                   "flap_deg", "gear_down", "segment")
"""Columns of a delayed arrival's history."""


def _history(flight: Flight, row: int) -> pd.DataFrame:
    """The nodes one flight row flew, piece by piece (a hold is ``delay_hold``)."""
    parts = []
    for rows, sw in flight.pieces:
        hit = np.flatnonzero(rows == row)
        if hit.size == 0:
            continue
        i = int(hit[0])
        flat = np.flatnonzero(sw.rows == i)
        cols = sw.cols[flat]
        config = getattr(sw.nodes.condition, "config", None)
        flap = np.zeros(flat.size) if config is None else config.broadcast(
            sw.rows.size).flap_deg[flat]
        gear = np.zeros(flat.size, bool) if config is None else config.broadcast(
            sw.rows.size).gear_down[flat]
        parts.append(pd.DataFrame({
            "t_s": sw.y.t[i, cols], "distance_km": sw.y.x[i, cols] / 1000.0,
            "altitude_ft": sw.y.h[i, cols] / FT, "cas_kt": sw.nodes.condition.cas[flat] / KT,
            "mass_kg": sw.y.mass[i, cols], "thrust_N": sw.trimmed.thrust[flat],
            "flap_deg": flap, "gear_down": gear.astype(bool), "segment": sw.segment.label}))
    if not parts:
        return pd.DataFrame(columns=list(HISTORY_COLUMNS))
    return pd.concat(parts, ignore_index=True)[list(HISTORY_COLUMNS)]


@dataclass
class DelayedArrival:
    """A planned arrival flown with a pilot response delay (:func:`fly_delayed_arrival`).

    Attributes
    ----------
    summary : Series
        :data:`DELAY_COLUMNS` (the changes the delay makes).
    history : DataFrame
        The delayed flight from the first deceleration (:data:`HISTORY_COLUMNS`).
    reference : DataFrame
        The same forward flight without a delay (what ``summary`` is measured against).
    """

    summary: pd.Series
    history: pd.DataFrame
    reference: pd.DataFrame


def fly_delayed_arrival(aircraft: Any, planned: Any, pilot_delay_s: float, *,
                        wind: Any = None, isa_dev_K: float = 0.0, cg_pct_mac: float = 25.0,
                        route: Any = None, strategy: str = "fixed",
                        integrator: str = "trapezoidal",
                        climb_step_ft: float = 1000.0, accel_step_s: float = 2.0
                        ) -> DelayedArrival:
    """Fly a planned arrival with every speed and configuration change ``pilot_delay_s`` late.

    Parameters
    ----------
    aircraft : Aircraft or str
        The aircraft the plan was made for.
    planned : FlightResult
        A flight that descends to its destination (its history).
    pilot_delay_s : float
        The response delay τ [s], in [0, :data:`MAX_DELAY_S`].
    wind : Wind, optional
        The plan's linear wind (:class:`perfbox.flight.wind.Wind`); calm by default.
    isa_dev_K, cg_pct_mac : float
        ΔISA [K] and CG [% MAC], as in the plan.
    route : Route, optional
        The plan's route: its VNAV constraints are checked on the delayed flight.
    strategy : str
        The plan's winglet strategy: in descent ``max_distance`` flies the longest
        glide's twist, the others the reference twist (as the plan).
    integrator, climb_step_ft, accel_step_s
        As :func:`perfbox.fly` (the plan's).

    Returns
    -------
    DelayedArrival
        The figures (``summary``), the delayed and the undelayed forward flights.

    Raises
    ------
    EnvelopeError
        For a delay outside its range, a plan that does not descend or a wind that is
        not linear.
    """
    tau = check_delay(pilot_delay_s)
    model = flight_model(aircraft)
    wind = Wind() if wind is None else wind
    if not isinstance(wind, Wind):
        raise EnvelopeError("fly_delayed_arrival needs a linear Wind (tail, gradient, cross)")
    history = getattr(planned, "history", None)
    if history is None or "segment" not in history:
        raise EnvelopeError("planned must be a FlightResult with its history")
    if not str(getattr(planned, "summary", {}).get("status", "ok")) == "ok":
        raise EnvelopeError("the planned flight did not end ok: there is no arrival to fly")
    legs = legs_from_history(history)
    if not any(legs.present(label)[0] for label in DECELS):
        raise EnvelopeError("the planned flight has no descent deceleration to delay")
    steps = replace(step_options(integrator, climb_step_ft, accel_step_s, 25.0, 300.0),
                    altitude_nodes=model.nodes.altitude_nodes)
    scen = Scenarios(isa_dev=np.array([float(isa_dev_K)]), cg_pct_mac=np.array([cg_pct_mac]),
                     wind_tail_kt=np.array([wind.tail_kt]),
                     wind_gradient_kt_per_ft=np.array([wind.gradient_kt_per_ft]),
                     wind_cross_kt=np.array([wind.cross_kt]),
                     strategy=np.array([strat.FIXED_CODE]), cost_index_kg_min=np.zeros(1))
    if not isinstance(strategy, str) or strategy not in {s.value for s in strat.Strategy}:
        raise EnvelopeError(f"strategy must be one of {[s.value for s in strat.Strategy]}, "
                            f"got {strategy!r}")
    if strategy == strat.Strategy.MAX_DISTANCE.value:
        scen = replace(scen, strategy=np.array([strat.CODES[strat.Strategy.MAX_DISTANCE]]))
    constraints = None
    c = None if route is None else route.constraints
    if c is not None and c.any:
        constraints = (route.idents, c, route.distances_km * 1000.0)
    configs = getattr(model.aircraft, "configurations", None)
    out, flight = delay_figures(model.nodes, scen, np.zeros(1, np.intp), legs,
                                np.array([tau]), steps, configs, constraints)
    summary = pd.Series({name: out[name][0] for name in DELAY_COLUMNS})
    return DelayedArrival(summary=summary, history=_history(flight, 0),
                          reference=_history(flight, 1))


def batch_columns(seq: Any, tau: FloatArray) -> dict[str, Any]:
    """The :data:`DELAY_COLUMNS` of every scenario of a flown batch (NaN and '' where the
    scenario did not end ok at its destination)."""
    f, rec = seq.flights, seq.descent
    n = f.t.size
    out: dict[str, Any] = {name: np.full(n, np.nan) for name in DELAY_COLUMNS}
    out["delay_status"] = np.full(n, "", dtype=object)
    out["delay_error"] = np.full(n, "", dtype=object)
    ok = (f.status == "ok") & np.isfinite(rec.tod["t"]) & np.isfinite(tau)
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return out
    cols, _ = delay_figures(seq.model, descent_scenarios(seq.scenarios), idx,
                            rec.legs.take(idx), tau[idx], seq.steps, configurations(seq),
                            rec.constraints)
    for name in DELAY_COLUMNS:
        out[name][idx] = cols[name]
    return out
