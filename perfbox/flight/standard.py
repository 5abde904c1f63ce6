"""The standard climb–cruise profile flown segment by segment (see perfbox.flight.profile)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox.flight.approach import configurations
from perfbox.flight.segments import SPEED_TOLERANCE
from perfbox.flight.sequence import Sequence, accel, climb, level
from perfbox.flight.tod import DescentPlan, DescentRecord, cruise_cut, fly_descent
from perfbox.units import FPM, FT, KT

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


def _climb_phase(seq: Sequence) -> None:
    p, f, st = seq.p, seq.flights, seq.steps
    cas_s0 = lambda i: f.cas[i]  # noqa: E731 - the start variable of an acceleration
    h_s0 = lambda i: f.h[i]  # noqa: E731
    seq.fly(lambda i: climb("climb_cas1", False, p["cas1_kt"][i] * KT, p["accel_alt_ft"][i] * FT,
                            st), h_s0, f.running())
    run = f.running()
    by_dvdt = p["accel_dvdt_kt_per_s_given"][run]
    for mask, law in ((~by_dvdt, False), (by_dvdt, True)):
        seq.fly(lambda i, law=law: accel(
            "accel", p["cas2_kt"][i] * KT, p["accel_vs_fpm"][i] * FPM,
            np.nan_to_num(p["accel_dvdt_kt_per_s"][i]) * KT, law, st), cas_s0, run[mask])
    run = f.running()
    high = f.h[run] > p["cruise_alt_ft"][run] * FT + 1.0 * FT
    if np.any(high):
        bad = run[high]
        f.fail(bad, "failed", np.array([
            f"the acceleration to cas2_kt = {p['cas2_kt'][i]:g} kt at accel_vs_fpm = "
            f"{p['accel_vs_fpm'][i]:g} ft/min ends at {f.h[i] / FT:.0f} ft, above "
            f"cruise_alt_ft = {p['cruise_alt_ft'][i]:g} ft" for i in bad], dtype=object))
    seq.fly(lambda i: climb("climb_cas2", False, p["cas2_kt"][i] * KT,
                            np.minimum(seq.crossover[i], p["cruise_alt_ft"][i] * FT), st),
            h_s0, f.running())
    seq.fly(lambda i: climb("climb_mach", True, p["mach"][i], p["cruise_alt_ft"][i] * FT, st),
            h_s0, f.running())
    run = f.running()
    if not seq.scenarios.twist_limited:
        # a climb that ended at the cruise Mach has no acceleration to fly: its one node is
        # the cruise's first, which the cruise trims and records (a twist actuator limit
        # carries the twist from node to node: there every scenario flies it)
        target = atm.mach_to_cas_array(p["mach"][run], f.h[run], seq.scenarios.isa_dev[run])
        run = run[target > f.cas[run] + SPEED_TOLERANCE]
    seq.fly(lambda i: accel("accel_level", atm.mach_to_cas_array(
        p["mach"][i], f.h[i], seq.scenarios.isa_dev[i]), np.zeros(i.size), np.zeros(i.size),
        False, st), cas_s0, run)


def _enter_cruise(seq: Sequence) -> FloatArray:
    """Record the top of climb; return each scenario's cruise end [m]."""
    p, f = seq.p, seq.flights
    for key, arr in (("t", f.t), ("x", f.x), ("fuel", f.fuel), ("h", f.h)):
        seq.flights.toc[key][:] = arr
    total = p["total_distance_km"] * 1000.0
    by_total = p["total_distance_km_given"]
    end = np.where(by_total, total, f.x + p["cruise_distance_km"] * 1000.0)
    short = by_total & (total < f.x) & (f.status == "running")
    if np.any(short):
        f.fail(np.flatnonzero(short), "failed", "total_distance_km is shorter than the climb")
    return end


def fly_profile(seq: Sequence) -> None:
    """Fly every running scenario of ``seq`` through the whole standard profile.

    The scenarios with ``p["descends"]`` set also descend to their destination
    (:mod:`perfbox.flight.tod`): their cruise stops short of any top of descent, and
    the descent phase flies the rest of it and the descent.
    """
    p, f, st = seq.p, seq.flights, seq.steps
    _climb_phase(seq)
    end = _enter_cruise(seq)
    descends = p.get("descends")
    stop, plan = end, None
    if descends is not None and np.any(descends):
        approach = configurations(seq) is not None
        plan = DescentPlan.from_profile(p, p["destination_elevation_ft"], approach)
        faf = p.get("faf")  # (ground distance [m], altitude [ft]) of a final-approach fix
        if faf is not None and approach:  # the approach altitude; the fix is a constraint
            plan = replace(plan, faf=np.where(descends, faf[1] * FT, plan.faf))
        elif faf is not None:  # no approach to fly: the descent ends at the fix
            end = np.where(descends, faf[0], end)
            plan = replace(plan, bottom=np.where(descends, faf[1] * FT, plan.bottom))
        steps_ft = p["step_climbs"][..., 1]
        top_ft = p["cruise_alt_ft"].copy()
        if steps_ft.shape[1]:
            top_ft = np.fmax(top_ft, np.nanmax(np.where(np.isfinite(steps_ft), steps_ft,
                                                        -np.inf), axis=1))
        stop = np.where(descends, cruise_cut(seq, end, top_ft, plan), end)
        seq.descent = DescentRecord.empty(f.t.size, p.get("vnav"))
    marks = None if seq.passages is None else seq.passages.distance
    x_s0 = lambda i: f.x[i]  # noqa: E731
    steps = p["step_climbs"]
    for k in range(steps.shape[1]):
        seq.fly(lambda i, k=k: level("cruise", p["mach"][i], np.minimum(
            stop[i], np.where(np.isfinite(steps[i, k, 0]), steps[i, k, 0] * 1000.0, np.inf)),
            st, marks), x_s0, f.running())
        run = f.running()
        run = run[np.isfinite(steps[run, k, 1]) & (f.x[run] < stop[run] - 1e-6)]
        seq.fly(lambda i, k=k: climb("step_climb", True, p["mach"][i], steps[i, k, 1] * FT, st),
                lambda i: f.h[i], run)
    seq.fly(lambda i: level("cruise", p["mach"][i], stop[i], st, marks), x_s0, f.running())
    if plan is not None:
        fly_descent(seq, end, np.flatnonzero(descends), plan, seq.descent)
    run = f.running()
    f.status[run] = "ok"


def summary(seq: Sequence) -> dict[str, Any]:
    """The summary columns of every scenario (without the cost), in their order.

    When the batch descends, the descent columns (:data:`DESCENT_COLUMNS`) follow
    and the cruise runs from the TOC to the TOD (NaN for a scenario that does not
    descend or stopped before its TOD).
    """
    f = seq.flights
    toc = f.toc
    stopped = np.isnan(toc["t"])
    for key, arr in (("t", f.t), ("x", f.x), ("fuel", f.fuel), ("h", f.h)):
        toc[key][stopped] = arr[stopped]
    cruise_end = {"t": f.t, "x": f.x, "fuel": f.fuel}
    rec = seq.descent
    if rec is not None:
        tod = rec.tod
        flown = np.isfinite(tod["t"])
        cruise_end = {k: np.where(flown, tod[k], v) for k, v in cruise_end.items()}
    data = {
        "climb_time_s": toc["t"], "climb_distance_km": toc["x"] / 1000.0,
        "climb_fuel_kg": toc["fuel"], "cruise_time_s": cruise_end["t"] - toc["t"],
        "cruise_distance_km": (cruise_end["x"] - toc["x"]) / 1000.0,
        "cruise_fuel_kg": cruise_end["fuel"] - toc["fuel"],
        "time_s": f.t.copy(), "distance_km": f.x / 1000.0, "fuel_kg": f.fuel.copy(),
        "crossover_alt_ft": seq.crossover / FT, "toc_alt_ft": toc["h"] / FT,
        "toc_distance_km": toc["x"] / 1000.0, "final_mass_kg": f.mass.copy(),
        "status": f.status.astype(str), "error": f.error.astype(str),
    }
    if rec is None:
        return data
    ok = (f.status == "ok") & np.isfinite(rec.tod["t"])
    nan = np.full(f.t.size, np.nan)
    extra = {
        "descent_time_s": np.where(ok, f.t - rec.tod["t"], nan),
        "descent_distance_km": np.where(ok, (f.x - rec.tod["x"]) / 1000.0, nan),
        "descent_fuel_kg": np.where(ok, f.fuel - rec.tod["fuel"], nan),
        "trip_time_s": np.where(ok, f.t, nan), "trip_fuel_kg": np.where(ok, f.fuel, nan),
        "tod_alt_ft": rec.tod["h"] / FT, "tod_distance_km": rec.tod["x"] / 1000.0,
    }
    # the descent columns after the cruise's, the trip's after the totals and the TOD's
    # after the TOC's: the frame built once in that order
    after = {"cruise_fuel_kg": ("descent_time_s", "descent_distance_km", "descent_fuel_kg"),
             "fuel_kg": ("trip_time_s", "trip_fuel_kg"),
             "toc_distance_km": ("tod_alt_ft", "tod_distance_km")}
    ordered: dict[str, Any] = {}
    for name, values in data.items():
        ordered[name] = values
        for extra_name in after.get(name, ()):
            ordered[extra_name] = extra[extra_name]
    return ordered


DESCENT_COLUMNS = ("descent_time_s", "descent_distance_km", "descent_fuel_kg", "trip_time_s",
                   "trip_fuel_kg", "tod_alt_ft", "tod_distance_km")
"""Summary columns added when a batch descends to a destination."""
