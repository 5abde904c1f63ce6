"""The inputs of a flight run: the node model of an aircraft or a database, the step options
and their bounds, the scenarios' wind and route columns, and their checks."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from perfbox import coerce
from perfbox.aircraft.envelope import OperatingEnvelope
from perfbox.aircraft.model import load_aircraft
from perfbox.errors import EnvelopeError
from perfbox.flight.inputs import (
    PROFILE_FIELDS,
    SCENARIO_DEFAULTS,
    FlightProfile,
    envelope_errors,
    flag_rows,
    profile_arrays,
    real_column,
    scenario_arrays,
)
from perfbox.flight.model import NodeModel, TrimModel
from perfbox.flight.route import Route
from perfbox.flight.sequence import Guard, Steps
from perfbox.flight.sweep import Integrator
from perfbox.flight.wind import Wind, WindModel
from perfbox.trim import twist as strat
from perfbox.units import FPM, FT, KT, NMI

if TYPE_CHECKING:
    from perfbox.aircraft.model import Aircraft


FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

@dataclass(frozen=True)
class FlightModel:
    """What a flight is computed with: the trim model of an aircraft, or a database."""

    aircraft: Aircraft | None
    nodes: NodeModel
    limits: OperatingEnvelope
    guard: Guard
    has_winglet: bool


AIRCRAFT_ATTRIBUTES = ("airframe", "aero", "engine", "envelope")
"""What a flight reads of an aircraft (a database has ``trim_nodes`` and ``envelope``)."""


def flight_model(source: Any) -> FlightModel:
    if isinstance(source, str):
        source = load_aircraft(source)
    is_database = hasattr(source, "trim_nodes") and hasattr(source, "envelope")
    if not is_database and not all(hasattr(source, a) for a in AIRCRAFT_ATTRIBUTES):
        raise EnvelopeError("aircraft must be an Aircraft, the name of a built-in one or an "
                            f"APDB, got {type(source).__name__}")
    if is_database:
        lim = source.envelope
        guard = Guard(vmo=lim.vmo_kt * KT, mmo=lim.mmo, ceiling=lim.altitude_max_ft * FT,
                      mass_min=lim.mass_min_kg, fuel_capacity=None)
        return FlightModel(aircraft=None, nodes=source, limits=lim, guard=guard, has_winglet=False)
    af, env = source.airframe, source.envelope
    guard = Guard(vmo=env.vmo_kt * KT, mmo=env.mmo, ceiling=env.altitude_max_ft * FT,
                  mass_min=max(env.mass_min_kg, af.oew_kg or 0.0),
                  fuel_capacity=af.fuel_capacity_kg)
    return FlightModel(aircraft=source, nodes=TrimModel(source), limits=env,
                  guard=guard, has_winglet=source.aero.winglet is not None)


STEP_BOUNDS = {"climb_step_ft": (10.0, 5000.0), "accel_step_s": (0.1, 30.0),
               "cruise_step_nmi": (0.1, 500.0), "residual_roc_fpm": (1.0, 5000.0)}
"""Allowed ranges of the step options [ft], [s], [NM], [ft/min]."""
ACCEL_RATE_KT_PER_S = 1.0
"""Nominal acceleration [kt/s] that turns ``accel_step_s`` into the CAS spacing of an
acceleration's grid (2 s: nodes every 2 kt)."""
DVDT_BOUNDS_KT_PER_S = (0.1, 10.0)
"""Allowed range of ``accel_dvdt_kt_per_s`` [kt/s]."""


def step_options(integrator: str, climb_step_ft: float, accel_step_s: float,
           cruise_step_nmi: float, residual_roc_fpm: float) -> Steps:
    values = {"climb_step_ft": climb_step_ft, "accel_step_s": accel_step_s,
              "cruise_step_nmi": cruise_step_nmi, "residual_roc_fpm": residual_roc_fpm}
    units = {"climb_step_ft": "ft", "accel_step_s": "s", "cruise_step_nmi": "NM",
             "residual_roc_fpm": "ft/min"}
    checked = {name: coerce.real_scalar(name, value, low=STEP_BOUNDS[name][0],
                                        high=STEP_BOUNDS[name][1], unit=units[name])
               for name, value in values.items()}
    climb_step_ft, accel_step_s, cruise_step_nmi, residual_roc_fpm = checked.values()
    scheme = Integrator(coerce.choice("integrator", integrator, [i.value for i in Integrator]))
    return Steps(climb=climb_step_ft * FT, accel=accel_step_s * ACCEL_RATE_KT_PER_S * KT,
                 level=cruise_step_nmi * NMI, integrator=scheme,
                 residual_roc=residual_roc_fpm * FPM)


WIND_COLUMNS = ("wind_tail_kt", "wind_gradient_kt_per_ft", "wind_cross_kt")


def prepare_scenarios(frame: pd.DataFrame, route: Route | None, wind: WindModel | None
             ) -> tuple[pd.DataFrame, WindModel | None]:
    """Check the scenario columns; fold in the route, a linear wind and a CI in kg/h."""
    allowed = {*PROFILE_FIELDS, *SCENARIO_DEFAULTS, "cost_index_kg_h"}
    unknown = set(frame.columns) - allowed
    if unknown:
        raise EnvelopeError(f"unknown scenario columns {sorted(unknown)}; expected profile fields "
                            f"{PROFILE_FIELDS}, {tuple(SCENARIO_DEFAULTS)} or cost_index_kg_h")
    frame = frame.copy()
    if "cost_index_kg_h" in frame:
        if "cost_index_kg_min" in frame:
            raise EnvelopeError("give the cost index once: cost_index_kg_min or cost_index_kg_h")
        # a cell that is not a real number becomes NaN: refused as not finite, by row
        ci_h, _, _ = real_column("cost_index_kg_h", frame.pop("cost_index_kg_h").to_numpy())
        frame["cost_index_kg_min"] = ci_h / 60.0
    if route is not None and not isinstance(route, Route):
        raise EnvelopeError(f"route must be a perfbox.flight.route.Route, got "
                            f"{type(route).__name__}")
    if route is not None:
        given = (pd.to_numeric(frame["total_distance_km"], errors="coerce").notna()
                 if "total_distance_km" in frame else pd.Series(False, index=frame.index))
        if given.any():
            raise EnvelopeError("total_distance_km is set by the route (its length "
                                f"{route.length_km:.3f} km); leave it out")
        frame["total_distance_km"] = route.length_km
    if wind is None:
        return frame, None
    if not isinstance(wind, WindModel):
        raise EnvelopeError(f"wind must be a perfbox.flight.wind model, got {type(wind).__name__}")
    columns = [c for c in WIND_COLUMNS if c in frame]
    if columns:
        raise EnvelopeError(f"give the wind once: as the model or as the columns {columns}")
    if isinstance(wind, Wind):  # linear: per-scenario columns, the fast path
        frame["wind_tail_kt"] = wind.tail_kt
        frame["wind_gradient_kt_per_ft"] = wind.gradient_kt_per_ft
        frame["wind_cross_kt"] = wind.cross_kt
        return frame, None
    if wind.needs_course and route is None:
        raise EnvelopeError("a wind given as a vector needs a route to resolve it against the "
                            "track's course")
    return frame, wind


def input_errors(model: FlightModel, frame: pd.DataFrame,
                 profiles: Sequence[FlightProfile] | None = None
                 ) -> tuple[dict, dict, Any, IntArray]:
    """The profile and scenario arrays of ``frame``, the message of each row that cannot
    be flown ('' if fine) and the strategy codes; ``profiles``: the frame's profile
    columns as the profiles they were made of (read from them, faster than from the
    frame's columns, the same arrays)."""
    p = profile_arrays(frame if profiles is None else profiles)
    s = scenario_arrays(frame)
    msg = envelope_errors(model.limits, p, s)
    try:
        codes = strat.strategy_codes(s["strategy"]) if len(frame) else np.zeros(0, np.intp)
    except ValueError:
        codes = np.zeros(len(frame), dtype=np.intp)
        for r, name in enumerate(s["strategy"]):
            try:
                codes[r] = strat.strategy_codes(name)[0]
            except ValueError as exc:
                msg[r] = msg[r] or str(exc)
    if not model.has_winglet:
        what = "an aircraft with a winglet model" if model.aircraft is not None else (
            "the trim model, not a database")
        flag_rows(msg, codes != strat.FIXED_CODE,
                  f"strategy needs {what}; only 'fixed' is possible")
    return p, s, msg, codes
