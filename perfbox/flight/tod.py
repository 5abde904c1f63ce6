"""The descent built backwards from the destination, and the top of descent (TOD).

An FMS builds its VNAV descent path from the bottom up. So does a flight here:
the descent's segments (:mod:`perfbox.flight.descent`) are swept from the end
of the descent — ``approach_alt_agl_ft`` above the destination's elevation, at
the destination's ground distance — up to the cruise level, in this order
(forward order reversed):

1. ``descent_low``: idle at ``descent_cas1_kt`` (250 kt) from the bottom up to
   ``descent_decel_alt_ft`` (10,000 ft), or to the cruise level if lower;
2. ``decel_10k``: the idle deceleration from ``descent_cas_kt`` to 250 kt that
   ends at 10,000 ft, level or at ``descent_decel_vs_fpm`` (< 0: descending);
3. ``descent_cas``: idle at ``descent_cas_kt`` up to the crossover altitude with
   the cruise Mach (or to the cruise level if lower);
4. ``descent_mach``: idle at the cruise Mach up to the cruise level;
5. ``decel_tod``: below the crossover, the level idle deceleration at the
   cruise level from the cruise Mach's CAS to ``descent_cas_kt``.

The TOD is the top of this path. Its distance from the destination depends on
the mass at the bottom, which depends on the fuel burned up to the TOD: the
landing mass is iterated (a fixed point, contraction ≈ 0.002 per iteration)
until the backward descent's mass at the TOD equals the cruise's mass there to
:data:`TOD_MASS_TOLERANCE` (relative): a coarse one-pass descent makes the first
guess, then two full descents usually meet the tolerance, each warm-started from
the one before (:class:`~perfbox.flight.descent.Seed`: the burn and the trims
along each segment). The cruise is flown up to a point safely
short of any TOD (``DESCENT_MARGIN_NM_PER_FT`` per foot of descent), and each
iteration flies only the last stretch of cruise from there to the TOD, so that
the cruise ends exactly where the descent begins: the same ground distance,
altitude and time by construction, the same mass to the tolerance.

``max_distance`` chooses the twist of the longest glide in the idle descents;
the other strategies fly the reference twist in descent.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox.flight import vnav
from perfbox.flight.approach import approach_backward
from perfbox.flight.descent import (
    Seed,
    decel,
    end_cas,
    forward,
    idle_descent,
    subset,
    warm_start,
)
from perfbox.flight.legs import Legs
from perfbox.flight.segments import NodeStates
from perfbox.flight.sequence import Sequence, level
from perfbox.flight.state import wind_at
from perfbox.flight.sweep import SweptSegment, sweep
from perfbox.flight.vnavpath import backward_constrained
from perfbox.trim import twist as strat
from perfbox.units import FPM, FT, KT, NMI

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

TOD_MASS_TOLERANCE = 5e-7
"""Relative mismatch of the cruise's and the descent's masses at the TOD at which the
iteration stops [-]."""
MAX_TOD_ITERATIONS = 10
"""Iterations of the landing mass after which a scenario fails."""
COARSE = 5.0
"""Step multiplier of the coarse descent that makes the first guess of the landing mass."""
COARSE_PASSES = 1
"""Picard passes of each segment of the coarse descent (an estimate, not converged)."""
DESCENT_MARGIN_NM_PER_FT = 5.0 / 1000.0
"""Ground distance [NM] per foot of descent kept between the end of the first cruise
sweep and the destination (an idle descent needs about 3 NM per 1,000 ft)."""
DESCENT_MARGIN_KM = 20.0
"""Distance [km] added to that margin."""
MARGIN_WIND_KT = 200.0
"""Tailwind [kt] at the cruise level that doubles the margin."""


@dataclass(frozen=True)
class DescentPlan:
    """The descent law of every scenario of a batch (SI, per scenario)."""

    bottom: FloatArray  # pressure altitude of the end of the descent [m]
    cas_low: FloatArray  # CAS below the deceleration altitude [m/s]
    cas: FloatArray  # descent CAS [m/s]
    decel_alt: FloatArray  # altitude where the deceleration to cas_low ends [m]
    decel_vs: FloatArray  # vertical speed in that deceleration [m/s]
    faf: FloatArray  # approach altitude [m] (the final approach begins there)
    glide_deg: FloatArray  # final approach path angle, positive down [deg]
    approach: bool = False  # fly the approach (the aircraft has configuration data)

    @classmethod
    def from_profile(cls, p: dict[str, Any], elevation_ft: FloatArray,
                     approach: bool = False) -> DescentPlan:
        faf = (elevation_ft + p["approach_alt_agl_ft"]) * FT
        return cls(bottom=elevation_ft * FT if approach else faf,
                   cas_low=p["descent_cas1_kt"] * KT, cas=p["descent_cas_kt"] * KT,
                   decel_alt=p["descent_decel_alt_ft"] * FT,
                   decel_vs=p["descent_decel_vs_fpm"] * FPM, faf=faf,
                   glide_deg=p["approach_path_deg"].astype(float), approach=approach)


@dataclass
class DescentRecord:
    """What the descent phase records per scenario of the batch (NaN where none)."""

    tod: dict[str, FloatArray]
    iterations: IntArray
    constraints: tuple[tuple[str, ...], Any, FloatArray] | None = None  # idents, vnav, [m]
    at_marks_ft: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    at_marks_kt: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))
    legs: Legs | None = None  # the flown descent segments' ends (perfbox.flight.delay)

    @classmethod
    def empty(cls, n: int, constraints: tuple[tuple[str, ...], Any, FloatArray] | None = None
              ) -> DescentRecord:
        k = 0 if constraints is None else constraints[2].size
        return cls(tod={key: np.full(n, np.nan) for key in ("t", "x", "fuel", "h", "mass")},
                   iterations=np.zeros(n, np.intp), constraints=constraints,
                   at_marks_ft=np.full((n, k), np.nan), at_marks_kt=np.full((n, k), np.nan),
                   legs=Legs.empty(n))


def cruise_cut(seq: Sequence, end: FloatArray, top_ft: FloatArray, plan: DescentPlan
               ) -> FloatArray:
    """Where the first cruise sweep of each scenario stops: short of any TOD [m].

    The margin grows with a tailwind at the cruise level (a descent's ground
    distance grows with it): by W/(200 kt).
    """
    drop_ft = np.maximum(top_ft - plan.bottom / FT, 0.0)
    n = seq.flights.t.size
    tail = wind_at(seq.scenarios, np.arange(n), top_ft * FT, end).tail
    factor = 1.0 + np.maximum(np.nan_to_num(tail), 0.0) / (MARGIN_WIND_KT * KT)
    margin = (DESCENT_MARGIN_NM_PER_FT * drop_ft * NMI * factor
              + DESCENT_MARGIN_KM * 1000.0)
    return np.maximum(end - margin, seq.flights.x)


def descent_scenarios(scenarios: Any) -> Any:
    """The batch's inputs with the descent's strategies: ``max_distance`` flies the
    longest glide (the twist of most ground distance per metre of altitude at idle);
    the other strategies fly the reference twist in descent."""
    keep = scenarios.strategy == strat.CODES[strat.Strategy.MAX_DISTANCE]
    return replace(scenarios, strategy=np.where(keep, scenarios.strategy, strat.FIXED_CODE
                                                ).astype(scenarios.strategy.dtype))


def backward(seq: Sequence, idx: IntArray, bottom: NodeStates, top: FloatArray,
             mach: FloatArray, plan: DescentPlan, vnav_marks: Any = None,
             tod_x: FloatArray | None = None, guess: list[Seed | None] | None = None
             ) -> tuple[list[SweptSegment | None], NodeStates, npt.NDArray[np.object_]]:
    """Sweep the descent of scenarios ``idx`` up from ``bottom`` to the cruise level ``top`` [m].

    With a route's constraints ``vnav_marks`` (idents, constraints, waypoint
    distances [m]) the path honours those between ``tod_x`` [m] and the bottom
    (:mod:`perfbox.flight.vnavpath`). ``guess``: the burnt mass along an earlier
    iteration's segments, in order (a warm start; the unconstrained path only).
    ``seq.steps.picard_passes`` caps each sweep's Picard passes (an estimate).
    Returns the swept segments (bottom-up; None for a segment of no extent in any
    row, not flown), the state at the top and per scenario the first failure ('' if
    none).
    """
    st = seq.steps
    scenarios = descent_scenarios(seq.scenarios)
    if vnav_marks is not None:
        assert tod_x is not None
        return backward_constrained(seq, scenarios, idx, bottom, top, mach, plan,
                                    vnav_marks[1], vnav_marks[2], tod_x)
    isa = scenarios.isa_dev[idx]
    cas_top = atm.mach_to_cas_array(mach, top, isa)
    low = np.minimum(plan.cas_low[idx], cas_top)
    high_cruise = top > plan.decel_alt[idx]
    xover = atm.crossover_altitude(plan.cas[idx], mach)
    swept: list[SweptSegment | None] = []
    reason = np.full(idx.size, "", dtype=object)
    state, cas = bottom, low
    seeds = iter(guess or [])
    if plan.approach:
        approach, state, cas, reason = approach_backward(
            seq, scenarios, idx, bottom, plan, low,
            None if guess is None else [next(seeds, None), next(seeds, None)])
        swept.extend(approach)

    def fly(segment: Any, s0: FloatArray, extra: int = 0) -> None:
        nonlocal state, cas
        most = None if st.picard_passes is None else st.picard_passes + extra
        warm = warm_start(segment, s0, state.x, next(seeds, None))
        grid = warm.get("grid")
        if grid is None:
            grid = warm["grid"] = segment.grid(s0, state.x)
        if grid.shape[1] == 1 or not np.any(np.diff(grid, axis=1) > 0.0):
            swept.append(None)  # no extent in any row (a deceleration from its end speed)
            return
        sw = sweep(segment, seq.model, scenarios, idx, state, s0, integrator=st.integrator,
                   **warm, max_passes=most)
        bad = (sw.stopped != "") & (reason == "")
        reason[bad] = sw.reason[bad]
        swept.append(sw)
        cas = end_cas(sw, cas)
        state = sw.end()

    fly(idle_descent("descent_low", False, low, np.minimum(plan.decel_alt[idx], top),
                     st.climb, st.altitude_nodes), state.h)
    start_cas = np.where(high_cruise, plan.cas[idx], np.maximum(cas_top, low))
    vs = np.where(high_cruise, plan.decel_vs[idx], 0.0)
    # a descending deceleration's altitudes come out of its first pass: an estimate takes
    # one pass more
    fly(decel("decel_10k", start_cas, vs, st.accel if not np.any(vs) else 0.5 * st.accel),
        cas, int(np.any(vs)))
    above = (state.h > top + 1.0 * FT) & (reason == "")
    reason[above] = [f"decel_10k: the deceleration at descent_decel_vs_fpm = {v / FPM:.6g} "
                     f"ft/min to {c / KT:.6g} kt would begin at {h / FT:.0f} ft, above the "
                     f"cruise level {t / FT:.0f} ft" for v, c, h, t in
                     zip(vs[above], start_cas[above], state.h[above], top[above], strict=True)]
    fly(idle_descent("descent_cas", False, plan.cas[idx], np.minimum(xover, top), st.climb,
                     st.altitude_nodes), state.h)
    fly(idle_descent("descent_mach", True, mach, top, st.climb, st.altitude_nodes), state.h)
    fly(decel("decel_tod", np.maximum(cas_top, cas), np.zeros(idx.size), st.accel), cas)
    return swept, state, reason


def fly_descent(seq: Sequence, end: FloatArray, idx: IntArray, plan: DescentPlan,
                record: DescentRecord) -> None:
    """Iterate the TOD of the running scenarios ``idx`` (each at its cruise cut point),
    then fly their last stretch of cruise and their descent to ``end`` [m]."""
    f, p = seq.flights, seq.p
    idx = idx[f.status[idx] == "running"]
    if idx.size == 0:
        return
    cut = NodeStates(t=f.t[idx], x=f.x[idx], mass=f.mass[idx], h=f.h[idx])
    mach = p["mach"][idx]
    # first guess of the landing mass: a coarse backward descent (5x the steps, no node on the
    # tables' altitudes, one Picard pass per segment: an estimate) at the cut point's mass,
    # and the cruise's mean burn per metre so far over the stretch left to its top; the
    # iteration corrects it
    flown = f.x[idx] - f.toc["x"][idx]
    burn = np.where(flown > 10e3, (f.mass0[idx] - f.toc["fuel"][idx] - f.mass[idx])
                    / np.maximum(flown, 1.0), 0.0)
    coarse = replace(seq, steps=replace(seq.steps, climb=COARSE * seq.steps.climb,
                                        accel=COARSE * seq.steps.accel, altitude_nodes=(),
                                        picard_passes=COARSE_PASSES))
    guess = NodeStates(t=np.zeros(idx.size), x=end[idx], mass=f.mass[idx], h=plan.bottom[idx])
    vn = record.constraints
    first, top, _ = backward(coarse, idx, guess, cut.h, mach, plan, vn, cut.x)
    tod_x = top.x.copy()
    fuel = top.mass - guess.mass
    landing = f.mass[idx] - burn * np.maximum(top.x - f.x[idx], 0.0) - fuel
    todo = np.arange(idx.size)
    # the first full descent starts each segment's masses from the coarse one's burn
    seeds = None if vn is not None else [None if sw is None else Seed.of(sw) for sw in first]
    cruise_seed: Seed | None = None
    for it in range(1, MAX_TOD_ITERATIONS + 1):
        sub = idx[todo]
        bottom = NodeStates(t=np.zeros(sub.size), x=end[sub], mass=landing[todo],
                            h=plan.bottom[sub])
        swept, top, reason = backward(seq, sub, bottom, cut.h[todo], mach[todo], plan, vn,
                                      tod_x[todo], seeds)
        tod_x[todo] = top.x
        start = NodeStates(*(a[todo] for a in (cut.t, cut.x, cut.mass, cut.h)))
        tail = level("cruise", mach[todo], top.x, seq.steps, _marks(seq))
        cruise = sweep(tail, seq.model, seq.scenarios, sub, start, start.x,
                       integrator=seq.steps.integrator,
                       **warm_start(tail, start.x, start.x, cruise_seed))
        reached = cruise.end()
        mismatch = reached.mass - top.mass
        short = (top.x < start.x - 1e-6) & (reason == "")
        toc_x = f.toc["x"][sub]
        reason[short] = [
            (f"the flight is too short for its cruise level: the descent from {h / FT:.0f} ft "
             f"needs {(e - x) / 1000.0:.1f} km and the climb ends {(e - c0) / 1000.0:.1f} km "
             "from the destination") if x < c0 else
            (f"the descent from {h / FT:.0f} ft needs {(e - x) / 1000.0:.1f} km, more than "
             f"the {(e - c) / 1000.0:.1f} km left after the cruise's first sweep")
            for h, e, x, c, c0 in zip(top.h[short], end[sub][short], top.x[short],
                                      start.x[short], toc_x[short], strict=True)]
        cruise_bad = (cruise.stopped != "") & (reason == "")
        reason[cruise_bad] = cruise.reason[cruise_bad]
        done = (np.abs(mismatch) <= TOD_MASS_TOLERANCE * top.mass) | (reason != "")
        if it == MAX_TOD_ITERATIONS:
            left = ~done
            reason[left] = [f"the top of descent did not converge: mass mismatch {d:.3g} kg "
                            f"after {MAX_TOD_ITERATIONS} iterations" for d in mismatch[left]]
            done[:] = True
        rows = np.flatnonzero(done)
        if rows.size:
            _record(seq, sub, rows, cruise, swept, top, reason, record, it)
        landing[todo] = landing[todo] + mismatch
        # the next iteration starts each segment's masses from this one's (its rows)
        keep = np.flatnonzero(~done)
        seeds = None if vn is not None else [None if sw is None else Seed.of(sw).take(keep)
                                             for sw in swept]
        cruise_seed = Seed.of(cruise).take(keep)
        todo = todo[~done]
        if todo.size == 0:
            break


def _marks(seq: Sequence) -> FloatArray | None:
    return None if seq.passages is None else seq.passages.distance


def _record(seq: Sequence, sub: IntArray, rows: IntArray, cruise: SweptSegment,
            swept: list[SweptSegment | None], top: NodeStates,
            reason: npt.NDArray[np.object_],
            record: DescentRecord, iterations: int) -> None:
    """Fly (record) the last cruise stretch and the descent of the converged rows."""
    f = seq.flights
    ids = sub[rows]
    failed = reason[rows] != ""
    if np.any(failed):
        f.fail(ids[failed], "failed", reason[rows][failed])
    cruise = subset(cruise, rows)
    _advance(seq, cruise)
    record.iterations[ids] = iterations
    for key, arr in (("t", f.t), ("x", f.x), ("fuel", f.fuel), ("h", f.h), ("mass", f.mass)):
        record.tod[key][ids] = arr[ids]
    shift = np.full(f.t.size, np.nan)
    shift[ids] = f.t[ids] - top.t[rows]
    flown = []
    for sw in reversed(swept):  # each over some of the scenarios, swept bottom-up
        if sw is None:
            continue
        mine = np.flatnonzero(np.isin(sw.idx, ids))
        if mine.size == 0:
            continue
        part = subset(sw, mine)
        fw = forward(part, shift[part.idx])
        flown.append(fw)
        _advance(seq, fw)
        if record.legs is not None:
            record.legs.record(fw)
    if record.constraints is not None:
        _check(seq, ids, flown, record)


def _at_marks(sw: SweptSegment, marks: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Altitude [m] and CAS [m/s] where each row passes each distance (NaN elsewhere),
    linear in distance between nodes."""
    m, k = sw.s.shape
    cas = np.full((m, k), np.nan)
    cas[sw.rows, sw.cols] = sw.nodes.condition.cas
    col = np.arange(k)[None, :]
    cas = np.where(col <= sw.last[:, None], cas, cas[np.arange(m), sw.last][:, None])
    x = sw.y.x
    h_out = np.full((m, marks.size), np.nan)
    v_out = np.full((m, marks.size), np.nan)
    r = np.arange(m)
    for j, d in enumerate(marks):
        inside = (x[:, 0] - 1e-6 <= d) & (d <= x[r, sw.last] + 1e-6)
        lo = np.clip((x <= d).sum(axis=1) - 1, 0, np.maximum(sw.last - 1, 0))
        hi = np.minimum(lo + 1, sw.last)
        span = x[r, hi] - x[r, lo]
        w = np.where(span > 0, (d - x[r, lo]) / np.where(span > 0, span, 1.0), 0.0)
        w = np.clip(w, 0.0, 1.0)
        h_out[inside, j] = ((1 - w) * sw.y.h[r, lo] + w * sw.y.h[r, hi])[inside]
        v_out[inside, j] = ((1 - w) * cas[r, lo] + w * cas[r, hi])[inside]
    return h_out, v_out


def _check(seq: Sequence, ids: IntArray, flown: list[SweptSegment], record: DescentRecord
           ) -> None:
    """Fail the scenarios whose descent misses a VNAV constraint of the route."""
    from_route = record.constraints
    assert from_route is not None
    idents, c, marks = from_route
    h = np.full((ids.size, marks.size), np.nan)
    v = np.full((ids.size, marks.size), np.nan)
    where = np.full(seq.flights.t.size, -1, np.intp)
    where[ids] = np.arange(ids.size)
    for sw in flown:
        hh, vv = _at_marks(sw, marks)
        r = where[sw.idx]
        h[r] = np.where(np.isnan(h[r]), hh, h[r])
        v[r] = np.where(np.isnan(v[r]), vv, v[r])
    record.at_marks_ft[ids] = h / FT
    record.at_marks_kt[ids] = v / KT
    reasons = vnav.violations(idents, c, h / FT, v / KT)
    bad = (reasons != "") & (seq.flights.status[ids] == "running")
    if np.any(bad):
        seq.flights.fail(ids[bad], "failed", reasons[bad])


def _advance(seq: Sequence, sw: SweptSegment) -> None:
    """Record a flown segment and move the flights to its end (as Sequence.fly does)."""
    f = seq.flights
    idx = sw.idx
    run = f.status[idx] == "running"
    if not np.any(run):
        return
    f.passes[sw.segment.label] = max(f.passes.get(sw.segment.label, 0), sw.passes)
    sw = seq._guard(sw)
    seq.history.record(sw, f.fuel[idx])
    if seq.passages is not None:
        seq.passages.record(sw, f.fuel[idx])
    e = sw.end()
    keep = f.status[idx] == "running"
    f.t[idx[keep]], f.x[idx[keep]] = e.t[keep], e.x[keep]
    f.mass[idx[keep]], f.h[idx[keep]] = e.mass[keep], e.h[keep]
    f.cas[idx[keep]] = end_cas(sw, f.cas[idx])[keep]
