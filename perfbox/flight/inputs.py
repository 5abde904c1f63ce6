"""The inputs of a flight: the standard profile, the scenario columns, and their checks.

:class:`FlightProfile` is one profile; a scenario table (a DataFrame, one row
per scenario) holds profile fields and :data:`SCENARIO_DEFAULTS`' columns.
:func:`profile_arrays` and :func:`scenario_arrays` turn either into arrays,
and :func:`profile_errors` / :func:`envelope_errors` give, per row, the reason
it cannot be flown ('' if it can), naming the field, the value and the limit.
The limits are an operating envelope, of an aircraft or of a database
(:class:`~perfbox.aircraft.envelope.OperatingEnvelope`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from perfbox import coerce
from perfbox.aircraft.envelope import OperatingEnvelope
from perfbox.errors import EnvelopeError
from perfbox.trim import twist as strat

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class FlightProfile:
    """The standard climb–cruise profile (see the module docstring).

    Parameters
    ----------
    start_alt_ft, accel_alt_ft, cruise_alt_ft : float
        Start of the climb, acceleration altitude and cruise level [ft].
    cas1_kt, cas2_kt : float
        Climb CAS below and above the acceleration altitude [kt].
    mach : float
        Climb Mach above the crossover and cruise Mach.
    accel_vs_fpm : float
        Vertical speed held while accelerating [ft/min].
    accel_dvdt_kt_per_s : float or None
        If given, accelerate at this true-airspeed rate instead [kt/s].
    cruise_distance_km : float
        Ground distance of the cruise [km].
    total_distance_km : float or None
        If given, the cruise ends where the ground distance from the origin
        reaches it (``cruise_distance_km`` is then ignored).
    step_climbs : sequence of (float, float)
        (ground distance from the origin [km], new cruise level [ft]).
    destination_elevation_ft : float or None
        Elevation of the destination [ft]: if given, the flight descends to it
        (:mod:`perfbox.flight.tod`) and the cruise ends at the top of descent.
    descent_cas_kt, descent_cas1_kt : float
        Idle-descent CAS below the crossover with the cruise Mach, and below the
        deceleration altitude [kt].
    descent_decel_alt_ft : float
        Altitude where the deceleration to ``descent_cas1_kt`` ends [ft].
    descent_decel_vs_fpm : float
        Vertical speed held in that deceleration [ft/min] (0: level; < 0: descending).
    approach_alt_agl_ft : float
        Height above the destination of the approach [ft]: where the descent ends,
        or, with the aircraft's configuration data, where it decelerates to the
        approach speed before the final approach.
    approach_path_deg : float
        Final approach path angle below the horizontal [deg] (air-relative).
    """

    start_alt_ft: float = 5000.0
    cas1_kt: float = 250.0
    accel_alt_ft: float = 10000.0
    cas2_kt: float = 290.0
    mach: float = 0.77
    cruise_alt_ft: float = 35000.0
    accel_vs_fpm: float = 1000.0
    accel_dvdt_kt_per_s: float | None = None
    cruise_distance_km: float = 0.0
    total_distance_km: float | None = None
    step_climbs: tuple[tuple[float, float], ...] = ()
    destination_elevation_ft: float | None = None
    descent_cas_kt: float = 290.0
    descent_cas1_kt: float = 250.0
    descent_decel_alt_ft: float = 10000.0
    descent_decel_vs_fpm: float = 0.0
    approach_alt_agl_ft: float = 1500.0
    approach_path_deg: float = 3.0

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "step_climbs":
                continue
            value = getattr(self, f.name)
            if value is None and f.default is None:
                continue
            object.__setattr__(self, f.name, coerce.real_scalar(f.name, value))
        steps, message = step_climbs_tuple(self.step_climbs)
        if message:
            raise EnvelopeError(message)
        object.__setattr__(self, "step_climbs", steps)
        message = profile_errors(profile_arrays([self]))[0]
        if message:
            raise EnvelopeError(message)


# ------------------------------------------------------------- validation
PROFILE_FIELDS = tuple(f.name for f in fields(FlightProfile))
MAX_DISTANCE_KM = 20000.0
"""Longest cruise_distance_km / total_distance_km [km]: half the Earth's circumference,
the longest great-circle distance (and far beyond any CRJ700's range); it bounds the
nodes of a cruise (at most 108,000 at the smallest 0.1 NM step)."""
MAX_STEP_CLIMBS = 20
"""Most step climbs in one profile."""


def step_climbs_tuple(value: Any) -> tuple[tuple[tuple[float, float], ...], str]:
    """``step_climbs`` as a tuple of (distance_km, altitude_ft) floats, and '' or why not.

    ``None`` (and a missing table cell) is no step climb; anything else must be a
    sequence of at most :data:`MAX_STEP_CLIMBS` pairs of finite real numbers.
    """
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return (), ""
    rule = "step_climbs must be a sequence of (distance_km, altitude_ft) pairs of finite numbers"
    if isinstance(value, str | bytes | dict) or not isinstance(value, Sequence | np.ndarray):
        return (), f"{rule}, got {type(value).__name__}"
    if len(value) > MAX_STEP_CLIMBS:
        return (), f"step_climbs has {len(value)} entries; at most {MAX_STEP_CLIMBS} allowed"
    out = []
    for k, pair in enumerate(value):
        if isinstance(pair, str | bytes) or not isinstance(pair, Sequence | np.ndarray) \
                or len(pair) != 2:
            return (), f"{rule}; entry {k} is {pair!r}"
        parsed = [coerce.real_element(v) for v in pair]
        numbers = [v for v, _ in parsed]
        if any(why for _, why in parsed) or not all(np.isfinite(numbers)):
            return (), f"{rule}; entry {k} is {tuple(pair)!r}"
        out.append((numbers[0], numbers[1]))
    return tuple(out), ""


def real_column(name: str, values: Any) -> tuple[FloatArray, npt.NDArray[np.bool_],
                                                   npt.NDArray[np.object_]]:
    """A table column as floats: (values, given, messages).

    Missing cells (None, NaN) are NaN and not given; a cell that is not a real
    number (a string, a complex, a list, a bool) is NaN with the message naming
    the column and the cell.
    """
    if isinstance(values, pd.Series) and isinstance(values.dtype, np.dtype):
        values = values.to_numpy()  # the same array, at a fraction of np.asarray's cost
    kind = getattr(values, "dtype", np.dtype(object)).kind
    if kind in "iuf":  # a numeric column: no cell to inspect
        floats = np.asarray(values, dtype=float)
        return floats, ~np.isnan(floats), np.full(floats.size, "", dtype=object)
    cells = list(values)
    if all(type(v) is float for v in cells):  # (checked floats, as a FlightProfile holds)
        floats = np.array(cells, dtype=float)
        return floats, ~np.isnan(floats), np.full(floats.size, "", dtype=object)
    parsed = [coerce.real_element(v) for v in cells]
    floats = np.array([v for v, _ in parsed], dtype=float)
    messages = np.array([f"{name} {why}" if why else "" for _, why in parsed], dtype=object)
    given = np.array([not (v is None or (isinstance(v, float | np.floating) and np.isnan(v)))
                      for v in cells], dtype=bool)
    return floats, given, messages


def profile_arrays(profiles: Sequence[FlightProfile] | pd.DataFrame) -> dict[str, Any]:
    if isinstance(profiles, pd.DataFrame):
        frame = profiles
        n = len(frame)
        defaults = FlightProfile.__dataclass_fields__

        def column(name: str) -> Any:
            if name in frame:
                return list(frame[name]) if name == "step_climbs" else frame[name].to_numpy()
            if name == "step_climbs":
                return [()] * n
            default = defaults[name].default
            return np.full(n, default, dtype=object if default is None else float)

        data = {name: column(name) for name in PROFILE_FIELDS}
    else:
        data = {name: [getattr(p, name) for p in profiles] for name in PROFILE_FIELDS}
    out: dict[str, Any] = {}
    n = len(data["step_climbs"])
    messages = np.full(n, "", dtype=object)
    for name in PROFILE_FIELDS:
        if name == "step_climbs":
            continue
        out[name], out[name + "_given"], why = real_column(name, data[name])
        flag_rows(messages, why != "", why)
    steps = []
    for r, value in enumerate(data["step_climbs"]):
        parsed, why = step_climbs_tuple(value)
        steps.append(parsed)
        if why and not messages[r]:
            messages[r] = why
    out["input_errors"] = messages
    width = max((len(s) for s in steps), default=0)
    table = np.full((len(steps), width, 2), np.nan)
    for r, s in enumerate(steps):
        for c, (d, a) in enumerate(s):
            table[r, c] = (d, a)
    out["step_climbs"] = table
    return out


def flag_rows(messages: npt.NDArray[np.object_], bad: npt.NDArray[np.bool_], text: Any) -> None:
    """Give the rows ``bad`` that have no message yet the message ``text``: one for all,
    one per row, or a function of the rows' mask that makes theirs (:func:`_fmt`)."""
    if not np.count_nonzero(bad):  # (np.any's dispatch costs more than the test)
        return
    fill = bad & (messages == "")
    if np.count_nonzero(fill):
        if callable(text):
            messages[fill] = text(fill)
            return
        texts = np.broadcast_to(np.asarray(text, dtype=object), messages.shape)
        messages[fill] = texts[fill]


def _fmt(name: str, values: FloatArray, rule: str) -> Callable[[npt.NDArray[np.bool_]],
                                                               npt.NDArray[np.object_]]:
    """The messages ``"name = value rule"`` of the rows a mask selects, formatted only
    for them (:func:`flag_rows`)."""
    return lambda rows: np.array([f"{name} = {v:.6g} {rule}" for v in values[rows]],
                                 dtype=object)


def profile_errors(p: dict[str, Any]) -> npt.NDArray[np.object_]:
    """Messages of the profile rows that are impossible in themselves ('' if fine)."""
    n = p["mach"].size
    msg = np.full(n, "", dtype=object)
    if "input_errors" in p:
        flag_rows(msg, p["input_errors"] != "", p["input_errors"])
    required = ("start_alt_ft", "cas1_kt", "accel_alt_ft", "cas2_kt", "mach", "cruise_alt_ft",
                "accel_vs_fpm", "cruise_distance_km")
    for name in required:
        flag_rows(msg, ~np.isfinite(p[name]), f"{name} must be a finite number")
    for name in ("cas1_kt", "cas2_kt", "mach"):
        flag_rows(msg, p[name] <= 0.0, _fmt(name, p[name], "must be positive"))
    flag_rows(msg, p["start_alt_ft"] < 0.0,
              _fmt("start_alt_ft", p["start_alt_ft"], "must not be negative"))
    flag_rows(msg, p["accel_alt_ft"] < p["start_alt_ft"],
              _fmt("accel_alt_ft", p["accel_alt_ft"], "is below start_alt_ft"))
    flag_rows(msg, p["cruise_alt_ft"] < p["accel_alt_ft"],
              _fmt("cruise_alt_ft", p["cruise_alt_ft"], "is below the acceleration altitude "
                   "accel_alt_ft"))
    flag_rows(msg, p["cas2_kt"] < p["cas1_kt"],
              _fmt("cas2_kt", p["cas2_kt"], "is below cas1_kt (no deceleration in a climb)"))
    flag_rows(msg, p["accel_vs_fpm"] < 0.0,
              _fmt("accel_vs_fpm", p["accel_vs_fpm"], "must not be negative"))
    dvdt = p["accel_dvdt_kt_per_s"]
    flag_rows(msg, p["accel_dvdt_kt_per_s_given"] & ~np.isfinite(dvdt),
              "accel_dvdt_kt_per_s must be a finite number")
    flag_rows(msg, p["accel_dvdt_kt_per_s_given"] & ~(dvdt > 0.0),
              _fmt("accel_dvdt_kt_per_s", dvdt, "must be positive"))
    flag_rows(msg, p["cruise_distance_km"] < 0.0,
              _fmt("cruise_distance_km", p["cruise_distance_km"], "must not be negative"))
    total = p["total_distance_km"]
    flag_rows(msg, p["total_distance_km_given"] & ~np.isfinite(total),
              _fmt("total_distance_km", total, "must be a finite number"))
    flag_rows(msg, p["total_distance_km_given"] & ~(total > 0.0),
              _fmt("total_distance_km", total, "must be positive"))
    for name in ("cruise_distance_km", "total_distance_km"):
        flag_rows(msg, p[name] > MAX_DISTANCE_KM,
                  _fmt(name, p[name], f"km is beyond the longest allowed, {MAX_DISTANCE_KM:g} km "
                       "(half the Earth's circumference)"))
    for name in ("descent_cas_kt", "descent_cas1_kt", "descent_decel_alt_ft",
                 "descent_decel_vs_fpm", "approach_alt_agl_ft", "approach_path_deg"):
        flag_rows(msg, ~np.isfinite(p[name]), f"{name} must be a finite number")
    for name in ("descent_cas_kt", "descent_cas1_kt"):
        flag_rows(msg, p[name] <= 0.0, _fmt(name, p[name], "must be positive"))
    flag_rows(msg, p["descent_cas_kt"] < p["descent_cas1_kt"],
              _fmt("descent_cas_kt", p["descent_cas_kt"], "is below descent_cas1_kt"))
    flag_rows(msg, p["descent_decel_vs_fpm"] > 0.0,
              _fmt("descent_decel_vs_fpm", p["descent_decel_vs_fpm"], "must not be positive"))
    flag_rows(msg, ~((p["approach_path_deg"] >= 1.0) & (p["approach_path_deg"] <= 6.0)),
              _fmt("approach_path_deg", p["approach_path_deg"], "deg is outside [1, 6] deg"))
    flag_rows(msg, p["approach_alt_agl_ft"] < 0.0,
              _fmt("approach_alt_agl_ft", p["approach_alt_agl_ft"], "must not be negative"))
    elevation = p["destination_elevation_ft"]
    given = p["destination_elevation_ft_given"]
    flag_rows(msg, given & ~np.isfinite(elevation),
              "destination_elevation_ft must be a finite number")
    top = elevation + p["approach_alt_agl_ft"]
    flag_rows(msg, given & (top >= p["cruise_alt_ft"]),
              _fmt("destination_elevation_ft", elevation, "plus approach_alt_agl_ft is not "
                   "below cruise_alt_ft"))
    steps = p["step_climbs"]
    if steps.shape[1]:
        d, a = steps[..., 0], steps[..., 1]
        prev_a = np.concatenate((p["cruise_alt_ft"][:, None], a[:, :-1]), axis=1)
        prev_d = np.concatenate((np.zeros((n, 1)), d[:, :-1]), axis=1)
        given = np.isfinite(d)
        bad = np.any(given & ((a <= prev_a) | (d <= prev_d)), axis=1)
        flag_rows(msg, bad, "step_climbs must climb to ever higher levels at increasing distances")
    return msg


def envelope_errors(envelope: OperatingEnvelope, p: dict[str, Any], s: dict[str, FloatArray]
                    ) -> npt.NDArray[np.object_]:
    """Messages of the rows outside an operating envelope ('' if fine).

    The profile's own rules first (:func:`profile_errors`), then every speed,
    altitude, mass, CG, ΔISA and wind against the envelope's one validator.
    """
    msg = profile_errors(p)
    if "input_errors" in s:  # a cell that is not a real number, named before its range
        flag_rows(msg, s["input_errors"] != "", s["input_errors"])
    checks = (("cas1_kt", p, "cas_kt"), ("cas2_kt", p, "cas_kt"), ("mach", p, "mach"),
              ("start_alt_ft", p, "altitude_ft"), ("accel_alt_ft", p, "altitude_ft"),
              ("cruise_alt_ft", p, "altitude_ft"), ("descent_cas_kt", p, "cas_kt"),
              ("descent_cas1_kt", p, "cas_kt"), ("mass_kg", s, "mass_kg"),
              ("cg_pct_mac", s, "cg_pct_mac"), ("isa_dev_K", s, "isa_dev_K"),
              ("wind_tail_kt", s, "wind_kt"), ("wind_cross_kt", s, "wind_kt"),
              ("wind_gradient_kt_per_ft", s, "wind_gradient_kt_per_ft"))
    for name, source, quantity in checks:
        if envelope.bound(quantity).contains(source[name]).all():
            continue  # (the messages are made only for a column with a value outside)
        reasons = envelope.violations(name, source[name], quantity)
        flag_rows(msg, reasons != "", reasons)
    levels = p["step_climbs"][..., 1]
    if levels.shape[1]:
        given = np.isfinite(p["step_climbs"][..., 0])
        reasons = np.where(given, envelope.violations("step_climbs level", levels,
                                                      "altitude_ft"), "")
        first = np.array([next((r for r in row if r), "") for row in reasons], dtype=object)
        flag_rows(msg, first != "", first)
    ci = s["cost_index_kg_min"]
    flag_rows(msg, ~np.isfinite(ci), _fmt("cost_index_kg_min", ci, "must be a finite number"))
    flag_rows(msg, ~(ci >= 0.0), _fmt("cost_index_kg_min", ci, "must not be negative"))
    rate = s["twist_rate_deg_per_s"]
    flag_rows(msg, ~(rate > 0.0), _fmt("twist_rate_deg_per_s", rate,
                                       "must be positive (inf: no limit)"))
    low, high = s["twist_min_deg"], s["twist_max_deg"]
    flag_rows(msg, np.isnan(low) | np.isnan(high) | ~(low <= high),
              _fmt("twist_min_deg", low, "must not be NaN nor above twist_max_deg"))
    tau = s["pilot_delay_s"]
    flag_rows(msg, ~((tau >= 0.0) & (tau <= MAX_DELAY_S)),
              _fmt("pilot_delay_s", tau, f"s is outside [0, {MAX_DELAY_S:g}] s"))
    return msg


MAX_DELAY_S = 120.0
"""Longest pilot response delay accepted [s] (a response, not a hold)."""


SCENARIO_DEFAULTS: dict[str, Any] = {
    "mass_kg": np.nan,
    "isa_dev_K": 0.0,
    "cg_pct_mac": 25.0,
    "strategy": strat.Strategy.FIXED.value,
    "cost_index_kg_min": 0.0,
    "wind_tail_kt": 0.0,
    "wind_gradient_kt_per_ft": 0.0,
    "wind_cross_kt": 0.0,
    "twist_rate_deg_per_s": np.inf,
    "twist_min_deg": -np.inf,
    "twist_max_deg": np.inf,
    "pilot_delay_s": 0.0,
}
"""Scenario columns beside the profile fields, and their defaults (the twist actuator's
rate and travel limits: none by default, the data's twist range being the only limit; the
pilot's response delay on arrival, :mod:`perfbox.flight.delay`: none)."""
TWIST_LIMIT_INPUTS = ("twist_rate_deg_per_s", "twist_min_deg", "twist_max_deg")
"""The scenario columns of the twist actuator (:mod:`perfbox.flight.actuator`)."""


def scenario_arrays(frame: pd.DataFrame) -> dict[str, Any]:
    """The scenario columns as arrays (``input_errors``: per row, a cell that is not a
    real number, or '')."""
    n = len(frame)
    out: dict[str, Any] = {}
    messages = np.full(n, "", dtype=object)
    for name, default in SCENARIO_DEFAULTS.items():
        if name == "strategy":
            out[name] = (frame[name].astype(str).to_numpy() if name in frame
                         else np.full(n, default, dtype=object))
            continue
        if name not in frame:
            out[name] = np.full(n, default, dtype=float)
            continue
        out[name], given, why = real_column(name, frame[name])
        if name in TWIST_LIMIT_INPUTS:  # a missing cell: no limit
            out[name] = np.where(given, out[name], default)
        flag_rows(messages, why != "", why)
    out["input_errors"] = messages
    return out


