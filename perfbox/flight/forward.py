"""Descent segment kinds flown forwards from a planned state (perfbox.flight.delay).

The plan's segments (:mod:`perfbox.flight.descent`) are swept backwards, from their
lower end up. These fly the same laws forwards in time, each over a variable that
increases along the flight:

- :class:`Hold`: s = t [s], constant CAS on a given air path or vertical speed,
  thrust the unknown: dx/dt = GS, dm/dt = −W_f, dh_p/dt = ḣ_p;
- :class:`DecelForward`: s = −CAS [m/s], an idle deceleration at a vertical speed in
  one configuration (the acceleration's rates, negated);
- :class:`DescentForward`: s = −h_p [m], an idle descent at constant CAS or Mach (the
  idle descent's rates, negated; the climb's second-order step);
- :class:`PathForward`: s = −h_p [m], the final at constant CAS on a given air path,
  thrust the unknown.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox.aircraft.configuration import Configuration
from perfbox.flight.descent import IDLE, IdleDescent
from perfbox.flight.segments import Accel, NodeStates, subdivide
from perfbox.flight.state import NodeConditions, TrimmedNodes
from perfbox.trim.assembly import SpeedLaw, TrimCondition, TrimKind

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

HOLD_STEP_S = 10.0
"""Largest time step of a hold at constant speed [s]."""


def _config(configs: Any, flap: FloatArray, gear: BoolArray) -> Configuration | None:
    if configs is None:
        return None
    return Configuration(np.asarray(flap, dtype=float).copy(),
                         np.asarray(gear, dtype=bool).copy(), np.zeros(np.size(flap)))


@dataclass(frozen=True)
class Hold:
    """Constant CAS for ``duration`` [s] on an air path: ``gamma`` [rad] where finite, else
    the pressure-altitude rate ``vs`` [m/s] (0: level); thrust the unknown (speedbrakes at
    idle where idle is too much). Variable s = time [s]."""

    label: str
    duration: FloatArray
    cas: FloatArray
    vs: FloatArray
    gamma: FloatArray
    flap_deg: FloatArray
    gear_down: BoolArray
    configs: Any = None
    step: float = HOLD_STEP_S
    ceiling: ClassVar[bool] = False
    stop_reason: ClassVar[str] = ("holding the speed on the path needs more drag than full "
                                  "speedbrakes give at idle")

    def grid(self, t0: FloatArray, _unused: FloatArray) -> FloatArray:
        return subdivide(np.stack((t0, t0 + np.maximum(self.duration, 0.0)), axis=1),
                         self.step)

    def law(self, rows: IntArray) -> SpeedLaw:  # pragma: no cover - law_at is used
        raise NotImplementedError

    def law_at(self, rows: IntArray, nodes: NodeConditions) -> SpeedLaw:
        c = nodes.condition
        ratio = atm.rate_ratio_unchecked(c.altitude, c.isa_dev)
        by_vs = np.arcsin(np.clip(self.vs[rows] / (c.tas * ratio), -1.0, 1.0))
        gamma = np.where(np.isfinite(self.gamma[rows]), self.gamma[rows], by_vs)
        return SpeedLaw(TrimKind.PATH, on_mach=False, gamma=gamma)

    def condition(self, rows: IntArray, s: FloatArray, y: NodeStates, isa: FloatArray,
                  mass: FloatArray, cg: FloatArray) -> TrimCondition:
        return TrimCondition.at_speed(y.h, isa, mass, cg, cas=self.cas[rows],
                                      config=_config(self.configs, self.flap_deg[rows],
                                                     self.gear_down[rows]))

    def rates(self, trimmed: TrimmedNodes, nodes: NodeConditions, rows: IntArray
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        one = np.ones_like(trimmed.gs)
        return one, trimmed.gs, -trimmed.fuel_flow, trimmed.roc_p

    def stops(self, trimmed: TrimmedNodes, rows: IntArray) -> BoolArray:
        sb = trimmed.speedbrake_deg
        limit = np.inf if self.configs is None else float(self.configs.speedbrake_max_deg)
        if sb is None:
            return np.zeros(rows.size, dtype=bool)
        return ~(np.nan_to_num(sb) <= limit + 1e-9)


@dataclass(frozen=True)
class DecelForward:
    """An idle deceleration flown forwards from its CAS down to ``target`` [m/s] holding
    the pressure-altitude rate ``vs`` [m/s] (0: level), in one configuration. Variable
    s = −CAS [m/s]; a node on every speed of ``marks`` [m/s] passed."""

    label: str
    target: FloatArray
    vs: FloatArray
    flap_deg: FloatArray
    gear_down: BoolArray
    step: float
    configs: Any = None
    marks: tuple[float, ...] = ()
    ceiling: ClassVar[bool] = False
    stop_reason: ClassVar[str] = "idle thrust does not decelerate (dV/dt not negative)"

    def grid(self, s0: FloatArray, _unused: FloatArray) -> FloatArray:
        end = np.maximum(-self.target, s0)
        inner = [np.clip(np.full_like(s0, -v), s0, end) for v in sorted(self.marks,
                                                                        reverse=True)]
        return subdivide(np.stack((s0, *inner, end), axis=1), self.step)

    def law(self, rows: IntArray) -> SpeedLaw:
        return SpeedLaw(TrimKind.ACCEL_VS, vs=self.vs[rows], rating=IDLE)

    def condition(self, rows: IntArray, s: FloatArray, y: NodeStates, isa: FloatArray,
                  mass: FloatArray, cg: FloatArray) -> TrimCondition:
        return TrimCondition.at_speed(y.h, isa, mass, cg, cas=-s,
                                      config=_config(self.configs, self.flap_deg[rows],
                                                     self.gear_down[rows]))

    def rates(self, trimmed: TrimmedNodes, nodes: NodeConditions, rows: IntArray
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        dt, dx, dm, dh = Accel.rates(self, trimmed, nodes, rows)  # type: ignore[arg-type]
        return -dt, -dx, -dm, -dh

    def stops(self, trimmed: TrimmedNodes, rows: IntArray) -> BoolArray:
        return ~(trimmed.dvdt < 0.0)


@dataclass(frozen=True)
class DescentForward(IdleDescent):
    """An idle descent at constant CAS or Mach flown forwards down to ``end`` [m].
    Variable s = −h_p [m]; the rates are the backward descent's, negated, and a step's
    time is the climb rule's for a rate linear in the variable."""

    def grid(self, s0: FloatArray, _unused: FloatArray) -> FloatArray:
        end = np.maximum(-self.end, s0)
        inner = [np.clip(np.full_like(s0, -b), s0, end) for b in sorted(self.breaks,
                                                                        reverse=True)]
        return subdivide(np.stack((s0, *inner, end), axis=1), self.step)

    def condition(self, rows: IntArray, s: FloatArray, y: NodeStates, isa: FloatArray,
                  mass: FloatArray, cg: FloatArray) -> TrimCondition:
        return IdleDescent.condition(self, rows, -s, y, isa, mass, cg)

    def rates(self, trimmed: TrimmedNodes, nodes: NodeConditions, rows: IntArray
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        dt, dx, dm, dh = IdleDescent.rates(self, trimmed, nodes, rows)
        return -dt, -dx, -dm, -dh


@dataclass(frozen=True)
class PathForward:
    """The final approach flown forwards: constant CAS on the air path ``gamma`` [rad]
    down to ``end`` [m], thrust the unknown (speedbrakes at idle where idle is too much),
    in one configuration. Variable s = −h_p [m]."""

    label: str
    cas: FloatArray
    gamma: FloatArray
    end: FloatArray
    flap_deg: FloatArray
    gear_down: BoolArray
    step: float
    configs: Any = None
    ceiling: ClassVar[bool] = False
    stop_reason: ClassVar[str] = ("the path needs more drag than full speedbrakes give at "
                                  "idle (deflection beyond the table's maximum)")

    def grid(self, s0: FloatArray, _unused: FloatArray) -> FloatArray:
        return subdivide(np.stack((s0, np.maximum(-self.end, s0)), axis=1), self.step)

    def law(self, rows: IntArray) -> SpeedLaw:
        return SpeedLaw(TrimKind.PATH, on_mach=False, gamma=self.gamma[rows])

    def condition(self, rows: IntArray, s: FloatArray, y: NodeStates, isa: FloatArray,
                  mass: FloatArray, cg: FloatArray) -> TrimCondition:
        return TrimCondition.at_speed(-s, isa, mass, cg, cas=self.cas[rows],
                                      config=_config(self.configs, self.flap_deg[rows],
                                                     self.gear_down[rows]))

    def rates(self, trimmed: TrimmedNodes, nodes: NodeConditions, rows: IntArray
              ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        with np.errstate(divide="ignore", invalid="ignore"):
            per = 1.0 / trimmed.roc_p
        return -per, -trimmed.gs * per, trimmed.fuel_flow * per, -np.ones_like(per)

    stops = Hold.stops
