"""Descent segment kinds, flown backwards from the bottom of the descent.

An FMS builds its descent path backwards, from the destination up to the
cruise level. These segments do the same in the segment-wide sweep
(:mod:`perfbox.flight.sweep`): each is swept from its *lower* end, the state
there known, so that its variable still increases along the sweep and every
rate keeps its forward-flight sign — time, distance and fuel come out negative
going up (the flight reached the bottom later, further and lighter):

- :class:`IdleDescent`: s = pressure altitude h_p [m], at flight idle along a
  constant-CAS or constant-Mach schedule (the acceleration factor of the
  schedule enters the trim exactly as in a climb); rates per metre
  dt/dh = 1/ḣ_p, dx/dh = GS/ḣ_p, dm/dh = −W_f/ḣ_p with ḣ_p < 0. A node where
  idle does not descend fails the segment.
- :class:`Decel`: s = CAS [m/s] from the lower speed up, at flight idle
  holding a vertical speed (0: level; < 0: descending), unknown dV/dt < 0;
  dt/dCAS = 1/(dCAS/dt). A node where idle does not slow the aircraft down
  fails the segment.

Both are the climb's and the acceleration's sweeps with the IDLE rating: the
sweep's nodes, Picard iteration and second-order steps are the same (the
climb's step for a rate of climb linear in altitude holds for a rate of
descent too).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox.aircraft.configuration import Configuration
from perfbox.flight.segments import Accel, Climb, Level, NodeStates, subdivide
from perfbox.flight.state import NodeConditions, TrimmedNodes
from perfbox.flight.sweep import SweptSegment, per_node
from perfbox.trim.assembly import SpeedLaw, TrimCondition, TrimKind
from perfbox.units import KT

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

IDLE = "IDLE"
"""The thrust rating of a descent."""
SCHEDULE_EDGE = 1e-6
"""Width [m/s] of the node pair that straddles a speed of the flap or gear schedule."""


@dataclass(frozen=True)
class IdleDescent(Climb):
    """An idle descent along a schedule, swept from its bottom ``h0`` up to ``end`` [m].

    ``speed`` is the Mach if ``on_mach``, else the CAS [m/s]; ``residual_roc``
    is unused (there is no ceiling in a descent).
    """

    rating: str = IDLE
    ceiling: ClassVar[bool] = False
    stop_reason: ClassVar[str] = "idle thrust does not descend (rate of descent not positive)"
    compiled_end: ClassVar[str | None] = "not descending"

    def law(self, rows: IntArray) -> SpeedLaw:
        return SpeedLaw(TrimKind.RATED, on_mach=self.on_mach, rating=self.rating)

    def stops(self, trimmed: TrimmedNodes, rows: IntArray) -> BoolArray:
        """Nodes where the aircraft does not descend at idle."""
        return ~(trimmed.roc_p < 0.0)


@dataclass(frozen=True)
class Decel(Accel):
    """An idle deceleration holding ``vs`` [m/s] (≤ 0), swept from the lower CAS up to
    ``target`` [m/s] (the speed the deceleration starts from)."""

    rating: str = IDLE
    ceiling: ClassVar[bool] = False
    stop_reason: ClassVar[str] = "idle thrust does not decelerate (dV/dt not negative)"
    compiled_end: ClassVar[str | None] = "loses speed"

    def law(self, rows: IntArray) -> SpeedLaw:
        return SpeedLaw(TrimKind.ACCEL_VS, vs=self.vs[rows], rating=self.rating)

    def stops(self, trimmed: TrimmedNodes, rows: IntArray) -> BoolArray:
        """Nodes where idle thrust does not slow the aircraft down."""
        return ~(trimmed.dvdt < 0.0)


@dataclass(frozen=True)
class PathDescent(Climb):
    """A descent on a given air-relative path ``gamma`` [rad] at constant CAS ``speed``
    [m/s], thrust the unknown (speedbrakes at idle where idle thrust is too much), in
    the configuration ``flap_deg`` / ``gear_down``; swept from its bottom up to ``end``."""

    gamma: FloatArray = field(default_factory=lambda: np.zeros(0))
    flap_deg: FloatArray = field(default_factory=lambda: np.zeros(0))
    gear_down: BoolArray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    speedbrake_max_deg: float = np.inf
    ceiling: ClassVar[bool] = False
    compiled_end: ClassVar[str | None] = "path"  # (perfbox.flight.compiled_level)
    stop_reason: ClassVar[str] = ("the path needs more drag than full speedbrakes give at idle "
                                  "(deflection beyond the table's maximum)")

    def law(self, rows: IntArray) -> SpeedLaw:
        return SpeedLaw(TrimKind.PATH, on_mach=False, gamma=self.gamma[rows])

    def condition(self, rows: IntArray, s: FloatArray, y: NodeStates, isa: FloatArray,
                  mass: FloatArray, cg: FloatArray) -> TrimCondition:
        config = Configuration(self.flap_deg[rows], self.gear_down[rows], np.zeros(rows.size))
        return TrimCondition.at_speed(s, isa, mass, cg, cas=self.speed[rows], config=config)

    def stops(self, trimmed: TrimmedNodes, rows: IntArray) -> BoolArray:
        """Nodes where even full speedbrakes at idle cannot hold the path."""
        sb = trimmed.speedbrake_deg
        if sb is None:
            return np.zeros(rows.size, dtype=bool)
        return ~(np.nan_to_num(sb) <= self.speedbrake_max_deg + 1e-9)


def path_gamma(tas: FloatArray, ratio: FloatArray, tail: FloatArray, slope: FloatArray
               ) -> FloatArray:
    """The air-relative path angle γ [rad] that holds a ground slope dh_p/dx in a tailwind.

    V sin γ · ratio = (V cos γ + W) · s, with ratio = T_std/T: R sin(γ − φ) = W s,
    R = V sqrt(ratio² + s²), φ = atan2(V s, V ratio).
    """
    a, b = tas * ratio, tas * slope
    return np.arctan2(b, a) + np.arcsin(np.clip(tail * slope / np.hypot(a, b), -1.0, 1.0))


@dataclass(frozen=True)
class GeometricPath(Climb):
    """A geometric descent of ground slope ``slope`` (dh_p/dx < 0) at constant CAS or Mach,
    swept from its bottom up to ``end`` [m]: thrust the unknown, speedbrakes at idle where
    idle thrust is too much (a path steeper than idle)."""

    slope: FloatArray = field(default_factory=lambda: np.zeros(0))
    speedbrake_max_deg: float = np.inf
    ceiling: ClassVar[bool] = False
    compiled_end: ClassVar[str | None] = None  # (a path's thrust is solved)
    stop_reason: ClassVar[str] = ("the geometric path needs more drag than full speedbrakes "
                                  "give at idle (deflection beyond the table's maximum)")

    def law_at(self, rows: IntArray, nodes: NodeConditions) -> SpeedLaw:
        c = nodes.condition
        gamma = path_gamma(c.tas, atm.rate_ratio_unchecked(c.altitude, c.isa_dev),
                           nodes.wind.tail, self.slope[rows])
        return SpeedLaw(TrimKind.PATH, on_mach=self.on_mach, gamma=gamma)

    def stops(self, trimmed: TrimmedNodes, rows: IntArray) -> BoolArray:
        sb = trimmed.speedbrake_deg
        if sb is None:
            return np.zeros(rows.size, dtype=bool)
        return ~(np.nan_to_num(sb) <= self.speedbrake_max_deg + 1e-9)


@dataclass(frozen=True)
class ApproachDecel(Decel):
    """An idle deceleration (level by default) with the flaps and gear the aircraft's
    schedule calls for at each CAS; swept from the lower CAS up to ``target`` [m/s].

    A node sits on each schedule speed and another a hair above it, so that each step
    integrates one configuration (it jumps there)."""

    configs: Any = None  # the aircraft's ConfigurationSet
    stop_reason: ClassVar[str] = ("idle thrust does not decelerate in the approach "
                                  "configuration (dV/dt not negative)")
    compiled_end: ClassVar[str | None] = None  # (configured: numpy passes)

    def grid(self, cas0: FloatArray, x0: FloatArray) -> FloatArray:
        end = np.maximum(self.target, cas0)
        speeds = sorted({*np.asarray(self.configs.flap_schedule_kt[1:], dtype=float),
                         float(self.configs.gear_schedule_kt)})
        inner = []
        for v in speeds:
            for b in (v * KT, v * KT + SCHEDULE_EDGE):
                inner.append(np.clip(np.full_like(cas0, b), cas0, end))
        return subdivide(np.stack((cas0, *inner, end), axis=1), self.step)

    def condition(self, rows: IntArray, s: FloatArray, y: NodeStates, isa: FloatArray,
                  mass: FloatArray, cg: FloatArray) -> TrimCondition:
        flap = np.asarray(self.configs.schedule_flap_deg(s / KT), dtype=float)
        gear = np.asarray(self.configs.gear_scheduled(s / KT), dtype=bool)
        config = Configuration(np.broadcast_to(flap, s.shape).copy(),
                               np.broadcast_to(gear, s.shape).copy(), np.zeros(s.size))
        return TrimCondition.at_speed(y.h, isa, mass, cg, cas=s, config=config)


@dataclass(frozen=True)
class LevelBack:
    """Level flight at constant ``mach`` swept backwards in ground distance: s = −x [m],
    from the later point ``x0`` back to ``end`` (< x0) [m]; thrust the unknown."""

    label: str
    mach: FloatArray
    end: FloatArray  # ground distance where the level flight begins [m]
    step: float  # largest distance step [m]
    ceiling: ClassVar[bool] = False
    stop_reason: ClassVar[str] = "level flight needs more thrust than the MCR rating"

    def grid(self, s0: FloatArray, _unused: FloatArray) -> FloatArray:
        return subdivide(np.stack((s0, np.maximum(-self.end, s0)), axis=1), self.step)

    def law(self, rows: IntArray) -> SpeedLaw:
        return SpeedLaw(TrimKind.LEVEL)

    def condition(self, rows: IntArray, s: FloatArray, y: NodeStates, isa: FloatArray,
                  mass: FloatArray, cg: FloatArray) -> Any:
        return Level.condition(self, rows, s, y, isa, mass, cg)  # type: ignore[arg-type]

    def rates(self, trimmed: TrimmedNodes, nodes: NodeConditions, rows: IntArray
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        with np.errstate(divide="ignore", invalid="ignore"):
            per = 1.0 / trimmed.gs
        return -per, -np.ones_like(per), trimmed.fuel_flow * per, np.zeros_like(per)

    def stops(self, trimmed: TrimmedNodes, rows: IntArray) -> BoolArray:
        return trimmed.n1_limit


def idle_descent(label: str, on_mach: bool, speed: FloatArray, top: FloatArray, step: float,
                 breaks: tuple[float, ...]) -> IdleDescent:
    """An idle descent segment to be swept up to the pressure altitude ``top`` [m]."""
    return IdleDescent(label=label, on_mach=on_mach, speed=speed, end=top, step=step,
                       residual_roc=0.0, breaks=breaks)


def decel(label: str, start_cas: FloatArray, vs: FloatArray, step: float) -> Decel:
    """An idle deceleration from ``start_cas`` [m/s], swept from its end speed up."""
    return Decel(label=label, target=start_cas, vs=vs, dvdt=np.zeros_like(vs), by_dvdt=False,
                 step=step)


# ------------------------------------------------------------ swept segments

@dataclass(frozen=True)
class Seed:
    """What a swept segment leaves for a later sweep of the same segment over nearby
    nodes (a warm start): per row, against the segment's variable, the fuel burnt along
    it and the solved trim unknowns.

    ``s`` (m, K) is the variable at the nodes, valid up to ``last``; ``burnt`` (m, K)
    each node's mass minus the row's first node's [kg]; ``unknowns`` (3, m, K) the trim
    unknowns there (None: none).
    """

    s: FloatArray
    burnt: FloatArray
    last: IntArray
    unknowns: FloatArray | None = None

    @classmethod
    def of(cls, sw: SweptSegment) -> Seed:
        attitude = sw.trimmed.attitude
        unknowns = None
        if attitude is not None:
            unknowns = np.full((3, *sw.s.shape), np.nan)
            unknowns[:, sw.rows, sw.cols] = attitude.warm_start
        return cls(s=sw.s, burnt=sw.y.mass - sw.y.mass[:, :1], last=sw.last,
                   unknowns=unknowns)

    def take(self, rows: IntArray) -> Seed:
        """The seed of the rows ``rows`` only."""
        return Seed(s=self.s[rows], burnt=self.burnt[rows], last=self.last[rows],
                    unknowns=None if self.unknowns is None else self.unknowns[:, rows])

    def at(self, s: FloatArray, values: FloatArray,
           where: tuple[IntArray, IntArray, FloatArray] | None = None) -> FloatArray:
        """``values`` (…, m, K) given at this seed's nodes, at the variable ``s`` (m, K'):
        linear between the nodes and beyond the ends along the end steps (``where``: the
        :meth:`steps` of ``s``, if known)."""
        lo, hi, w = self.steps(s) if where is None else where
        r = np.arange(self.s.shape[0])[:, None]
        return (1.0 - w) * values[..., r, lo] + w * values[..., r, hi]

    def steps(self, s: FloatArray) -> tuple[IntArray, IntArray, FloatArray]:
        """For each value of ``s`` (m, K'), the row's nodes ``lo``, ``hi`` of the step it
        falls in (or the end step beyond an end) and its weight on ``hi``."""
        m, k = self.s.shape
        # one sorted search over all rows: each row's values shifted into its own band
        low = min(float(self.s.min()), float(s.min()))
        band = 2.0 * (max(float(self.s.max()), float(s.max())) - low) + 1.0
        shift = np.arange(m)[:, None] * band - low
        below = np.searchsorted((self.s + shift).ravel(), (s + shift).ravel(), side="right"
                                ).reshape(s.shape) - np.arange(m)[:, None] * k
        lo = np.clip(below - 1, 0, np.maximum(self.last - 1, 0)[:, None])
        hi = np.minimum(lo + 1, self.last[:, None])
        r = np.arange(m)[:, None]
        s_lo, s_hi = self.s[r, lo], self.s[r, hi]
        span = s_hi - s_lo
        w = np.where(span > 0.0, (s - s_lo) / np.where(span > 0.0, span, 1.0), 0.0)
        return lo, hi, w


def warm_start(segment: Any, s0: FloatArray, x0: FloatArray, earlier: Seed | None
               ) -> dict[str, Any]:
    """The warm start of a sweep of ``segment`` from ``s0`` (at the distance ``x0`` [m])
    out of an ``earlier`` sweep of it, as keywords of :func:`~perfbox.flight.sweep.sweep`:
    its nodes, and the masses and the trims' starting points there from the earlier burn
    and trim unknowns (nothing without an earlier sweep)."""
    if earlier is None:
        return {}
    s = segment.grid(s0, x0)
    where = earlier.steps(s)
    burnt = earlier.at(s, earlier.burnt, where)
    zero = np.zeros_like(burnt)
    out: dict[str, Any] = {"guess": NodeStates(t=zero, x=zero, mass=burnt, h=zero),
                           "grid": s}
    if earlier.unknowns is not None:
        last = (np.diff(s, axis=1) > 0.0).sum(axis=1)
        valid = np.arange(s.shape[1])[None, :] <= last[:, None]
        out["unknowns"] = earlier.at(s, earlier.unknowns, where)[:, valid]
    return out


def end_cas(sw: SweptSegment, before: FloatArray) -> FloatArray:
    """The CAS at each row's last node (``before`` where the segment has no extent)."""
    r = np.arange(sw.idx.size)
    ends = sw.nodes.condition.cas[np.searchsorted(sw.rows, r, side="right") - 1]
    return np.where(sw.last > 0, ends, before)


def _permute(container: Any, perm: IntArray, n: int) -> Any:
    """A pass's per-node arrays (last axis of length ``n``) reordered by ``perm``."""
    return per_node(lambda a: a[..., perm], n, container)


def forward(sw: SweptSegment, dt: FloatArray) -> SweptSegment:
    """A segment swept backwards, as flown: nodes top-down, times shifted by ``dt`` [s]."""
    m, k = sw.s.shape
    col = np.arange(k)[None, :]
    src = np.clip(sw.last[:, None] - col, 0, None)  # row's own reversed order, then its bottom
    r = np.arange(m)[:, None]

    def flip(a: FloatArray) -> FloatArray:
        return a[r, src]

    y = NodeStates(t=flip(sw.y.t) + dt[:, None], x=flip(sw.y.x), mass=flip(sw.y.mass),
                   h=flip(sw.y.h))
    offset = np.concatenate(([0], np.cumsum(sw.last + 1)[:-1]))
    perm = offset[sw.rows] + sw.last[sw.rows] - sw.cols
    n = sw.rows.size
    return replace(sw, s=flip(sw.s), y=y, nodes=_permute(sw.nodes, perm, n),
                   trimmed=_permute(sw.trimmed, perm, n))


def subset(sw: SweptSegment, rows: IntArray) -> SweptSegment:
    """The swept segment of the rows ``rows`` only (``sw`` itself for all its rows, in
    order: nothing to gather)."""
    if rows.size == sw.idx.size and np.array_equal(rows, np.arange(rows.size)):
        return sw
    keep = np.isin(sw.rows, rows)
    remap = np.full(sw.idx.size, -1, np.intp)
    remap[rows] = np.arange(rows.size)
    sel = np.flatnonzero(keep)
    n = sw.rows.size
    return replace(sw, idx=sw.idx[rows], s=sw.s[rows],
                   y=NodeStates(*(a[rows] for a in (sw.y.t, sw.y.x, sw.y.mass, sw.y.h))),
                   last=sw.last[rows], rows=remap[sw.rows[keep]], cols=sw.cols[keep],
                   nodes=_permute(sw.nodes, sel, n), trimmed=_permute(sw.trimmed, sel, n),
                   stopped=sw.stopped[rows], reason=sw.reason[rows])


