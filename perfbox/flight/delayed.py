"""The forward flight of a delayed arrival (:mod:`perfbox.flight.delay`).

:class:`Flight` flies a batch's planned arrivals forwards from each one's first
deceleration, every change a response delay late: the hold at the speed and
configuration of the plan for the delay, then the deceleration by the planned law;
in the approach deceleration each configuration change made that delay after the
flight passes its schedule speed (re-sweeping a deceleration until its end falls on
the change's due time); the idle descents between, and the final in the landing
configuration to the threshold. :mod:`perfbox.flight.delay` describes the model and
turns two such flights (delayed and not) into the delay's figures.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox.flight.approach import APPROACH_STEP_FACTOR
from perfbox.flight.descent import subset
from perfbox.flight.forward import DecelForward, DescentForward, Hold, PathForward
from perfbox.flight.legs import ARRIVAL, Legs
from perfbox.flight.segments import NodeStates
from perfbox.flight.state import Scenarios
from perfbox.flight.sweep import SweptSegment, sweep
from perfbox.units import KT

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

TIME_TOLERANCE_S = 1e-3
"""How close to its due time a deceleration is stopped for a configuration change [s]."""
SECANT_STEPS = 8
"""Most re-sweeps that place a deceleration's end on a due time."""
DECELS = ("decel_tod", "decel_10k", "approach_decel")
"""The decelerations whose start is delayed, in flight order."""


def _schedule(configs: Any, cas: FloatArray) -> tuple[FloatArray, BoolArray]:
    """The planned flaps [deg] and gear at a CAS [m/s] (clean without configuration data)."""
    if configs is None:
        return np.zeros(np.size(cas)), np.zeros(np.size(cas), dtype=bool)
    kt = np.asarray(cas, dtype=float) / KT
    return (np.asarray(configs.schedule_flap_deg(kt), dtype=float).reshape(np.shape(cas)),
            np.asarray(configs.gear_scheduled(kt), dtype=bool).reshape(np.shape(cas)))


def schedule_speeds(configs: Any) -> FloatArray:
    """The CAS [m/s] at which the planned approach changes configuration, decreasing."""
    if configs is None:
        return np.zeros(0)
    kt = {*np.asarray(configs.flap_schedule_kt[1:], dtype=float),
          float(configs.gear_schedule_kt)}
    return np.array(sorted(kt, reverse=True)) * KT


class Flight:
    """The forward flight of ``m`` rows (scenarios ``idx``) from their planned first
    deceleration, each change ``tau`` [s] late (see the module docstring)."""

    def __init__(self, model: Any, scenarios: Scenarios, idx: IntArray, legs: Legs,
                 tau: FloatArray, steps: Any, configs: Any) -> None:
        self.model, self.scenarios, self.idx, self.legs = model, scenarios, idx, legs
        self.tau, self.steps, self.configs = tau, steps, configs
        m = idx.size
        self.reason = np.full(m, "", dtype=object)
        self.first = np.full(m, len(ARRIVAL), np.intp)  # each row's first delayed segment
        for label in reversed(DECELS):
            self.first[legs.present(label)] = ARRIVAL.index(label)
        none = self.first == len(ARRIVAL)
        self.reason[none] = "the planned arrival has no deceleration to delay"
        self.reason[legs.unmodelled & (self.reason == "")] = (
            "a delayed arrival on a VNAV-constrained path (level-offs, geometric segments, "
            "speed-limit decelerations) is not modelled")
        start = np.full(m, np.nan)
        self.t, self.x, self.mass, self.h, self.cas = (start.copy() for _ in range(5))
        for label in DECELS:
            leg = legs.values[label]
            here = self.first == ARRIVAL.index(label)
            for name, key in (("t", "t0"), ("x", "x0"), ("mass", "m0"), ("h", "h0"),
                              ("cas", "cas0")):
                getattr(self, name)[here] = leg[key][here]
        self.flap, self.gear = _schedule(configs, np.nan_to_num(self.cas))
        self.pieces: list[tuple[IntArray, SweptSegment]] = []
        self.decel_end_x = {label: np.full(m, np.nan) for label in DECELS}

    # ------------------------------------------------------------ sweeps
    def rows(self, label: str) -> IntArray:
        """The running rows that fly ``label`` (their plan has it, from their first delay)."""
        k = ARRIVAL.index(label)
        return np.flatnonzero((self.first <= k) & self.legs.present(label)
                              & (self.reason == ""))

    def swept(self, segment: Any, rows: IntArray, s0: FloatArray) -> SweptSegment:
        start = NodeStates(t=self.t[rows], x=self.x[rows], mass=self.mass[rows],
                           h=self.h[rows])
        sw = sweep(segment, self.model, self.scenarios, self.idx[rows], start, s0,
                   integrator=self.steps.integrator)
        if isinstance(segment, DescentForward):  # its variable is −h_p
            sw = _with_h(sw, -sw.s)
        return sw

    def commit(self, sw: SweptSegment, rows: IntArray) -> None:
        """Move ``rows`` to the end of their swept segment ``sw``."""
        bad = sw.stopped != ""
        self.reason[rows[bad]] = sw.reason[bad]
        e = sw.end()
        self.t[rows], self.x[rows], self.mass[rows], self.h[rows] = e.t, e.x, e.mass, e.h
        r = np.arange(rows.size)
        final = np.searchsorted(sw.rows, r, side="right") - 1
        self.cas[rows] = np.where(sw.last > 0, sw.nodes.condition.cas[final], self.cas[rows])
        self.pieces.append((rows, sw))

    def fly(self, segment_for: Any, rows: IntArray, s0_of: Any) -> SweptSegment | None:
        """Sweep ``segment_for(rows)`` for those of ``rows`` it moves, and commit it."""
        rows = rows[self.reason[rows] == ""]
        if rows.size == 0:
            return None
        seg = segment_for(rows)
        s0 = s0_of(rows)
        grid = seg.grid(s0, self.x[rows])
        moves = grid[:, -1] > grid[:, 0]
        if not np.any(moves):
            return None
        if not np.all(moves):
            rows = rows[moves]
            seg = segment_for(rows)
            s0 = s0_of(rows)
        sw = self.swept(seg, rows, s0)
        self.commit(sw, rows)
        return sw

    def hold(self, rows: IntArray, duration: FloatArray, vs: FloatArray,
             gamma: FloatArray | None = None) -> None:
        """Hold each row's CAS and configuration for ``duration`` [s] (per row of ``rows``)."""
        d = np.zeros(self.idx.size)
        d[rows] = duration
        v = np.zeros(self.idx.size)
        v[rows] = vs
        g = np.full(self.idx.size, np.nan)
        if gamma is not None:
            g[rows] = gamma
        self.fly(lambda r: Hold(label="delay_hold", duration=d[r], cas=self.cas[r], vs=v[r],
                                gamma=g[r], flap_deg=self.flap[r], gear_down=self.gear[r],
                                configs=self.configs), rows, lambda r: self.t[r])

    def decel(self, label: str, rows: IntArray, target: FloatArray, vs: FloatArray,
              step: float, marks: tuple[float, ...] = ()) -> SweptSegment | None:
        """Decelerate ``rows`` at idle to ``target`` [m/s] (per row of ``rows``)."""
        tg = np.full(self.idx.size, np.nan)
        tg[rows] = target
        v = np.zeros(self.idx.size)
        v[rows] = vs
        return self.fly(lambda r: DecelForward(
            label=label, target=tg[r], vs=v[r], flap_deg=self.flap[r], gear_down=self.gear[r],
            step=step, configs=self.configs, marks=marks), rows, lambda r: -self.cas[r])

    # ------------------------------------------------------------ phases
    def deceleration(self, label: str) -> None:
        """A planned deceleration (level or at its vertical speed), its start delayed."""
        rows = self.rows(label)
        leg = self.legs.values[label]
        span = leg["t1"][rows] - leg["t0"][rows]
        vs = np.where(span > 0.0, (leg["h1"][rows] - leg["h0"][rows]) / span, 0.0)
        self.hold(rows, self.tau[rows], vs)
        step = self.steps.accel if not np.any(vs) else 0.5 * self.steps.accel
        self.decel(label, rows, leg["cas1"][rows], vs, step)
        self.decel_end_x[label][rows] = self.x[rows]

    def descent(self, label: str) -> None:
        """A planned idle descent at its CAS (or Mach) down to its planned end altitude."""
        rows = self.rows(label)
        leg = self.legs.values[label]
        on_mach = label == "descent_mach"
        speed = leg["mach0" if on_mach else "cas0"]
        st = self.steps
        self.fly(lambda r: DescentForward(label=label, on_mach=on_mach, speed=speed[r],
            end=leg["h1"][r], step=st.climb, residual_roc=0.0, breaks=st.altitude_nodes),
                 rows, lambda r: -self.h[r])

    def approach(self) -> tuple[FloatArray, npt.NDArray[np.object_]]:
        """The approach deceleration, its start and each configuration change delayed.

        Returns per row the due times [s] and the configurations (flaps [deg], gear) of
        the changes still to be made on the final, in order (NaN: none)."""
        rows = self.rows("approach_decel")
        leg = self.legs.values["approach_decel"]
        v_app = np.full(self.idx.size, np.nan)
        v_app[rows] = leg["cas1"][rows]
        speeds = schedule_speeds(self.configs)
        marks = tuple(float(v) for v in speeds)
        step = _approach_step(self.steps)
        self.flap[rows], self.gear[rows] = _schedule(self.configs, self.cas[rows])
        self.hold(rows, self.tau[rows], np.zeros(rows.size))
        m = self.idx.size
        cue = np.full((m, speeds.size), np.nan)
        done = np.zeros((m, speeds.size), dtype=bool)
        over = np.zeros(m, dtype=bool)
        mark_start = len(self.pieces)
        for k, v in enumerate(speeds):
            live = rows[(v > v_app[rows] + 1e-9) & ~over[rows] & (self.reason[rows] == "")]
            # to the cue (the schedule speed), in the configuration made so far
            ahead = live[self.cas[live] > v]
            self.decel("approach_decel", ahead, np.full(ahead.size, v), np.zeros(ahead.size),
                       step, marks)
            self._cues(cue, speeds, mark_start)
            # the change is made tau after the cue: the deceleration goes on until then
            self.decel_until(live, cue[live, k] + self.tau[live], v_app, over, step, marks)
            self._cues(cue, speeds, mark_start)
            made = live[~over[live] & (self.reason[live] == "")]
            self.flap[made], self.gear[made] = _schedule(self.configs,
                                                         np.full(made.size, v - 1e-6))
            done[made, k] = True
        rest = rows[~over[rows]]
        self.decel("approach_decel", rest, v_app[rest], np.zeros(rest.size), step, marks)
        self._cues(cue, speeds, mark_start)
        self.decel_end_x["approach_decel"][rows] = self.x[rows]
        # the changes still due, and the landing configuration of the final
        due = np.where(~done & np.isfinite(cue), cue + self.tau[:, None], np.nan)
        configs = np.empty((m, speeds.size + 1), dtype=object)
        for k, v in enumerate(speeds):
            flap, gear = _schedule(self.configs, np.array([v - 1e-6]))
            configs[:, k] = [(float(flap[0]), bool(gear[0]))] * m
        landing = (float(self.configs.landing_flap_deg), True)
        configs[:, -1] = [landing] * m
        # the plan's final is flown in the landing configuration: a change at its start
        # when the schedule has not reached it at the approach speed
        final_due = np.full(m, np.nan)
        flap_app, gear_app = _schedule(self.configs, v_app[rows])
        differs = (flap_app != landing[0]) | (gear_app != landing[1])
        final_due[rows[differs]] = self.t[rows[differs]] + self.tau[rows[differs]]
        due = np.concatenate((due, final_due[:, None]), axis=1)
        return due, configs

    def _cues(self, cue: FloatArray, speeds: FloatArray, since: int) -> None:
        """Fill the times at which the pieces flown since ``since`` pass each schedule speed
        (each piece has a node on every schedule speed it passes)."""
        for rows, sw in self.pieces[since:]:
            if not isinstance(sw.segment, DecelForward):
                continue
            k_max = sw.s.shape[1]
            valid = np.arange(k_max)[None, :] <= sw.last[:, None]
            for k, v in enumerate(speeds):
                on = valid & (sw.s == -v)
                has = on.any(axis=1) & np.isnan(cue[rows, k])
                if np.any(has):
                    col = np.argmax(on, axis=1)
                    cue[rows[has], k] = sw.y.t[np.flatnonzero(has), col[has]]

    def decel_until(self, rows: IntArray, due: FloatArray, floor: FloatArray,
                    over: BoolArray, step: float, marks: tuple[float, ...]) -> None:
        """Decelerate ``rows`` until the times ``due`` [s] (per row of ``rows``), or to the
        speed ``floor`` [m/s] (per flight row) first, which sets ``over``."""
        go = (due - self.t[rows] > TIME_TOLERANCE_S) & (self.reason[rows] == "")
        rows, due = rows[go], due[go]
        rows, due = rows[self.cas[rows] > floor[rows]], due[self.cas[rows] > floor[rows]]
        if rows.size == 0:
            return

        def sweep_to(r: IntArray, target: FloatArray) -> SweptSegment:
            seg = DecelForward(label="approach_decel", target=target, vs=np.zeros(r.size),
                               flap_deg=self.flap[r], gear_down=self.gear[r], step=step,
                               configs=self.configs, marks=marks)
            return self.swept(seg, r, -self.cas[r])

        full = sweep_to(rows, floor[rows])
        t_end = full.end().t
        reach = t_end <= due + TIME_TOLERANCE_S
        if np.any(reach):
            self._commit_rows(full, rows, np.flatnonzero(reach))
            over[rows[reach]] = True
        keep = np.flatnonzero(~reach)
        if keep.size == 0:
            return
        r, d = rows[keep], due[keep]
        # the CAS where the full deceleration passes the due time, linear in time
        part = subset(full, keep)
        t, s = part.y.t, part.s
        k = np.clip((t <= d[:, None]).sum(axis=1) - 1, 0, np.maximum(part.last - 1, 0))
        i = np.arange(r.size)
        k1 = np.minimum(k + 1, part.last)
        w = np.where(t[i, k1] > t[i, k], (d - t[i, k]) / np.where(t[i, k1] > t[i, k],
                                                                 t[i, k1] - t[i, k], 1.0), 0.0)
        target = -(s[i, k] + w * (s[i, k1] - s[i, k]))
        # each row iterated until its own end is on its due time, then kept: a row's
        # result does not depend on the others of the batch
        pending = np.arange(r.size)
        for step_count in range(1, SECANT_STEPS + 1):
            rows_now = r[pending]
            best = sweep_to(rows_now, target[pending])
            miss = best.end().t - d[pending]
            done = np.abs(miss) <= TIME_TOLERANCE_S
            if step_count == SECANT_STEPS:
                done[:] = True
            if np.any(done):
                self._commit_rows(best, rows_now, np.flatnonzero(done))
            i = np.arange(rows_now.size)
            last = best.last
            prev = np.maximum(last - 1, 0)
            dt = best.y.t[i, last] - best.y.t[i, prev]
            ds_dt = np.where(dt > 0.0, (best.s[i, last] - best.s[i, prev])
                             / np.where(dt > 0.0, dt, 1.0), 0.0)
            moved = np.clip(target[pending] + miss * ds_dt, floor[rows_now], self.cas[rows_now])
            target[pending] = moved
            pending = pending[~done]
            if pending.size == 0:
                break

    def _commit_rows(self, sw: SweptSegment, rows: IntArray, keep: IntArray) -> None:
        self.commit(subset(sw, keep), rows[keep])

    def final(self, due: FloatArray, configs: npt.NDArray[np.object_]) -> None:
        """The final approach: the changes still ``due`` [s] made on the path in order,
        then the path to the threshold's elevation."""
        rows = self.rows("final")
        leg = self.legs.values["final"]
        gamma = leg["gamma0"]
        for j in range(due.shape[1]):
            r = rows[np.isfinite(due[rows, j]) & (self.reason[rows] == "")]
            # the time left to the threshold: the plan's final's, for the height left (the
            # same path at the same speed, whatever the configuration)
            left = ((self.h[r] - leg["h1"][r]) / (leg["h0"][r] - leg["h1"][r])
                    * (leg["t1"][r] - leg["t0"][r]))
            late = due[r, j] - self.t[r] > left
            self.reason[r[late]] = [
                f"final: the configuration change due {tau:.6g} s after its cue comes after "
                "the threshold" for tau in self.tau[r[late]]]
            r = r[~late]
            if r.size == 0:
                continue
            self.hold(r, np.maximum(due[r, j] - self.t[r], 0.0), np.zeros(r.size), gamma[r])
            flap_gear = configs[r, j]
            self.flap[r] = [fg[0] for fg in flap_gear]
            self.gear[r] = [fg[1] for fg in flap_gear]
        st = self.steps
        self.fly(lambda r: PathForward(label="final", cas=leg["cas0"][r], gamma=gamma[r],
                                       end=leg["h1"][r], flap_deg=self.flap[r],
                                       gear_down=self.gear[r], step=st.climb,
                                       configs=self.configs), rows, lambda r: -self.h[r])

    def run(self) -> None:
        """Fly every segment of :data:`ARRIVAL` in order."""
        due = configs = None
        for label in ARRIVAL:
            if label in ("decel_tod", "decel_10k"):
                self.deceleration(label)
            elif label == "approach_decel":
                if self.configs is not None:
                    due, configs = self.approach()
            elif label == "final":
                if due is not None and configs is not None:
                    self.final(due, configs)
            else:
                self.descent(label)


def _with_h(sw: SweptSegment, h: FloatArray) -> SweptSegment:
    """A swept segment with its node altitudes ``h`` [m] (m, K)."""
    return replace(sw, y=NodeStates(t=sw.y.t, x=sw.y.x, mass=sw.y.mass, h=h))


def _approach_step(steps: Any) -> float:
    return APPROACH_STEP_FACTOR * steps.accel


