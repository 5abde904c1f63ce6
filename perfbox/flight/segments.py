"""Segment kinds: each owns its node grid, its trim law, its rates and its end test.

A segment is flown over an independent variable ``s`` known in advance at
every node (DESIGN-style segment-wide sweeps):

- :class:`Climb`: s = pressure altitude h_p [m], at a thrust rating along a
  constant-CAS or constant-Mach schedule; nodes every ``step`` at most, and
  exactly at 10,000 ft, the tropopause and the target (the crossover is the
  target of a constant-CAS climb below it). Rates per metre:
  dt/dh = 1/ḣ_p, dx/dh = GS/ḣ_p, dm/dh = −W_f/ḣ_p.
- :class:`Accel`: s = CAS [m/s], holding a vertical speed (unknown dV/dt) or
  a dV/dt (unknown γ); dt/dCAS = 1/(dCAS/dt) with
  dCAS/dt = ∂CAS/∂V · dV/dt + ∂CAS/∂h_p · ḣ_p.
- :class:`Level`: s = ground distance x [m] at constant Mach and altitude,
  nodes on every waypoint: dt/dx = 1/GS, dm/dx = −W_f/GS.

The state carried along a segment is :class:`NodeStates` (t, x, m, h_p at
every node); :mod:`perfbox.flight.sweep` integrates it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox.flight import grid_nodes
from perfbox.flight.state import NodeConditions, Scenarios, TrimmedNodes, wind_at
from perfbox.trim.assembly import SpeedLaw, TrimCondition, TrimKind
from perfbox.units import FT

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

TEN_THOUSAND_FT = 10_000 * FT
"""The altitude at which a climb always has a node [m]."""
LAYER_EDGE = 1e-6
"""Width [m] of the node pair that straddles the tropopause."""


@dataclass(frozen=True)
class NodeStates:
    """Time [s], ground distance [m], mass [kg] and pressure altitude [m] at nodes, (m, K)."""

    t: FloatArray
    x: FloatArray
    mass: FloatArray
    h: FloatArray


SPEED_TOLERANCE = 1e-9
"""An acceleration to a CAS within this of its start [m/s] has no extent."""


def subdivide(breaks: FloatArray, step: float) -> FloatArray:
    """Nodes between increasing breakpoints, every ``step`` at most, padded with the end.

    Parameters
    ----------
    breaks : ndarray, shape (m, p)
        Per row, non-decreasing breakpoints (repeat a value to drop a piece).
    step : float
        Largest spacing.

    Returns
    -------
    ndarray, shape (m, K)
        Each row holds every breakpoint and equal subdivisions of each piece,
        increasing, then the last breakpoint repeated.
    """
    fast = grid_nodes.subdivide(breaks, step)  # (compiled: the same nodes)
    if fast is not None:
        return fast
    width = np.diff(breaks, axis=1)
    count = np.where(width > 0.0, np.ceil(width / step - 1e-9), 0).astype(np.intp)
    count = np.maximum(count, (width > 0.0).astype(np.intp))
    cum = np.concatenate((np.zeros((breaks.shape[0], 1), np.intp), np.cumsum(count, axis=1)),
                         axis=1)
    total = int(cum[:, -1].max(initial=0))
    j = np.arange(total + 1)[None, :]
    piece = np.clip((j[:, :, None] >= cum[:, None, 1:]).sum(axis=2), 0, width.shape[1] - 1)
    rows = np.arange(breaks.shape[0])[:, None]
    start, n = cum[rows, piece], count[rows, piece]
    frac = np.where(n > 0, (j - start) / np.maximum(n, 1), 0.0)
    values = breaks[rows, piece] + np.clip(frac, 0.0, 1.0) * width[rows, piece]
    return np.where(j >= cum[:, -1:], breaks[:, -1:], values)


@dataclass(frozen=True)
class Climb:
    """A climb at MCL along a schedule: ``speed`` is the Mach if ``on_mach``, else CAS [m/s]."""

    label: str
    on_mach: bool
    speed: FloatArray  # per scenario of the segment
    end: FloatArray  # target pressure altitude [m]
    step: float  # largest altitude step [m]
    residual_roc: float  # [m/s]
    breaks: tuple[float, ...] = ()  # the node model's altitude nodes [m]
    compiled_end: ClassVar[str | None] = "residual rate"
    """The end test the compiled passes (:mod:`perfbox.flight.compiled_climb`) apply in
    place of :meth:`stops`: ``"residual rate"`` (the rate of climb below the residual
    rate), ``"not descending"`` (the rate not negative); None: none, a kind whose passes
    stay numpy passes."""

    def grid(self, h0: FloatArray, x0: FloatArray) -> FloatArray:
        end = np.maximum(self.end, h0)
        # two nodes at the tropopause, a hair apart, so that each side's interval
        # integrates the schedule's dV/dh of its own layer (it jumps there); a node on
        # every altitude node of the model's data, where the rates change slope
        fixed = sorted({TEN_THOUSAND_FT, atm.H_TROP - LAYER_EDGE, atm.H_TROP, *self.breaks})
        inner = np.clip(np.array(fixed)[None, :], h0[:, None], end[:, None])
        return subdivide(np.concatenate((h0[:, None], inner, end[:, None]), axis=1), self.step)

    def law(self, rows: IntArray) -> SpeedLaw:
        return SpeedLaw(TrimKind.RATED, on_mach=self.on_mach)

    def condition(self, rows: IntArray, s: FloatArray, y: NodeStates, isa: FloatArray,
                  mass: FloatArray, cg: FloatArray) -> TrimCondition:
        speed = self.speed[rows]
        if self.on_mach:
            return TrimCondition.at_speed(s, isa, mass, cg, mach=speed)
        return TrimCondition.at_speed(s, isa, mass, cg, cas=speed)

    def rates(self, trimmed: TrimmedNodes, nodes: NodeConditions, rows: IntArray
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        with np.errstate(divide="ignore", invalid="ignore"):
            per = 1.0 / trimmed.roc_p
        return per, trimmed.gs * per, -trimmed.fuel_flow * per, np.ones_like(per)

    def stops(self, trimmed: TrimmedNodes, rows: IntArray) -> BoolArray:
        """Nodes where the climb cannot go on: the rate of climb below the residual rate."""
        return ~(trimmed.roc_p >= self.residual_roc)


@dataclass(frozen=True)
class Accel:
    """An acceleration at MCL to ``target`` CAS [m/s], at a vertical speed or a dV/dt."""

    label: str
    target: FloatArray
    vs: FloatArray  # pressure-altitude rate held [m/s] where not by_dvdt
    dvdt: FloatArray  # true-airspeed rate [m/s^2] where by_dvdt
    by_dvdt: bool
    step: float  # largest CAS step [m/s]
    compiled_end: ClassVar[str | None] = "gains speed"
    """The end test the compiled passes (:mod:`perfbox.flight.compiled_accel`) apply in
    place of :meth:`stops` at a vertical speed: ``"gains speed"`` (dV/dt not positive),
    ``"loses speed"`` (a deceleration's, not negative); None: none."""

    def grid(self, cas0: FloatArray, x0: FloatArray) -> FloatArray:
        # a target within SPEED_TOLERANCE of the start (a Mach's CAS converted back and
        # forth, which numpy's rounding may leave a few 1e-14 m/s apart) has no extent
        end = np.where(self.target > cas0 + SPEED_TOLERANCE, self.target, cas0)
        return subdivide(np.stack((cas0, end), axis=1), self.step)

    def law(self, rows: IntArray) -> SpeedLaw:
        if self.by_dvdt:
            return SpeedLaw(TrimKind.ACCEL_DVDT, dvdt=self.dvdt[rows])
        return SpeedLaw(TrimKind.ACCEL_VS, vs=self.vs[rows])

    def condition(self, rows: IntArray, s: FloatArray, y: NodeStates, isa: FloatArray,
                  mass: FloatArray, cg: FloatArray) -> TrimCondition:
        return TrimCondition.at_speed(y.h, isa, mass, cg, cas=s)

    def rates(self, trimmed: TrimmedNodes, nodes: NodeConditions, rows: IntArray
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        c = nodes.condition
        # dV_c/dt = dV_c/dV dV/dt + dV_c/dh_p dh_p/dt (the nodes' conditions are checked)
        dc_dv, dc_dh = atm.cas_partials_unchecked(c.tas, c.altitude, c.isa_dev)
        hdot = trimmed.roc_p
        cas_rate = dc_dv * trimmed.dvdt + dc_dh * hdot
        with np.errstate(divide="ignore", invalid="ignore"):
            per = 1.0 / cas_rate
        return per, trimmed.gs * per, -trimmed.fuel_flow * per, hdot * per

    def stops(self, trimmed: TrimmedNodes, rows: IntArray) -> BoolArray:
        """Nodes where the aircraft cannot gain speed (or, at a dV/dt, cannot climb)."""
        bad = ~(trimmed.dvdt > 0.0)
        if self.by_dvdt:
            bad |= ~(trimmed.roc_p > 0.0)
        return bad


@dataclass(frozen=True)
class Level:
    """Level flight at constant ``mach`` to the ground distance ``end`` [m]."""

    label: str
    mach: FloatArray
    end: FloatArray
    step: float  # largest distance step [m]
    marks: FloatArray | None = None  # waypoint distances [m], nodes on each
    compiled_end: ClassVar[str | None] = "above MCR"
    """The end test of the compiled passes (:mod:`perfbox.flight.compiled_level`): the
    thrust needs an N1 above the MCR rating's, as :meth:`stops`."""

    def grid(self, x0: FloatArray, _unused: FloatArray) -> FloatArray:
        end = np.maximum(self.end, x0)
        pieces = [x0]
        if self.marks is not None:
            pieces += [np.clip(np.full_like(x0, d), x0, end) for d in self.marks]
        return subdivide(np.stack((*pieces, end), axis=1), self.step)

    def law(self, rows: IntArray) -> SpeedLaw:
        return SpeedLaw(TrimKind.LEVEL)

    def condition(self, rows: IntArray, s: FloatArray, y: NodeStates, isa: FloatArray,
                  mass: FloatArray, cg: FloatArray) -> TrimCondition:
        return TrimCondition.at_speed(y.h, isa, mass, cg, mach=self.mach[rows])

    def rates(self, trimmed: TrimmedNodes, nodes: NodeConditions, rows: IntArray
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        with np.errstate(divide="ignore", invalid="ignore"):
            per = 1.0 / trimmed.gs
        return per, np.ones_like(per), -trimmed.fuel_flow * per, np.zeros_like(per)

    def stops(self, trimmed: TrimmedNodes, rows: IntArray) -> BoolArray:
        return trimmed.n1_limit


Segment = Climb | Accel | Level
"""A segment kind."""


def node_conditions(segment: Segment, scenarios: Scenarios, scen: IntArray, rows: IntArray,
                    s: FloatArray, y: NodeStates) -> NodeConditions:
    """Conditions of flat nodes: scenario ``scen``, segment row ``rows``, variable ``s``."""
    isa, cg = scenarios.isa_dev[scen], scenarios.cg_pct_mac[scen]
    base = segment.condition(rows, s, y, isa, y.mass, cg)
    x = s if isinstance(segment, Level) else y.x
    wind = wind_at(scenarios, scen, base.altitude, x)
    c = TrimCondition(altitude=base.altitude, isa_dev=isa, tas=base.tas, mach=base.mach,
                      cas=base.cas, mass=y.mass, cg_pct_mac=cg,
                      wind_gradient_kt_per_ft=wind.gradient_kt_per_ft,
                      config=getattr(base, "config", None))
    return NodeConditions(scenario=scen, condition=c, distance=x, wind=wind)
