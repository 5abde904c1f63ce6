"""The typed flight state: scenario inputs, node conditions, trimmed nodes.

Everything that crosses a module boundary inside a flight is one of these
frozen containers of flat SI arrays:

- :class:`Scenarios`: the per-scenario inputs of a batch (atmosphere, CG,
  wind, strategy, cost index), fixed for the whole flight;
- :class:`NodeConditions`: the nodes of a segment sweep to trim — which
  scenario each belongs to, its :class:`~perfbox.trim.assembly.TrimCondition`
  and its ground distance (where a course-dependent wind is resolved);
- :class:`TrimmedNodes`: what a node model (:class:`perfbox.flight.model.NodeModel`)
  returns — the rates a segment integrates and, from a trim model, the
  attitude (:class:`Attitude`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox.flight.wind import WindModel
from perfbox.trim.assembly import TrimCondition
from perfbox.units import FT, KT

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class Scenarios:
    """Per-scenario inputs of a batch of flights (one entry per scenario).

    Attributes
    ----------
    isa_dev : ndarray
        Temperature deviation from ISA [K].
    cg_pct_mac : ndarray
        Centre of gravity [% MAC].
    wind_tail_kt, wind_gradient_kt_per_ft, wind_cross_kt : ndarray
        Linear wind law: tailwind at 0 ft [kt], its gradient [kt/ft], crosswind [kt].
    strategy : ndarray of int
        Winglet strategy codes (:data:`perfbox.trim.twist.CODES`).
    cost_index_kg_min : ndarray
        Cost index [kg/min].
    wind_model : WindModel, optional
        One wind model for every scenario instead of the linear laws.
    course_deg : callable, optional
        True course [deg] at a ground distance [m], for a wind model that needs it.
    twist_rate_deg_per_s : ndarray, optional
        Largest rate of the winglet's twist actuator [deg/s] (inf: no limit); None: no
        scenario has one.
    twist_travel_deg : (ndarray, ndarray), optional
        Lowest and highest twist the actuator can reach [deg] (±inf: the data's range).
    """

    isa_dev: FloatArray
    cg_pct_mac: FloatArray
    wind_tail_kt: FloatArray
    wind_gradient_kt_per_ft: FloatArray
    wind_cross_kt: FloatArray
    strategy: IntArray
    cost_index_kg_min: FloatArray
    wind_model: WindModel | None = None
    course_deg: Callable[[FloatArray], FloatArray] | None = None
    twist_rate_deg_per_s: FloatArray | None = None
    twist_travel_deg: tuple[FloatArray, FloatArray] | None = None

    @property
    def size(self) -> int:
        return int(self.isa_dev.size)

    @property
    def twist_limited(self) -> bool:
        """Whether any scenario's twist actuator has a rate or travel limit."""
        return self.twist_rate_deg_per_s is not None or self.twist_travel_deg is not None


@dataclass(frozen=True)
class Wind3:
    """Wind at a set of nodes: tailwind [m/s], crosswind [m/s], tail gradient [kt/ft]."""

    tail: FloatArray
    cross: FloatArray
    gradient_kt_per_ft: FloatArray


def wind_at(scenarios: Scenarios, idx: IntArray, altitude: FloatArray,
            distance: FloatArray) -> Wind3:
    """The wind of scenarios ``idx`` at pressure altitudes [m] and ground distances [m]."""
    if scenarios.wind_model is None:
        gradient = scenarios.wind_gradient_kt_per_ft[idx]
        tail_kt = scenarios.wind_tail_kt[idx] + gradient * altitude / FT
        return Wind3(tail_kt * KT, scenarios.wind_cross_kt[idx] * KT, gradient)
    course = None if scenarios.course_deg is None else scenarios.course_deg(distance)
    w = scenarios.wind_model.components(altitude / FT, course)
    shape = np.shape(altitude)
    return Wind3(np.broadcast_to(w.tail_kt, shape) * KT, np.broadcast_to(w.cross_kt, shape) * KT,
                 np.broadcast_to(w.gradient_kt_per_ft, shape))


def ground_speed(tas: FloatArray, gamma: FloatArray, wind: Wind3) -> FloatArray:
    """GS = sqrt((V cos γ)² − W_c²) + W [m/s]; NaN where the crosswind is too strong."""
    along = tas * np.cos(gamma)
    square = along**2 - wind.cross**2
    with np.errstate(invalid="ignore"):
        return np.where(square > 0.0, np.sqrt(np.maximum(square, 0.0)), np.nan) + wind.tail


@dataclass(frozen=True)
class NodeConditions:
    """Nodes to trim: their scenarios, flight conditions and ground distances.

    Attributes
    ----------
    scenario : ndarray of int
        The scenario of each node.
    condition : TrimCondition
        Flight condition of each node (its wind gradient included).
    distance : ndarray
        Ground distance from the origin [m].
    wind : Wind3
        Wind at each node.
    assembled : object or None
        What a node model assembled from these conditions at an earlier pass (its
        :attr:`TrimmedNodes.inputs`, at these nodes' masses), to reuse instead of
        assembling again; set by :meth:`with_mass`, None otherwise.
    """

    scenario: IntArray
    condition: TrimCondition
    distance: FloatArray
    wind: Wind3
    assembled: Any = field(default=None, init=False, compare=False, repr=False)

    @property
    def size(self) -> int:
        return int(self.scenario.size)

    def with_mass(self, mass: FloatArray, distance: FloatArray, picked: IntArray | None,
                  assembled: Any) -> NodeConditions:
        """The nodes ``picked`` (all when None) at other masses [kg] and ground distances [m].

        Valid where nothing else of a node's condition depends on them (a climb or level
        flight in a wind that does not depend on the course): the altitude, speeds and
        wind are kept. ``assembled`` is the node model's :attr:`TrimmedNodes.inputs` of
        these nodes (its ``with_mass`` gives them at the new masses), or None.
        """
        def pick(a: Any) -> Any:
            if picked is None:
                return a
            if isinstance(a, np.ndarray):
                return a[..., picked] if a.ndim else a
            return a.take(picked) if hasattr(a, "take") else a  # e.g. a configuration

        c = self.condition
        if picked is None:  # (every node: only the masses change)
            condition = replace(c, mass=mass)
        else:
            condition = replace(c, **{f.name: pick(getattr(c, f.name)) for f in fields(c)
                                      if f.init and f.name != "mass"}, mass=mass)
        w = self.wind
        out = NodeConditions(scenario=pick(self.scenario), condition=condition,
                             distance=distance,
                             wind=Wind3(pick(w.tail), pick(w.cross), pick(w.gradient_kt_per_ft)))
        if assembled is not None:
            object.__setattr__(out, "assembled", assembled.with_mass(mass))
        return out


@dataclass(frozen=True)
class Attitude:
    """The trim's attitude and engine setting at nodes (a trim model gives them)."""

    alpha: FloatArray  # [rad]
    dstab: FloatArray  # [rad]
    n1_pct: FloatArray  # [%]
    warm_start: FloatArray  # (3, n) solved unknowns, the next pass's starting point


@dataclass(frozen=True)
class TrimmedNodes:
    """Rates at a set of trimmed nodes (flat SI arrays).

    Attributes
    ----------
    roc_p : ndarray
        Rate of change of pressure altitude [m/s].
    dvdt : ndarray
        True-airspeed rate [m/s^2].
    gamma : ndarray
        Flight-path angle [rad].
    gs : ndarray
        Ground speed [m/s] (NaN where no track can be held).
    fuel_flow : ndarray
        Total fuel flow [kg/s].
    thrust : ndarray
        Total thrust [N].
    twist_deg : ndarray
        Winglet twist flown [deg].
    converged : ndarray of bool
        A usable node (trim converged, or inside the database).
    in_model : ndarray of bool
        Inside the model's data.
    n1_limit : ndarray of bool
        Level flight that needs more than the MCR rating.
    attitude : Attitude or None
        α, δ_stab, N1 from a trim model; None from a database.
    speedbrake_deg : ndarray or None
        Speedbrake deflection [deg] (a path that idle thrust cannot hold takes
        them; beyond the table's maximum where even full speedbrakes are not
        enough); None where the model has none.
    below_idle : ndarray of bool or None
        A path whose thrust fell below idle (flown on speedbrakes at idle).
    twist_limited : ndarray of bool or None
        Nodes where the twist flown is held off the strategy's choice by the actuator's
        rate or travel limit (None: no limit applied).
    inputs : object or None
        What the node model made that a later pass of these nodes at other masses can
        reuse (:meth:`NodeConditions.with_mass`; a trim model's
        :class:`~perfbox.flight.model.Reuse`, with ``take(idx)`` and
        ``with_mass(mass)``); None from a database.
    """

    roc_p: FloatArray
    dvdt: FloatArray
    gamma: FloatArray
    gs: FloatArray
    fuel_flow: FloatArray
    thrust: FloatArray
    twist_deg: FloatArray
    converged: BoolArray
    in_model: BoolArray
    n1_limit: BoolArray
    attitude: Attitude | None = None
    speedbrake_deg: FloatArray | None = None
    below_idle: BoolArray | None = None
    twist_limited: BoolArray | None = None
    inputs: Any = None
