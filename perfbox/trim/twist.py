"""Winglet twist strategies: the twist chosen at every integration step.

At each node of a trajectory the winglet tip twist ξ ∈ [−20°, +20°] is
chosen (docs/physics.md §8) to

- ``fixed``: keep the reference twist ξ_ref = −2.67°;
- ``min_time``: the least time for the step (climb: the largest rate of
  climb; acceleration: the largest dV/dt);
- ``max_distance``: the largest ground distance over the step (GS / ḣ);
- ``min_fuel``: the least fuel for the step (W_f / ḣ in a climb; W_f / GS,
  fuel per ground distance, in level flight);
- ``min_cost``: the least fuel + CI × time for the step (CI in kg/min).

In level flight at a fixed Mach neither time nor distance depends on the
twist, so every strategy but ``fixed`` minimises the fuel per distance there
(``min_cost`` reduces to it as well).

**How the optimum is found.** The twist changes the aerodynamic
coefficients by a fraction of a percent, so the trimmed state moves little.
The trim is solved once at the scenario's previous twist; each candidate
twist is then evaluated by one Newton correction from that solution with its
Jacobian, x(ξ) ≈ x₀ − J⁻¹ R(x₀, ξ), which costs one residual evaluation and
is accurate to second order in the small change. The candidates are a
9-point grid over the range, a parabola through the best grid point and its
neighbours, then three parabolic refinements on stencils of ±1.5°, ±0.4° and
±0.1° around the latest vertex; the best candidate seen wins. The segment
then trims exactly at the chosen twist. Everything is vectorised over points × candidates;
with the compiled trim kernel in use, the same search runs point by point compiled
(:mod:`perfbox.trim.twist_kernel`), where it covers the trims.
"""

from __future__ import annotations

from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox.errors import PerfboxError
from perfbox.trim import twist_kernel
from perfbox.trim.assembly import TrimSolution
from perfbox.trim.balance import Problem, Unknown
from perfbox.trim.solver import solve_3x3

if TYPE_CHECKING:
    from perfbox.aircraft.model import Aircraft

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

GRID_POINTS = 9
"""Candidates of the first, coarse stage."""
REFINE_STENCILS_DEG = (1.5, 0.4, 0.1)
"""Half-widths of the successive parabolic stages [deg]."""


class Strategy(StrEnum):
    """Per-step twist strategy."""

    FIXED = "fixed"
    MIN_TIME = "min_time"
    MAX_DISTANCE = "max_distance"
    MIN_FUEL = "min_fuel"
    MIN_COST = "min_cost"


CODES: dict[Strategy, int] = {s: k for k, s in enumerate(Strategy)}
"""Integer code of each strategy, as carried in batch arrays."""
FIXED_CODE = CODES[Strategy.FIXED]


def reference_twist_deg(aircraft: Aircraft) -> float:
    """The reference twist of an aircraft, from its winglet data [deg]."""
    return float(aircraft.aero.twist_ref_deg)


def strategy_codes(values: object) -> IntArray:
    """Integer codes of strategy names (a name or an array of names).

    Raises
    ------
    PerfboxError
        For an unknown name, listing the valid ones.
    """
    names = np.atleast_1d(np.asarray(values, dtype=object))
    out = np.empty(names.size, dtype=np.intp)
    for k, name in enumerate(names.ravel()):
        try:
            out[k] = CODES[Strategy(str(name))]
        except ValueError:
            valid = ", ".join(s.value for s in Strategy)
            raise PerfboxError(f"strategy {name!r} is not one of {valid}") from None
    return out


def objective(
    kind: str,
    unknown: Unknown,
    code: IntArray,
    *,
    roc_p: FloatArray,
    dvdt: FloatArray,
    gs: FloatArray,
    wf: FloatArray,
    cost_index_kg_min: FloatArray,
) -> FloatArray:
    """The per-step cost each strategy minimises (arrays broadcast).

    Parameters
    ----------
    kind : {"climb", "accel", "level", "descent"}
        The segment kind; in a ``"descent"`` (at idle, swept in altitude) the
        rates are per metre of altitude lost, and ``max_distance`` is the
        longest glide (the most ground distance per metre).
    unknown : Unknown
        The trim's third unknown (an acceleration at a given vertical speed
        solves for dV/dt, one at a given dV/dt for γ).
    code : ndarray of int
        Strategy codes (:data:`CODES`).
    roc_p, dvdt, gs, wf : ndarray
        Pressure-altitude rate [m/s], true-airspeed rate [m/s^2], ground
        speed [m/s], fuel flow [kg/s].
    cost_index_kg_min : ndarray
        Cost index [kg/min].

    Returns
    -------
    ndarray
        Smaller is better; ``inf`` where the step cannot be flown.
    """
    ci = cost_index_kg_min / 60.0
    if kind == "level":
        with np.errstate(divide="ignore", invalid="ignore"):
            per = np.where(gs > 0.0, 1.0 / gs, np.inf)
        fuel = wf * per
        return np.where(code == CODES[Strategy.MIN_COST], (wf + ci) * per, fuel)
    rate = dvdt if unknown is Unknown.DVDT else roc_p
    if kind == "descent":
        rate = -roc_p
    with np.errstate(divide="ignore", invalid="ignore"):
        per = np.where(rate > 0.0, 1.0 / rate, np.inf)
    choices = [
        np.zeros_like(per),  # fixed: never optimised
        per,  # min_time
        np.where(np.isfinite(per), -gs * per, np.inf),  # max_distance
        wf * per,  # min_fuel
        (wf + ci) * per,  # min_cost
    ]
    return np.choose(code, choices)


def _parabola_vertex(x: FloatArray, f: FloatArray, *, extend: float = 0.0) -> FloatArray:
    """Vertex abscissa of the parabola through three points per row, (m, 3) arrays.

    The vertex is kept within the points' span widened by ``extend`` on each
    side; where the parabola opens downwards or is degenerate the best of the
    three points is returned.
    """
    x0, x1, x2 = x[:, 0], x[:, 1], x[:, 2]
    f0, f1, f2 = f[:, 0], f[:, 1], f[:, 2]
    # an objective may be infinite (no climb at a candidate): such rows take the best point
    with np.errstate(divide="ignore", invalid="ignore"):
        num = (x1 - x0) ** 2 * (f1 - f2) - (x1 - x2) ** 2 * (f1 - f0)
        den = (x1 - x0) * (f1 - f2) - (x1 - x2) * (f1 - f0)
        vertex = x1 - 0.5 * num / den
    best = np.take_along_axis(x, np.argmin(f, axis=1)[:, None], axis=1)[:, 0]
    convex = np.isfinite(vertex) & (den * ((x2 - x1) * (x1 - x0)) > 0) & np.all(np.isfinite(f),
                                                                                 axis=1)
    lo, hi = np.min(x, axis=1) - extend, np.max(x, axis=1) + extend
    return np.where(convex, np.clip(vertex, lo, hi), best)


class _Candidates:
    """Evaluates candidate twists by one Newton correction from a trim solution."""

    def __init__(
        self,
        aircraft: Aircraft,
        solution: TrimSolution,
        *,
        kind: str,
        code: IntArray,
        cost_index_kg_min: FloatArray,
        ground_speed: FloatArray,
    ) -> None:
        self.ac = aircraft
        self.sol = solution
        self.inputs = solution.inputs
        self.kind = kind
        self.code = code
        self.ci = cost_index_kg_min
        self.gs0 = ground_speed
        m = solution.size
        self.x0 = solution.unknowns
        self.r0, self.jac = Problem(aircraft, self.inputs).fun_jac(self.x0, np.arange(m))
        s = self.inputs
        self.ratio = atm.rate_ratio_unchecked(s.altitude, s.isa_dev)

    def __call__(self, twist: FloatArray) -> FloatArray:
        """Objective of each candidate; ``twist`` has shape (m, k)."""
        m, k = twist.shape
        rep = np.repeat(np.arange(m), k)
        expanded = self.inputs.take(rep).with_twist(twist.ravel())
        winglet = self.ac.aero.winglet
        terms = None
        if hasattr(winglet, "twist_terms"):
            # each node's Mach polynomial once for its k candidates (broadcast, then flat)
            terms = winglet.twist_terms(self.inputs.mach[:, None], twist, policy="clip").flat()
        residual = Problem(self.ac, expanded, terms).fun(self.x0[:, rep], np.arange(m * k))
        dx = solve_3x3(self.jac[:, :, rep], -(residual - self.r0[:, rep]))
        third = (self.x0[2, rep] + dx[2]).reshape(m, k)
        s = self.inputs
        tas = s.tas[:, None]
        gs = np.broadcast_to(self.gs0[:, None], (m, k))
        roc_p = dvdt = np.zeros((m, k))
        wf = np.broadcast_to(self.sol.fuel_flow[:, None], (m, k))
        if s.unknown is Unknown.GAMMA:
            roc_p = tas * np.sin(third) * self.ratio[:, None]
            gs = gs + tas * (np.cos(third) - np.cos(self.sol.gamma)[:, None])
        elif s.unknown is Unknown.DVDT:
            dvdt = third
        else:
            count = self.ac.engine_spec.count
            eng = self.ac.engine
            h, mach, isa = (np.repeat(a, k) for a in (s.altitude, s.mach, s.isa_dev))
            n1 = eng.n1_for_thrust(h, mach, isa, third.ravel() / count, policy="clip")
            wf = (count * eng.fuel_flow(h, mach, isa, n1, policy="clip")).reshape(m, k)
        value = objective(self.kind, s.unknown, self.code[:, None], roc_p=roc_p, dvdt=dvdt,
                          gs=gs, wf=wf, cost_index_kg_min=self.ci[:, None])
        return np.where(np.isfinite(value), value, np.inf)


def optimise_twist(
    aircraft: Aircraft,
    solution: TrimSolution,
    choose: IntArray,
    *,
    kind: str,
    strategy: IntArray,
    cost_index_kg_min: FloatArray,
    ground_speed: FloatArray,
) -> FloatArray:
    """Best twist of each chosen point of a solved trim batch.

    The search: a coarse grid of :data:`GRID_POINTS` twists over the range, the parabola
    through the best and its neighbours, then parabolic stages of the half-widths
    :data:`REFINE_STENCILS_DEG` about the last vertex, and that stage's vertex: 19
    candidates, each by one Newton correction of the solved trim; the best seen wins.

    Parameters
    ----------
    aircraft : Aircraft
        An aircraft with a winglet correction.
    solution : TrimSolution
        A solved batch of trims.
    choose : ndarray of int
        The points to optimise (their strategy is not ``fixed``).
    kind : {"climb", "accel", "level", "descent"}
        Segment kind, which sets the objective (:func:`objective`).
    strategy : ndarray of int
        Strategy code of each chosen point.
    cost_index_kg_min : ndarray
        Cost index of each chosen point [kg/min].
    ground_speed : ndarray
        Ground speed of each chosen point at the solved trim [m/s].

    Returns
    -------
    ndarray
        The twist of each chosen point [deg], within the winglet correction's
        twist range (:attr:`AeroModel.twist_range_deg`).
    """
    twist_min, twist_max = aircraft.aero.twist_range_deg
    sub = solution.take(choose)
    m = choose.size
    grid = np.linspace(twist_min, twist_max, GRID_POINTS)
    if m and twist_kernel.applies(aircraft, sub):
        return twist_kernel.search(aircraft, sub, kind=kind, grid=grid,
                                   stencils=REFINE_STENCILS_DEG, strategy=strategy,
                                   cost_index_kg_min=cost_index_kg_min,
                                   ground_speed=ground_speed)
    evaluate = _Candidates(aircraft, sub, kind=kind, code=strategy,
                           cost_index_kg_min=cost_index_kg_min, ground_speed=ground_speed)
    rows = np.arange(m)
    grid = np.broadcast_to(grid, (m, GRID_POINTS))
    values = evaluate(grid)
    xs, fs = [grid], [values]
    j = np.clip(np.argmin(values, axis=1), 1, GRID_POINTS - 2)
    stencil = np.stack((j - 1, j, j + 1), axis=1)
    vertex = _parabola_vertex(grid[rows[:, None], stencil], values[rows[:, None], stencil])
    for half_width in REFINE_STENCILS_DEG:
        centre = np.clip(vertex, twist_min + half_width, twist_max - half_width)
        x = centre[:, None] + np.array([-half_width, 0.0, half_width])
        f = evaluate(x)
        xs.append(x)
        fs.append(f)
        # the vertex may lie outside the stencil by up to one half-width
        vertex = np.clip(_parabola_vertex(x, f, extend=half_width), twist_min, twist_max)
    xs.append(vertex[:, None])
    fs.append(evaluate(vertex[:, None]))
    x_all, f_all = np.concatenate(xs, axis=1), np.concatenate(fs, axis=1)
    return x_all[rows, np.argmin(f_all, axis=1)]
