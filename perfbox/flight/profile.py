"""The standard climb–cruise profile, flown for one scenario or a batch.

A flight (docs/physics.md §7) is a fixed sequence of segments:

1. ``climb_cas1``: climb at ``cas1_kt`` (250 kt) from ``start_alt_ft`` to
   ``accel_alt_ft`` (10,000 ft);
2. ``accel``: accelerate at MCL to ``cas2_kt`` holding ``accel_vs_fpm``
   (the CRJ700 law), or at ``accel_dvdt_kt_per_s`` when that is given;
3. ``climb_cas2``: climb at ``cas2_kt`` to the crossover altitude (or to the
   cruise altitude if that is lower);
4. ``climb_mach``: climb at the cruise ``mach`` to ``cruise_alt_ft``;
5. ``accel_level``: if the cruise altitude lies below the crossover, a level
   acceleration at MCL to the cruise Mach;
6. ``cruise``: level flight at the cruise Mach for ``cruise_distance_km``, or
   until the ground distance from the origin is ``total_distance_km``; each
   of ``step_climbs`` (ground distance from the origin [km], new level [ft])
   interrupts it with a constant-Mach ``step_climb``.

The top of climb (TOC) is the end of segment 5; the climb figures of the
summary run to it and the cruise figures from it. Segments of zero extent
are skipped. A climb whose rate falls below the residual rate ends the flight
with status ``ceiling``.

:func:`fly_batch` advances every scenario in lockstep as arrays, one node of
every scenario per pass, each scenario in its own segment; :func:`fly` is the
same code on a batch of one.

Along a :class:`perfbox.flight.route.Route` the cruise ends at the route's last
waypoint, a wind model is resolved against the track's course at every node,
the summary adds the TOC position (``toc_lat_deg``, ``toc_lon_deg``) and the
result the time, fuel and cost at every waypoint. The cost of a flight is
C = FB + CI · FT (fuel burned [kg], cost index [kg/min], flight time [min]).

The node model is the trim (:func:`perfbox.flight.nodes.evaluate_node`) or, when an
:class:`perfbox.apdb.APDB` is flown instead of an aircraft, the database's
interpolated data.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from perfbox import coerce
from perfbox.errors import EnvelopeError
from perfbox.flight import delay, display
from perfbox.flight.emissions import SUMMARY_COLUMNS as EMISSION_COLUMNS
from perfbox.flight.emissions import EmissionsHistory
from perfbox.flight.inputs import (
    FlightProfile,
    flag_rows,
)
from perfbox.flight.prepare import (
    DVDT_BOUNDS_KT_PER_S,
    FlightModel,
    flight_model,
    input_errors,
    prepare_scenarios,
    step_options,
)
from perfbox.flight.route import Route
from perfbox.flight.sequence import CONFIG_COLUMNS, Flights, Passages, Sequence, Steps
from perfbox.flight.standard import fly_profile
from perfbox.flight.standard import summary as profile_summary
from perfbox.flight.state import Scenarios
from perfbox.flight.wind import Wind, WindModel
from perfbox.units import FT, KT, MINUTE

if TYPE_CHECKING:
    from perfbox.aircraft.model import Aircraft

__all__ = ["SUMMARY_COLUMNS", "ROUTE_COLUMNS", "WAYPOINT_COLUMNS", "FlightProfile", "Wind",
           "FlightResult", "fly", "fly_batch"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

SUMMARY_COLUMNS = (
    "climb_time_s", "climb_distance_km", "climb_fuel_kg", "cruise_time_s", "cruise_distance_km",
    "cruise_fuel_kg", "time_s", "distance_km", "fuel_kg", "crossover_alt_ft", "toc_alt_ft",
    "toc_distance_km", "final_mass_kg", *EMISSION_COLUMNS, "cost_index_kg_min", "cost_kg",
    "status", "error",
)
"""Columns of a flight summary."""
ROUTE_COLUMNS = ("toc_lat_deg", "toc_lon_deg")
"""Summary columns added when a route is flown."""
WAYPOINT_COLUMNS = ("ident", "lat_deg", "lon_deg", "distance_km", "t_s", "fuel_kg", "mass_kg",
                    "altitude_ft", "cost_kg")
"""Columns of a flight's waypoint table."""


@dataclass
class FlightResult:
    """One flight: its time history and summary (and waypoint table along a route)."""

    history: pd.DataFrame
    summary: pd.Series
    profile: FlightProfile
    waypoints: pd.DataFrame | None = None

    @property
    def ok(self) -> bool:
        return bool(self.summary["status"] == "ok")

    @property
    def summary_frame(self) -> pd.DataFrame:
        """The summary as a one-row DataFrame with a dtype per column: float64 for the
        figures, text for ``status`` and ``error`` (the row ``fly_batch`` would give)."""
        frame = self.summary.to_frame().T.reset_index(drop=True)
        text = [c for c in ("status", "error") if c in frame.columns]
        return frame.astype({**{c: float for c in frame.columns if c not in text},
                             **{c: str for c in text}})

    def __repr__(self) -> str:
        return display.flight_repr(self)

    def _repr_html_(self) -> str:
        return display.flight_html(self)


def _run(
    model: FlightModel,
    frame: pd.DataFrame,
    steps: Steps,
    *,
    histories: bool,
    route: Route | None = None,
    wind: WindModel | None = None,
    checked: tuple[dict, dict, Any, IntArray] | None = None,
    descent: bool | None = None,
) -> tuple[dict[str, Any], Sequence]:
    """Fly the scenarios of ``frame``: their summary columns in order (an array per
    column, a value per scenario) and the run (its histories kept if ``histories``)."""
    p, s, msg, codes = checked or input_errors(model, frame)
    _destination(p, msg, route, descent, model.aircraft is None)
    dvdt = p["accel_dvdt_kt_per_s"]
    lo, hi = DVDT_BOUNDS_KT_PER_S
    flag_rows(msg, p["accel_dvdt_kt_per_s_given"] & ~((dvdt >= lo) & (dvdt <= hi)),
              np.array([f"accel_dvdt_kt_per_s = {v:.6g} is outside [{lo:g}, {hi:g}] kt/s"
                        for v in dvdt], dtype=object))
    n = len(frame)
    start_alt = np.where(np.isfinite(p["start_alt_ft"]), p["start_alt_ft"], 0.0) * FT
    cas1 = np.where(np.isfinite(p["cas1_kt"]) & (p["cas1_kt"] > 0), p["cas1_kt"], 250.0) * KT
    course = None
    if route is not None and wind is not None and wind.needs_course:
        def course(x: FloatArray) -> FloatArray:
            return route.course_at(np.clip(x / 1000.0, 0.0, route.length_km))
    scenarios = Scenarios(
        isa_dev=np.nan_to_num(s["isa_dev_K"]), cg_pct_mac=np.nan_to_num(s["cg_pct_mac"], nan=25.0),
        wind_tail_kt=np.nan_to_num(s["wind_tail_kt"]),
        wind_gradient_kt_per_ft=np.nan_to_num(s["wind_gradient_kt_per_ft"]),
        wind_cross_kt=np.nan_to_num(s["wind_cross_kt"]),
        strategy=codes, cost_index_kg_min=np.nan_to_num(s["cost_index_kg_min"]),
        wind_model=wind, course_deg=course, **_twist_limits(s))
    flights = Flights(t=np.zeros(n), x=np.zeros(n), h=start_alt,
                      mass=np.nan_to_num(s["mass_kg"], nan=model.limits.mass_max_kg), cas=cas1,
                      status=np.full(n, "running", dtype=object), error=np.full(n, "", object))
    invalid = np.flatnonzero(msg != "")
    if invalid.size:
        flights.fail(invalid, "failed", msg[invalid])
    marks = None if route is None else route.waypoints["distance_km"].to_numpy() * 1000.0
    steps = replace(steps, altitude_nodes=model.nodes.altitude_nodes)
    ac = model.aircraft  # an aircraft without databank points (or a database): NaN NOx
    spec = getattr(ac, "engine_spec", None)
    history = EmissionsHistory(histories, n, data=getattr(ac, "emissions", None),
                               engine_count=getattr(spec, "count", 1),
                               isa_dev_K=scenarios.isa_dev)
    history.configuration = bool(np.any(p["descends"]))  # the configuration columns
    history.twist_limit = scenarios.twist_limited and model.nodes.has_winglet
    seq = Sequence(model.nodes, scenarios, p, steps, model.guard, flights,
                   history, None if marks is None else Passages(marks, n))
    fly_profile(seq)
    columns = profile_summary(seq)
    # the columns added here, each before or after its place in the profile's summary: the
    # frame is then built once
    before: dict[str, dict[str, Any]] = {"status": {}}
    after: dict[str, dict[str, Any]] = {}
    ci = scenarios.cost_index_kg_min
    before["status"].update(history.summary(columns["fuel_kg"]))
    before["status"]["cost_index_kg_min"] = ci
    before["status"]["cost_kg"] = columns["fuel_kg"] + ci * columns["time_s"] / MINUTE
    if "pilot_delay_s" in frame.columns and seq.descent is not None:
        before["status"].update(delay.batch_columns(seq, s["pilot_delay_s"]))
    if history.twist_limit:
        after["final_mass_kg"] = {"twist_limited_time_s": np.where(
            flights.status == "ok", seq.twist_limited_time(), np.nan)}
    if route is not None:
        for point in ("toc", "tod"):
            if f"{point}_distance_km" not in columns:
                continue
            where = columns[f"{point}_distance_km"]
            lat, lon = np.full(n, np.nan), np.full(n, np.nan)
            ok = np.isfinite(where)
            if np.any(ok):
                lat[ok], lon[ok] = route.position_at(np.clip(where[ok], 0.0, route.length_km))
            after[f"{point}_distance_km"] = {f"{point}_lat_deg": lat, f"{point}_lon_deg": lon}
    ordered: dict[str, Any] = {}
    for name, values in columns.items():
        ordered.update(before.get(name, {}))
        ordered[name] = values
        ordered.update(after.get(name, {}))
    return ordered, seq


def _history(seq: Sequence, index: pd.Index | None = None) -> pd.DataFrame:
    """The one scenario's history of a run of one (``index`` None), or every scenario's
    in one frame indexed by (``scenario``, ``node``), the scenarios labelled ``index``."""
    history = seq.history.frames()[0] if index is None else seq.history.long_frame(index)
    return history if seq.descent is None else configuration_columns(history)


def configuration_columns(history: pd.DataFrame) -> pd.DataFrame:
    """A history with the configuration columns (clean where the history has none)."""
    out = history.copy()
    for name in CONFIG_COLUMNS:
        if name not in out:
            out[name] = False if name == "gear_down" else 0.0
    return out


def _destination(p: dict[str, Any], msg: Any, route: Route | None,
                 descent: bool | None, database: bool = False) -> None:
    """Which scenarios descend (``p["descends"]``) and to which elevation [ft].

    A scenario descends when it has a destination — ``destination_elevation_ft``
    in its profile, or the route file's destination elevation — unless
    ``descent`` is False; ``descent=True`` asks for a destination. A database holds
    no idle data: on one, a route's destination is not descended to, and a descent
    asked for otherwise is refused.
    """
    elevation = p["destination_elevation_ft"].astype(float).copy()
    given = p["destination_elevation_ft_given"].copy()
    route_elevation = None if route is None else route.destination_elevation_ft
    if database:
        asked = given if descent is not False else np.zeros_like(given)
        if descent is True:
            asked = np.ones_like(given)
        flag_rows(msg, asked, "a descent needs the aircraft's trim model: an aero-propulsive "
                  "database holds the MCL climbs and the cruise only (fly it with descent=False "
                  "or without destination_elevation_ft)")
        p["destination_elevation_ft"] = elevation
        p["descends"] = np.zeros_like(given)
        return
    if route_elevation is not None:
        elevation = np.where(given, elevation, route_elevation)
        given = np.ones_like(given)
    if descent is False:
        given = np.zeros_like(given)
    elif descent is True:
        flag_rows(msg, ~given, "descent=True needs a destination: destination_elevation_ft in "
                  "the profile or a route file that gives the destination's elevation")
    p["destination_elevation_ft"] = elevation
    p["descends"] = given & (msg == "")
    c = None if route is None else route.constraints
    if c is not None and c.any:
        p["vnav"] = (route.idents, c, route.distances_km * 1000.0)
        if c.faf >= 0:
            p["faf"] = (float(route.distances_km[c.faf]) * 1000.0, float(c.low_ft[c.faf]))


def _waypoints(route: Route, run: Sequence, rows: IntArray, index: pd.Index) -> pd.DataFrame:
    """The waypoint rows of the scenarios ``rows`` (NaN at waypoints not reached).

    One row per scenario and waypoint, scenario by scenario in route order; the
    column ``scenario`` holds the scenario's label from ``index``.
    """
    assert run.passages is not None
    values = run.passages.values
    wp = route.waypoints
    m = len(wp)
    t = values["t"][rows].ravel()
    fuel = values["fuel"][rows].ravel()
    ci = np.repeat(run.scenarios.cost_index_kg_min[rows], m)
    return pd.DataFrame({
        "scenario": np.repeat(np.asarray(index)[rows], m),
        "ident": np.tile(wp["ident"].to_numpy(), rows.size),
        "lat_deg": np.tile(wp["lat_deg"].to_numpy(), rows.size),
        "lon_deg": np.tile(wp["lon_deg"].to_numpy(), rows.size),
        "distance_km": np.tile(wp["distance_km"].to_numpy(), rows.size),
        "t_s": t, "fuel_kg": fuel, "mass_kg": values["mass"][rows].ravel(),
        "altitude_ft": values["h"][rows].ravel() / FT, "cost_kg": fuel + ci * t / MINUTE,
    }, columns=["scenario", *WAYPOINT_COLUMNS])


def fly(
    aircraft: Aircraft | str | Any,
    profile: FlightProfile,
    *,
    mass_kg: float,
    isa_dev_K: float = 0.0,
    cg_pct_mac: float = 25.0,
    wind: WindModel | None = None,
    route: Route | None = None,
    strategy: str = "fixed",
    cost_index_kg_min: float | None = None,
    cost_index_kg_h: float | None = None,
    integrator: str = "trapezoidal",
    climb_step_ft: float = 1000.0,
    accel_step_s: float = 2.0,
    cruise_step_nmi: float = 25.0,
    residual_roc_fpm: float = 300.0,
    descent: bool | None = None,
    twist_rate_deg_per_s: float = math.inf,
    twist_travel_deg: tuple[float, float] = (-math.inf, math.inf),
    pilot_delay_s: float | None = None,
) -> FlightResult:
    """Fly one standard profile.

    Parameters
    ----------
    aircraft : Aircraft, str or APDB
        The aircraft (or the name of a built-in one), whose trim model is
        flown; or an :class:`perfbox.apdb.APDB`, whose interpolated data are
        (the paper's Algorithms 1–3 on the database alone).
    profile : FlightProfile
        The flight.
    mass_kg : float
        Mass at the start of the climb [kg].
    isa_dev_K : float
        Temperature deviation from ISA [K].
    cg_pct_mac : float
        Centre of gravity [% MAC].
    wind : WindModel, optional
        Wind (:mod:`perfbox.flight.wind`); calm by default. A wind vector needs a
        route.
    route : Route, optional
        Fly the profile along this route: the cruise ends at its last
        waypoint (``profile.total_distance_km`` must then be unset).
    strategy : {"fixed", "min_time", "max_distance", "min_fuel", "min_cost"}
        Winglet twist strategy.
    cost_index_kg_min, cost_index_kg_h : float, optional
        Cost index [kg/min] or [kg/h] (give at most one; 0 by default): the
        cost is fuel + CI · time, and ``min_cost`` minimises it.
    integrator : {"trapezoidal", "euler"}
        Quadrature over each segment's swept nodes: the trapezoidal rule
        (second order, the default) or Euler (the first-order algorithm of the
        published model: rates at each step's start).
    climb_step_ft, accel_step_s, cruise_step_nmi : float
        Node spacings: altitude [ft] (10–5,000), acceleration [s] at a nominal
        1 kt/s, i.e. CAS nodes every ``accel_step_s`` kt (0.1–30), ground
        distance [NM] (0.1–500); outside these bounds an EnvelopeError.
    residual_roc_fpm : float
        Rate of climb below which a climb stops at its ceiling [ft/min].
    descent : bool, optional
        Whether the flight descends to its destination (:mod:`perfbox.flight.tod`).
        By default it does when it has one (the profile's
        ``destination_elevation_ft``, or a route file's destination elevation);
        False keeps the climb–cruise flight, True requires a destination.
    twist_rate_deg_per_s : float
        Largest rate of the winglet's twist actuator [deg/s]; every strategy's twist
        schedule is flown as the actuator can follow it (:mod:`perfbox.flight.actuator`).
        No limit by default.
    twist_travel_deg : (float, float)
        The actuator's travel stops [deg]; by default none beyond the data's range.
    pilot_delay_s : float, optional
        A pilot response delay on arrival [s] (:mod:`perfbox.flight.delay`): a flight
        that descends then has the summary's ``delay_*`` columns, the changes made by
        flying each deceleration and configuration change of its arrival that late.

    Returns
    -------
    FlightResult
        With ``waypoints`` (:data:`WAYPOINT_COLUMNS`) along a route. With a twist
        actuator limit the history has a ``twist_limited`` column and the summary a
        ``twist_limited_time_s`` (time on a limit [s]).

    Raises
    ------
    EnvelopeError
        For a profile or condition outside the model's envelope, naming
        the field.
    """
    model = flight_model(aircraft)
    if not isinstance(profile, FlightProfile):
        raise EnvelopeError(f"profile must be a FlightProfile, got {type(profile).__name__}")
    if cost_index_kg_min is not None and cost_index_kg_h is not None:
        raise EnvelopeError("give the cost index once: cost_index_kg_min or cost_index_kg_h")
    if not isinstance(strategy, str):
        raise EnvelopeError(f"strategy must be a strategy name, got {type(strategy).__name__}")
    row = {f.name: getattr(profile, f.name) for f in fields(profile)}
    row.update(mass_kg=coerce.real_scalar("mass_kg", mass_kg),
               isa_dev_K=coerce.real_scalar("isa_dev_K", isa_dev_K),
               cg_pct_mac=coerce.real_scalar("cg_pct_mac", cg_pct_mac), strategy=strategy,
               twist_rate_deg_per_s=coerce.real_scalar(
                   "twist_rate_deg_per_s", twist_rate_deg_per_s, finite=False))
    if pilot_delay_s is not None:
        row["pilot_delay_s"] = coerce.real_scalar("pilot_delay_s", pilot_delay_s,
                                                  finite=False)
    travel = coerce.real_array("twist_travel_deg", twist_travel_deg)
    if travel.shape != (2,):
        raise EnvelopeError(f"twist_travel_deg must be (lowest, highest) [deg], got "
                            f"{twist_travel_deg!r}")
    row.update(twist_min_deg=float(travel[0]), twist_max_deg=float(travel[1]))
    if cost_index_kg_h is not None:
        row["cost_index_kg_h"] = coerce.real_scalar("cost_index_kg_h", cost_index_kg_h)
    else:
        row["cost_index_kg_min"] = 0.0 if cost_index_kg_min is None else coerce.real_scalar(
            "cost_index_kg_min", cost_index_kg_min)
    row["step_climbs"] = profile.step_climbs
    frame = _one_row(row)
    steps = step_options(integrator, climb_step_ft, accel_step_s, cruise_step_nmi, residual_roc_fpm)
    frame, wind_model = prepare_scenarios(frame, route, wind)
    # the profile columns as prepare_scenarios leaves them: a route sets the distance
    flown = profile if route is None else _with_distance(profile, route.length_km)
    checked = input_errors(model, frame, [flown])
    _destination(checked[0], checked[2], route, _descent_flag(descent), model.aircraft is None)
    if checked[2][0]:
        raise EnvelopeError(checked[2][0])
    columns, run = _run(model, frame, steps, histories=True, route=route, wind=wind_model,
                        checked=checked, descent=descent)
    # (the row a one-row summary frame would give, made without the frame)
    summary = pd.Series({name: values[0] for name, values in columns.items()},
                        name=frame.index[0], dtype=object)
    waypoints = (None if route is None else
                 _waypoints(route, run, np.zeros(1, np.intp), frame.index).drop(columns="scenario"))
    return FlightResult(history=_history(run), summary=summary, profile=profile,
                        waypoints=waypoints)


def _one_row(row: dict[str, Any]) -> pd.DataFrame:
    """The one-row scenario frame of ``row``: a float column per float, an object column
    for anything else (as ``pd.DataFrame([row])`` makes it, from arrays: faster)."""
    columns = {}
    for name, value in row.items():
        column = np.empty(1, dtype=float if type(value) is float else object)
        column[0] = value
        columns[name] = column
    return pd.DataFrame(columns)


def _with_distance(profile: FlightProfile, total_distance_km: float) -> FlightProfile:
    """``profile`` with another ``total_distance_km`` [km], not checked again on the way
    (:func:`input_errors` checks every field of the arrays made of it)."""
    out = copy.copy(profile)
    object.__setattr__(out, "total_distance_km", float(total_distance_km))
    return out


def _twist_limits(s: dict[str, Any]) -> dict[str, Any]:
    """The twist actuator limits of :class:`Scenarios` (None where no scenario has one)."""
    rate = s["twist_rate_deg_per_s"]
    low, high = s["twist_min_deg"], s["twist_max_deg"]
    return {"twist_rate_deg_per_s": rate if np.any(np.isfinite(rate)) else None,
            "twist_travel_deg": ((low, high) if np.any(np.isfinite(low) | np.isfinite(high))
                                 else None)}


def _descent_flag(descent: Any) -> bool | None:
    if descent is None or isinstance(descent, bool | np.bool_):
        return None if descent is None else bool(descent)
    raise EnvelopeError(f"descent must be True, False or None, got {descent!r}")


def fly_batch(
    aircraft: Aircraft | str | Any,
    scenarios: pd.DataFrame,
    *,
    wind: WindModel | None = None,
    route: Route | None = None,
    strategy: str | None = None,
    integrator: str = "trapezoidal",
    climb_step_ft: float = 1000.0,
    accel_step_s: float = 2.0,
    cruise_step_nmi: float = 25.0,
    residual_roc_fpm: float = 300.0,
    histories: bool = False,
    waypoints: bool = False,
    descent: bool | None = None,
) -> pd.DataFrame | tuple[Any, ...]:
    """Fly many scenarios in lockstep.

    Parameters
    ----------
    aircraft : Aircraft, str or APDB
        As :func:`fly`.
    scenarios : DataFrame
        One row per scenario; columns are any :class:`FlightProfile` field
        and ``mass_kg`` (required), ``isa_dev_K``, ``cg_pct_mac``,
        ``strategy``, ``cost_index_kg_min`` (or ``cost_index_kg_h``),
        ``wind_tail_kt``, ``wind_gradient_kt_per_ft``, ``wind_cross_kt``;
        missing columns take their defaults.
    wind : WindModel, optional
        One wind for every scenario (instead of the wind columns).
    route : Route, optional
        One route for every scenario (see :func:`fly`).
    strategy : str, optional
        One winglet strategy for every row (instead of a ``strategy`` column).
    integrator, climb_step_ft, accel_step_s, cruise_step_nmi, residual_roc_fpm
        As :func:`fly`.
    histories : bool
        Also return the time histories, as one long frame indexed by
        (``scenario``, ``node``): ``histories.loc[label]`` is one scenario's.
    waypoints : bool
        Also return, along a ``route``, the waypoint table of every scenario:
        one row per scenario and waypoint, the columns ``scenario`` (its
        index label) and :data:`WAYPOINT_COLUMNS`.
    descent : bool, optional
        As :func:`fly`.

    Returns
    -------
    DataFrame, or a tuple of it and the extras asked for
        The summaries (:data:`SUMMARY_COLUMNS`, and :data:`ROUTE_COLUMNS`
        along a route) indexed like ``scenarios``; a scenario outside the
        envelope is ``failed`` with the reason in ``error``, and the others
        are unaffected. With ``histories``, ``(summary, histories)`` (the long
        frame of every scenario's history); with
        ``waypoints``, the waypoint table follows: ``(summary, waypoints)`` or
        ``(summary, histories, waypoints)``.
    """
    model = flight_model(aircraft)
    if not isinstance(scenarios, pd.DataFrame):
        raise EnvelopeError(f"scenarios must be a pandas DataFrame, got {type(scenarios).__name__}")
    if "mass_kg" not in scenarios:
        raise EnvelopeError("scenarios need a mass_kg column")
    if waypoints and route is None:
        raise EnvelopeError("waypoints=True needs a route")
    if not scenarios.index.is_unique:
        dup = scenarios.index[scenarios.index.duplicated()].unique()[:5].tolist()
        raise EnvelopeError(f"the scenarios' index labels must be unique (histories and "
                            f"waypoints are keyed by them); repeated: {dup}")
    if not scenarios.columns.is_unique:
        dup = scenarios.columns[scenarios.columns.duplicated()].unique().tolist()
        raise EnvelopeError(f"scenario columns must be unique; repeated: {dup}")
    steps = step_options(integrator, climb_step_ft, accel_step_s, cruise_step_nmi, residual_roc_fpm)
    if strategy is not None and not isinstance(strategy, str):
        raise EnvelopeError(f"strategy must be a strategy name, got {type(strategy).__name__}")
    if strategy is not None:
        if "strategy" in scenarios:
            raise EnvelopeError("give the strategy once: the keyword or the strategy column")
        scenarios = scenarios.assign(strategy=str(strategy))
    frame, wind_model = prepare_scenarios(scenarios, route, wind)
    columns, run = _run(model, frame, steps, histories=histories, route=route,
                        wind=wind_model, descent=_descent_flag(descent))
    summary = pd.DataFrame(columns, index=frame.index)
    out: list[Any] = [summary]
    if histories:
        out.append(_history(run, frame.index))
    if waypoints:
        assert route is not None
        out.append(_waypoints(route, run, np.arange(len(frame)), frame.index))
    return out[0] if len(out) == 1 else tuple(out)
