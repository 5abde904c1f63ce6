"""The backward descent path with a route's VNAV constraints (perfbox.flight.vnav).

The same segments as the unconstrained path (:func:`perfbox.flight.tod.backward`),
swept up from the bottom phase by phase — ``descent_low``, ``decel_10k``,
``descent_cas``, ``descent_mach``, ``decel_tod`` — with two kinds of event on the
way, met at the constrained waypoints in turn (backwards, from the destination):

- **a speed limit**: the descent's CAS is capped from the waypoint to the
  destination, as an FMS applies a descent speed constraint; going backwards the
  cap is lifted where the path passes the waypoint, and a level idle deceleration
  (``decel_limit``, forwards: before the waypoint) takes the speed back up to the
  schedule's;
- **an upper altitude limit** (``below``, ``at``, the top of a ``window``): when
  the backward path reaches that altitude before the waypoint, it flies level
  there (``level_off``, backwards in distance) back to the waypoint — forwards,
  level flight at the constraint from the waypoint until the idle path meets it.

- **a lower altitude limit** (``above``, ``at``, the bottom of a window) the
  idle path passes below: the path from the last point it was tied to (the
  bottom, the previous constraint or the start of the phase) up to the waypoint
  at the limit is replaced by the straight line between the two
  (``descent_geometric``), steeper than idle: thrust the unknown, speedbrakes at
  idle where idle is too much (the history shows their deflection); a line that
  needs more than full speedbrakes fails the flight, saying so.

An altitude segment stops at the waypoint's ground distance by a secant on its end
altitude (to :data:`DISTANCE_TOLERANCE_M`). The constraints that count are those
between the previous iteration's top of descent and the destination.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox.flight.approach import approach_backward, configurations
from perfbox.flight.descent import (
    GeometricPath,
    LevelBack,
    decel,
    end_cas,
    idle_descent,
    subset,
)
from perfbox.flight.segments import NodeStates
from perfbox.flight.state import Scenarios
from perfbox.flight.sweep import SweptSegment, sweep
from perfbox.flight.vnav import ALTITUDE_TOLERANCE_FT, Constraints
from perfbox.units import FT, KT

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

DISTANCE_TOLERANCE_M = 0.5
"""How close to a waypoint's ground distance an altitude segment is stopped [m]."""
SECANT_STEPS = 6
"""Most re-sweeps that place a segment's end on a waypoint."""
LOW, DECEL_10K, CAS, MACH, DECEL_TOD, DONE = range(6)


class Path:
    """The running state of the backward paths of a batch (local rows ``0..m-1``)."""

    def __init__(self, seq: Any, scenarios: Scenarios, idx: IntArray, bottom: NodeStates,
                 top: FloatArray, mach: FloatArray, plan: Any, c: Constraints,
                 marks: FloatArray, tod_x: FloatArray) -> None:
        self.seq, self.scenarios, self.idx = seq, scenarios, idx
        self.plan, self.top, self.mach = plan, top, mach
        m = idx.size
        self.isa = scenarios.isa_dev[idx]
        self.state = bottom
        self.phase = np.full(m, LOW)
        self.reason = np.full(m, "", dtype=object)
        self.swept: list[SweptSegment | None] = []
        with_limit = np.isfinite(c.speed_kt) | np.isfinite(c.high_ft) | np.isfinite(c.low_ft)
        order = np.argsort(marks, kind="stable")
        self.d = marks[order]
        self.speed = np.where(np.isfinite(c.speed_kt), c.speed_kt, np.inf)[order] * KT
        high = np.where(np.isfinite(c.high_ft), c.high_ft, np.inf)[order]
        self.high = high * FT
        self.low = np.where(np.isfinite(c.low_ft), c.low_ft, -np.inf)[order] * FT
        useful = with_limit[order]
        # per row, the constrained waypoints between the last top of descent and the
        # bottom: [lo, ptr] with ptr the next one to pass going backwards
        inside = useful[None, :] & (self.d[None, :] > tod_x[:, None] + 1.0) & (
            self.d[None, :] < bottom.x[:, None] - DISTANCE_TOLERANCE_M)
        k = np.arange(self.d.size)
        self.ptr = np.where(inside.any(axis=1), np.max(np.where(inside, k, -1), axis=1), -1)
        self.lo = np.where(inside.any(axis=1), np.min(np.where(inside, k, k.size), axis=1), 0)
        self.cas = np.minimum(plan.cas_low[idx], self.cap(np.arange(m)))
        self.anchor: tuple[FloatArray, ...] = ()
        self.anchor_k = np.zeros(m, np.intp)
        self.set_anchor(np.arange(m))

    def skip_passed(self) -> None:
        """Move each row's next waypoint to the first one still ahead (backwards) of it:
        those the approach already passed are checked at the end, not flown to."""
        k = np.arange(self.d.size)
        ahead = (k[None, :] >= self.lo[:, None]) & (k[None, :] <= self.ptr[:, None]) & (
            self.d[None, :] < self.state.x[:, None] - DISTANCE_TOLERANCE_M)
        self.ptr = np.where(ahead.any(axis=1), np.max(np.where(ahead, k, -1), axis=1), -1)

    def set_anchor(self, rows: IntArray) -> None:
        """Where a geometric segment of ``rows`` would begin (backwards): here."""
        now = (self.state.t, self.state.x, self.state.mass, self.state.h, self.cas)
        if not self.anchor:
            self.anchor = tuple(a.copy() for a in now)
        for kept, a in zip(self.anchor, now, strict=True):
            kept[rows] = a[rows]
        self.anchor_k[rows] = len(self.swept)

    def geometric(self, rows: IntArray, mark: FloatArray, low: FloatArray, phase: int) -> None:
        """Replace the path of ``rows`` since their anchor by the straight line from the
        anchor up to (``mark``, ``low``): a path steeper than idle, flown on thrust or
        speedbrakes at the anchor's speed."""
        ids = self.idx[rows]
        for k in range(int(self.anchor_k[rows].min()), len(self.swept)):
            sw = self.swept[k]
            if sw is None:
                continue
            drop = np.isin(sw.idx, ids[self.anchor_k[rows] <= k])
            if np.any(drop):
                keep = np.flatnonzero(~drop)
                self.swept[k] = subset(sw, keep) if keep.size else None
        t, x, mass, h, cas = (a.copy() for a in (self.state.t, self.state.x, self.state.mass,
                                                 self.state.h, self.cas))
        for now, kept in zip((t, x, mass, h, cas), self.anchor, strict=True):
            now[rows] = kept[rows]
        self.state = NodeStates(t=t, x=x, mass=mass, h=h)
        self.cas = cas
        slope = (h[rows] - low) / (x[rows] - mark)
        on_mach = phase == MACH
        speed = self.mach[rows] if on_mach else cas[rows]
        configs = configurations(self.seq)
        sb_max = np.inf if configs is None else float(configs.speedbrake_max_deg)
        st = self.seq.steps
        seg = GeometricPath(label="descent_geometric", on_mach=on_mach, speed=speed, end=low,
                            step=st.climb, residual_roc=0.0, breaks=st.altitude_nodes,
                            slope=slope, speedbrake_max_deg=sb_max)
        self.keep(self.run(seg, rows, h[rows]), rows)

    def cap(self, rows: IntArray) -> FloatArray:
        """The CAS limit [m/s] in force at each row's position (inf: none)."""
        k = np.arange(self.d.size)
        live = (k[None, :] >= self.lo[rows, None]) & (k[None, :] <= self.ptr[rows, None])
        return np.min(np.where(live, self.speed[None, :], np.inf), axis=1, initial=np.inf)

    def next_mark(self, rows: IntArray) -> tuple[FloatArray, FloatArray]:
        """Distance [m] and upper altitude limit [m] of each row's next waypoint backwards."""
        has = self.ptr[rows] >= self.lo[rows]
        j = np.clip(self.ptr[rows], 0, max(self.d.size - 1, 0))
        d = np.where(has, self.d[j] if self.d.size else -np.inf, -np.inf)
        return d, np.where(has, self.high[j] if self.d.size else np.inf, np.inf)

    def next_low(self, rows: IntArray) -> FloatArray:
        """The lower altitude limit [m] of each row's next waypoint backwards (−inf: none)."""
        has = self.ptr[rows] >= self.lo[rows]
        j = np.clip(self.ptr[rows], 0, max(self.d.size - 1, 0))
        return np.where(has, self.low[j] if self.d.size else -np.inf, -np.inf)

    def target(self, rows: IntArray, phase: int) -> FloatArray:
        """The CAS [m/s] the schedule flies at each row's altitude in ``phase``, capped."""
        cap = self.cap(rows)
        if phase == LOW:
            return np.minimum(self.plan.cas_low[self.idx[rows]], cap)
        h = self.state.h[rows]
        c_mach = atm.mach_to_cas_array(self.mach[rows], h, self.isa[rows])
        return np.minimum(np.minimum(self.plan.cas[self.idx[rows]], cap), c_mach)

    # ---------------------------------------------------------------- sweeps
    def run(self, segment: Any, rows: IntArray, s0: FloatArray) -> SweptSegment:
        st = self.seq.steps
        start = NodeStates(*(a[rows] for a in (self.state.t, self.state.x, self.state.mass,
                                               self.state.h)))
        sw = sweep(segment, self.seq.model, self.scenarios, self.idx[rows], start, s0,
                   integrator=st.integrator, max_passes=st.picard_passes)
        bad = (sw.stopped != "") & (self.reason[rows] == "")
        self.reason[rows[bad]] = sw.reason[bad]
        return sw

    def keep(self, sw: SweptSegment, rows: IntArray) -> None:
        """Append a swept segment of ``rows`` and move them to its end."""
        self.swept.append(sw)
        e = sw.end()
        t, x, mass, h = (a.copy() for a in (self.state.t, self.state.x, self.state.mass,
                                            self.state.h))
        t[rows], x[rows], mass[rows], h[rows] = e.t, e.x, e.mass, e.h
        self.state = NodeStates(t=t, x=x, mass=mass, h=h)
        self.cas[rows] = end_cas(sw, self.cas[rows])

    def climb_to(self, label: str, on_mach: bool, speed: FloatArray, end: FloatArray,
                 rows: IntArray, mark: FloatArray) -> npt.NDArray[np.bool_]:
        """An idle descent of ``rows`` up to ``end`` [m] or, first, back to the distance
        ``mark`` [m]; returns which rows stopped at their mark."""
        st = self.seq.steps

        def build(r: IntArray, e: FloatArray) -> Any:
            return idle_descent(label, on_mach, speed[r], e, st.climb, st.altitude_nodes)

        sw = self.run(build(np.arange(rows.size), end), rows, self.state.h[rows])
        x_end = sw.end().x
        crossed = np.flatnonzero((x_end < mark - DISTANCE_TOLERANCE_M) & (sw.last > 0))
        if crossed.size == 0:
            self.keep(sw, rows)
            return np.zeros(rows.size, dtype=bool)
        plain = np.setdiff1d(np.arange(rows.size), crossed)
        if plain.size:
            self.keep(subset(sw, plain), rows[plain])
        # the altitude where the path passes the mark, linear between nodes, then secant
        r = np.arange(sw.idx.size)[crossed]
        h_at = np.array([np.interp(mark[i], sw.y.x[i, :sw.last[i] + 1][::-1],
                                   sw.y.h[i, :sw.last[i] + 1][::-1]) for i in r])
        sub = rows[crossed]
        best = None
        for _ in range(SECANT_STEPS):
            part = self.run(build(crossed, h_at), sub, self.state.h[sub])
            e = part.end()
            miss = e.x - mark[crossed]
            best = part
            if np.all(np.abs(miss) <= DISTANCE_TOLERANCE_M):
                break
            i = np.arange(sub.size)
            k = part.last
            dx = part.y.x[i, k] - part.y.x[i, np.maximum(k - 1, 0)]
            dh = part.y.h[i, k] - part.y.h[i, np.maximum(k - 1, 0)]
            slope = np.where(np.abs(dh) > 0, dx / np.where(np.abs(dh) > 0, dh, 1.0), -1.0)
            h_at = np.maximum(h_at - miss / slope, self.state.h[sub])
        assert best is not None
        self.keep(best, sub)
        out = np.zeros(rows.size, dtype=bool)
        out[crossed] = True
        return out

    def pass_mark(self, rows: IntArray, phase: int) -> None:
        """``rows`` are at their next waypoint: lift its speed limit (decelerating
        forwards before it) and move to the next waypoint."""
        self.ptr[rows] -= 1
        goal = self.target(rows, phase)
        faster = goal > self.cas[rows] + 1e-9
        if np.any(faster):
            r = rows[faster]
            seg = decel("decel_limit", goal[faster], np.zeros(r.size), self.seq.steps.accel)
            self.keep(self.run(seg, r, self.cas[r]), r)

    def level_to(self, rows: IntArray, mark: FloatArray) -> None:
        """Level flight of ``rows`` back to the ground distances ``mark`` [m]."""
        st = self.seq.steps
        mach = atm.cas_to_mach_array(self.cas[rows], self.state.h[rows], self.isa[rows])
        seg = LevelBack(label="level_off", mach=mach, end=mark, step=st.level)
        self.keep(self.run(seg, rows, -self.state.x[rows]), rows)


def backward_constrained(seq: Any, scenarios: Scenarios, idx: IntArray, bottom: NodeStates,
                         top: FloatArray, mach: FloatArray, plan: Any, c: Constraints,
                         marks: FloatArray, tod_x: FloatArray
                         ) -> tuple[list[SweptSegment], NodeStates, npt.NDArray[np.object_]]:
    """The backward descent of ``idx`` honouring the constraints (see the module docstring).

    Returns the swept segments in the order swept (each over some of the rows), the
    state at the top and per row the first failure ('' if none).
    """
    p = Path(seq, scenarios, idx, bottom, top, mach, plan, c, marks, tod_x)
    st = seq.steps
    if plan.approach:
        swept, state, cas, reason = approach_backward(seq, scenarios, idx, bottom, plan,
                                                      p.cas.copy())
        p.swept, p.state, p.cas, p.reason = list(swept), state, cas, reason
        p.skip_passed()
        p.set_anchor(np.arange(idx.size))
    high_cruise = top > plan.decel_alt[idx]
    cas_top = atm.mach_to_cas_array(mach, top, p.isa)
    for _ in range(4 * (marks.size + 2) * DONE):
        live = (p.phase < DONE) & (p.reason == "")
        if not live.any():
            break
        phase = int(p.phase[live].min())
        rows = np.flatnonzero(live & (p.phase == phase))
        if phase in (LOW, CAS, MACH):
            mark, high = p.next_mark(rows)
            if phase == LOW:
                end = np.minimum(plan.decel_alt[idx[rows]], top[rows])
                speed = p.target(rows, LOW)
            elif phase == CAS:
                speed = np.minimum(plan.cas[idx[rows]], p.cap(rows))
                end = np.minimum(atm.crossover_altitude(speed, mach[rows]), top[rows])
            else:
                speed, end = mach[rows], top[rows]
            limited = high < end - 1e-6
            end = np.maximum(np.where(limited, high, end), p.state.h[rows])
            at_mark = p.climb_to(("descent_low", "", "descent_cas", "descent_mach")[phase],
                                 phase == MACH, speed, end, rows, mark)
            h = p.state.h[rows]
            x = p.state.x[rows]
            at_mark |= np.abs(x - mark) <= DISTANCE_TOLERANCE_M
            low = p.next_low(rows)
            under = at_mark & (p.state.h[rows] < low - ALTITUDE_TOLERANCE_FT * FT) & (
                p.anchor[1][rows] > mark + DISTANCE_TOLERANCE_M) & (p.anchor[3][rows] < low)
            if np.any(under):
                p.geometric(rows[under], mark[under], low[under], phase)
            levelled = ~at_mark & limited & (h >= high - 1e-3) & (x > mark)
            if np.any(levelled):
                p.level_to(rows[levelled], mark[levelled])
            passing = at_mark | levelled
            if np.any(passing):
                p.pass_mark(rows[passing], phase)
                p.set_anchor(rows[passing])
            finished = ~passing & (h >= end - 1e-3)
            p.phase[rows[finished]] = phase + 1
            p.set_anchor(rows[finished])
        elif phase == DECEL_10K:
            goal = np.where(high_cruise[rows], p.target(rows, CAS),
                            np.maximum(cas_top[rows], p.cas[rows]))
            vs = np.where(high_cruise[rows], plan.decel_vs[idx[rows]], 0.0)
            step = st.accel if not np.any(vs) else 0.5 * st.accel
            p.keep(p.run(decel("decel_10k", goal, vs, step), rows, p.cas[rows]), rows)
            p.phase[rows] = CAS
            p.set_anchor(rows)
        else:
            goal = np.maximum(cas_top[rows], p.cas[rows])
            p.keep(p.run(decel("decel_tod", goal, np.zeros(rows.size), st.accel), rows,
                         p.cas[rows]), rows)
            p.phase[rows] = DONE
    stuck = (p.phase < DONE) & (p.reason == "")
    p.reason[stuck] = "the constrained descent path did not reach the cruise level"
    return [sw for sw in p.swept if sw is not None], p.state, p.reason
