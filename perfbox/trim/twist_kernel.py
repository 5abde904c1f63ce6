"""The winglet twist search compiled point by point (the optional ``fast`` extra, numba).

:func:`perfbox.trim.twist.optimise_twist` evaluates about twenty candidate twists at
every point of a batch, each by one Newton correction from the solved trim, in numpy
arrays of points × candidates. This module runs the same search one point at a time in
code that numba compiles: the same 9-point grid, parabola through the best grid point
and its neighbours, three parabolic refinements on the stencils of
:data:`~perfbox.trim.twist.REFINE_STENCILS_DEG` and the final vertex, the best candidate
seen winning (the first of equal ones). A candidate's objective is that of
:func:`perfbox.trim.twist.objective`. Its Newton correction is linear in the trim's
residuals, which are linear in the winglet increments, themselves polynomials in the twist
at the solved α (:meth:`~perfbox.aircraft.winglet.correction.WingletFit.twist_terms`): so
the corrected third unknown is a polynomial in the twist, whose coefficients are formed
once per point from the compiled trim kernel's residuals (:mod:`perfbox.trim.kernel`),
and each candidate evaluates it (:func:`_third_polynomial`). The numpy search forms every
candidate's residuals and correction anew; the two differ by rounding.

It covers what the trim kernel covers (:func:`applies`): γ or dV/dt as the third
unknown (a climb, an acceleration, an idle descent), and the thrust (level flight),
where each candidate's fuel flow is that of the N1 giving its thrust — the bisection
of :meth:`~perfbox.aircraft.engine.EngineModel.n1_for_thrust` over the point's thrust
at the N1 nodes, then the fuel-flow table. The numpy search stays the reference and is
what runs without numba or with ``set_kernel("numpy")``.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox import compiled
from perfbox.aircraft import engine_kernel
from perfbox.aircraft.aero import AeroModel
from perfbox.aircraft.engine import EngineModel
from perfbox.aircraft.winglet import kernel as winglet_kernel
from perfbox.aircraft.winglet.correction import WingletFit
from perfbox.tables import grid_kernel
from perfbox.trim import kernel
from perfbox.trim.balance import Problem, Unknown
from perfbox.units import DEG

if TYPE_CHECKING:
    from perfbox.aircraft.model import Aircraft
    from perfbox.trim.assembly import TrimSolution

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

KINDS = {"climb": 0, "accel": 1, "level": 2, "descent": 3}
"""Segment kinds, by their code in the compiled functions."""
_LEVEL, _DESCENT = KINDS["level"], KINDS["descent"]
_MIN_TIME, _MAX_DISTANCE, _MIN_FUEL, _MIN_COST = 1, 2, 3, 4
"""Strategy codes, those of :data:`perfbox.trim.twist.CODES` (a test checks)."""
_MACH, _CG, _WEIGHT, _QS = kernel.MACH, kernel.CG, kernel.WEIGHT, kernel.QS


def applies(aircraft: Aircraft, solution: TrimSolution) -> bool:
    """Whether the compiled search is in use and covers these trims: the compiled trim
    kernel is in use, the aircraft's winglet correction is a :class:`WingletFit`, the
    trims are of the clean aircraft with γ or dV/dt unknown, or the thrust with the
    table engine model (:class:`~perfbox.aircraft.engine.EngineModel`)."""
    if compiled.kernel_name() != "numba":
        return False
    s = solution.inputs
    aero = aircraft.aero
    unknowns = (Unknown.GAMMA, Unknown.DVDT) + (
        (Unknown.THRUST,) if isinstance(aircraft.engine, EngineModel) else ())
    return (s.config is None and s.unknown in unknowns
            and isinstance(aero, AeroModel) and isinstance(aero.winglet, WingletFit)
            and kernel._tables(aero) is not None)


def search(aircraft: Aircraft, solution: TrimSolution, *, kind: str, grid: FloatArray,
           stencils: tuple[float, ...], strategy: IntArray, cost_index_kg_min: FloatArray,
           ground_speed: FloatArray) -> FloatArray:
    """The best twist of every point of ``solution`` (where :func:`applies`).

    Parameters
    ----------
    aircraft : Aircraft
        The aircraft (its winglet correction a :class:`WingletFit`).
    solution : TrimSolution
        The solved trims whose twist is chosen.
    kind : {"climb", "accel", "level", "descent"}
        Segment kind (:func:`perfbox.trim.twist.objective`).
    grid : ndarray
        The coarse stage's candidates [deg], increasing, at least three.
    stencils : tuple of float
        Half-widths of the parabolic stages [deg].
    strategy : ndarray of int
        Strategy code of each point.
    cost_index_kg_min : ndarray
        Cost index of each point [kg/min].
    ground_speed : ndarray
        Ground speed at the solved trim [m/s].

    Returns
    -------
    ndarray
        The chosen twist of each point [deg].
    """
    s = solution.inputs
    fit = aircraft.aero.winglet
    assert isinstance(fit, WingletFit)
    problem = Problem(aircraft, s)
    m = s.size
    x0 = np.ascontiguousarray(solution.unknowns, dtype=float)
    r0, jac = problem.fun_jac(x0, np.arange(m))
    data, constants, tables = kernel.point_inputs(problem)
    twist_lo, twist_hi = fit.twist_range_deg
    level = s.unknown is Unknown.THRUST
    fuel_flow = np.zeros(m) if level else solution.fuel_flow  # (a candidate's own in level)
    per_point = np.stack([
        np.asarray(strategy, dtype=float), np.broadcast_to(cost_index_kg_min / 60.0, (m,)),
        ground_speed, s.tas, atm.rate_ratio_unchecked(s.altitude, s.isa_dev), solution.gamma,
        fuel_flow, s.altitude, s.isa_dev]).astype(float)
    engine = _Engine.of(aircraft) if level else _Engine.empty()
    solve = _compiled()
    r0, jac = np.ascontiguousarray(r0), np.ascontiguousarray(jac)
    horner, grid = np.ascontiguousarray(fit._horner), np.ascontiguousarray(grid, dtype=float)

    def part(a: int, b: int) -> FloatArray:
        def cut(values: FloatArray) -> FloatArray:
            return compiled.part_of(values, a, b)
        return solve(cut(x0), cut(r0), cut(jac), cut(data), kernel._UNKNOWN_CODE[s.unknown],
                     constants, tables, horner, fit.order_twist, fit.order_alpha,
                     float(fit.mach_range[0]), float(fit.mach_range[1]),
                     float(fit.twist_ref_deg), float(twist_lo), float(twist_hi),
                     float(fit.alpha_range_deg[0]), float(fit.alpha_range_deg[1]), grid,
                     np.array(stencils, dtype=float), KINDS[kind], cut(per_point),
                     *engine.arrays())

    return compiled.run_joined(part, m)


class _Engine:
    """The engine tables a level-flight candidate needs: the packed thrust table (the
    exact N1 inverse of :meth:`~perfbox.aircraft.engine.EngineModel.n1_for_thrust`,
    :class:`~perfbox.aircraft.engine_kernel.ThrustPack`) and the packed fuel-flow table
    (:mod:`perfbox.tables.grid_kernel`)."""

    def __init__(self, count: float, thrust: engine_kernel.ThrustPack, fuel: Any) -> None:
        self.count = float(count)
        self.thrust = thrust
        self.fuel = fuel

    @classmethod
    def of(cls, aircraft: Aircraft) -> _Engine:
        found = _ENGINES.get(aircraft.engine)
        if found is None:
            eng = aircraft.engine
            found = _ENGINES[eng] = cls(aircraft.engine_spec.count,
                                        engine_kernel.ThrustPack.of(eng),
                                        grid_kernel.packed(eng._single["fuel_flow"]))
        return found

    @classmethod
    def empty(cls) -> _Engine:
        return _EMPTY

    def arrays(self) -> tuple[Any, ...]:
        t = self.thrust
        return (self.count, t.grids, t.sizes, t.n1, t.values, *self.fuel.arrays())


_ENGINES: weakref.WeakKeyDictionary[Any, _Engine] = weakref.WeakKeyDictionary()
_EMPTY = _Engine(1.0, engine_kernel.ThrustPack([np.zeros(2)] * 3, np.zeros(2),
                                                np.zeros(16)), grid_kernel.Packed.blank(4))


# ------------------------------------------------------------------ compiling
_per_point = compiled.PerPoint()  # the per-point functions, compiled on first use
_driver: Callable[..., Any] | None = None
_INLINE = ("_vertex", "_objective", "_third_at", "_third_polynomial")
_FROM_KERNEL = ("_table_values", "_angles", "_combined", "_state", "_residual",
                "_newton_step")
"""The compiled trim kernel's functions the search calls (inlined into it)."""
_FROM_GRID = ("_locate_one", "_blend")
"""The table kernel's functions the level-flight candidates call."""
_FROM_ENGINE = ("_thrust_nodes", "_n1_in_nodes")
"""The N1 kernel's functions they call (:mod:`perfbox.aircraft.engine_kernel`)."""


def _compiled() -> Callable[..., Any]:
    """The compiled :func:`_search_points`, compiled (or loaded from numba's cache) once,
    after the trim kernel's functions (which it calls)."""
    global _driver
    if _driver is None:
        kernel._compiled()
        engine_kernel._compiled()
        winglet_kernel._compiled()
        imported = {name: getattr(kernel, name) for name in _FROM_KERNEL}
        imported["_mach_rows"] = winglet_kernel._mach_rows
        imported.update({name: getattr(grid_kernel, name) for name in _FROM_GRID})
        imported.update({name: getattr(engine_kernel, name) for name in _FROM_ENGINE})
        compiled.jit_functions(globals(), _per_point.names, _INLINE, imported=imported)
        _driver = globals()["_search_points"]
    return _driver


# the plain functions until _compiled
_table_values = kernel._table_values
_angles, _combined = kernel._angles, kernel._combined
_state, _residual, _newton_step = kernel._state, kernel._residual, kernel._newton_step
_locate_one, _blend = grid_kernel._locate_one, grid_kernel._blend
_thrust_nodes, _n1_in_nodes = engine_kernel._thrust_nodes, engine_kernel._n1_in_nodes
_mach_rows = winglet_kernel._mach_rows


# ------------------------------------------------------------------ per point
@_per_point
def _objective(code: int, kind: int, unknown: int, third: float, ci: float, gs0: float,
               tas: float, ratio: float, cos_gamma0: float, wf: float) -> float:
    """The objective of :func:`perfbox.trim.twist.objective` of one candidate whose trim
    has the third unknown ``third`` (γ [rad] or dV/dt [m/s^2]); ``inf`` where it is not
    finite. ``ci`` is the cost index [kg/s], ``cos_gamma0`` cos γ of the solved trim."""
    roc_p = dvdt = 0.0
    gs = gs0
    if unknown == 0:
        roc_p = tas * math.sin(third) * ratio
        gs = gs0 + tas * (math.cos(third) - cos_gamma0)
    else:
        dvdt = third
    if kind == _LEVEL:
        per = 1.0 / gs if gs > 0.0 else math.inf
        value = (wf + ci) * per if code == _MIN_COST else wf * per
    else:
        rate = dvdt if unknown == 1 else roc_p
        if kind == _DESCENT:
            rate = -roc_p
        per = 1.0 / rate if rate > 0.0 else math.inf
        if code == _MIN_TIME:
            value = per
        elif code == _MAX_DISTANCE:
            value = -gs * per if math.isfinite(per) else math.inf
        elif code == _MIN_FUEL:
            value = wf * per
        elif code == _MIN_COST:
            value = (wf + ci) * per
        else:
            value = 0.0
    return value if math.isfinite(value) else math.inf


@_per_point
def _third_polynomial(k: int, q: FloatArray, n_twist: int, p_alpha: int, alpha_lo: float,
                      alpha_hi: float, clean: tuple[Any, ...],
                      angles: tuple[float, float, float, float], state: tuple[Any, ...],
                      x0: FloatArray, r0: FloatArray, jac: FloatArray, data: FloatArray,
                      constants: FloatArray, coeffs: FloatArray) -> float:
    """The third unknown after one Newton correction from the solved trim ``x0`` of point
    ``k``, as a polynomial in the twist offset x [deg]: returns its constant term and fills
    ``coeffs[j]`` with the coefficient of x^(j+1) (j < ``n_twist``).

    A candidate's correction is exactly this polynomial: the winglet terms are polynomials
    in x with no constant term (``WingletFit.twist_terms``: Horner over the twist powers
    of the point's Mach polynomials ``q``), the increments ΔC_L, ΔC_D, ΔC_M are linear in
    the terms at the solved α (clipped to the fit's range and continued along the
    tangent, as :func:`perfbox.trim.kernel._winglet`), the coefficients about the CG and
    the residuals linear in the increments (:func:`perfbox.trim.kernel._combined`,
    :func:`perfbox.trim.kernel._residual`), and the correction linear in the residuals
    (the Jacobian of the solved trim). So each candidate costs a polynomial's value
    instead of the residuals and the correction formed again; the two differ by
    rounding.
    """
    w, qs = data[_WEIGHT, k], data[_QS, k]
    cl, cd, _, cm_cg, dx = _combined(constants, clean[0], clean[2], clean[4], clean[8],
                                     clean[10], angles, data[_CG, k])
    r = _residual(state, w, qs, cl, cd, cm_cg)
    j = ((jac[0, 0, k], jac[0, 1, k], jac[0, 2, k]), (jac[1, 0, k], jac[1, 1, k], jac[1, 2, k]),
         (jac[2, 0, k], jac[2, 1, k], jac[2, 2, k]))
    base = _newton_step(j, (r[0] - r0[0, k], r[1] - r0[1, k], r[2] - r0[2, k]))[2]
    # the correction per unit ΔC_L, ΔC_D, ΔC_M (their residuals' partial derivatives)
    ca, sa = angles[2], angles[3]
    per_cl = _newton_step(j, (0.0, qs / w, dx * ca))[2]
    per_cd = _newton_step(j, (-qs / w, 0.0, dx * sa))[2]
    per_cm = _newton_step(j, (0.0, 0.0, 1.0))[2]
    # the α weights of the terms: a^l, and along the tangent outside the fit's range
    alpha_deg = x0[0, k] * (1.0 / DEG)
    a = min(max(alpha_deg, alpha_lo), alpha_hi)
    ext = alpha_deg - a
    for jj in range(n_twist):
        total = 0.0
        for c in range(3):
            per = per_cl if c == 0 else (per_cd if c == 1 else per_cm)
            row = (c * n_twist + jj) * (p_alpha + 1)
            value = 0.0
            power = 1.0  # a^l
            below = 0.0  # a^(l-1)
            for l in range(p_alpha + 1):
                value += q[row + l] * (power + ext * l * below)
                below = power
                power *= a
            total += per * value
        coeffs[jj] = total
    return x0[2, k] + base


@_per_point
def _third_at(twist: float, coeffs: FloatArray, n_twist: int, twist_ref: float,
              twist_lo: float, twist_hi: float, third0: float) -> float:
    """The third unknown after one Newton correction at a candidate twist [deg]: the
    polynomial of :func:`_third_polynomial` (``third0``, ``coeffs``) at the twist's offset,
    the twist clipped to the fit's range."""
    x = (twist_lo if twist < twist_lo else (twist_hi if twist > twist_hi else twist)
         ) - twist_ref
    acc = coeffs[n_twist - 1]
    for j in range(n_twist - 2, -1, -1):
        acc = acc * x + coeffs[j]
    return third0 + acc * x


@_per_point
def _fuel_flow_at(thrust: float, thrust_nodes: FloatArray, n1_nodes: FloatArray,
                  fuel_at: FloatArray, fuel_clip: npt.NDArray[np.bool_], f_grids: FloatArray,
                  f_starts: IntArray, f_sizes: IntArray, f_inv_h: FloatArray,
                  f_strides: IntArray, f_offsets: IntArray, f_stack: FloatArray,
                  scratch: FloatArray) -> float:
    """Fuel flow per engine [kg/s] at the N1 that gives ``thrust`` per engine [N]: the
    bisection of ``EngineModel.n1_for_thrust`` (``policy="clip"``) over the point's
    ``thrust_nodes``, then the fuel-flow table at (h, M, ΔISA, N1) (``fuel_at`` holds
    the point's h, M, ΔISA and receives the N1)."""
    fuel_at[3] = _n1_in_nodes(thrust, thrust_nodes, n1_nodes)
    d = fuel_at.size
    frac, inv_dx = scratch[:d], scratch[d:2 * d]
    corners = f_offsets.size
    v = scratch[2 * d:2 * d + corners]
    base = _locate_one(fuel_at, fuel_clip, f_grids, f_starts, f_sizes, f_inv_h, f_strides,
                       frac, inv_dx)
    for c in range(corners):
        v[c] = f_stack[0, base + f_offsets[c]]
    return _blend(v, frac, inv_dx, scratch[2 * d + corners:].reshape((1, -1)), 0)


@_per_point
def _vertex(x0: float, x1: float, x2: float, f0: float, f1: float, f2: float,
            extend: float) -> float:
    """The vertex of the parabola through three points, as
    :func:`perfbox.trim.twist._parabola_vertex` forms it for one row."""
    num = (x1 - x0) ** 2 * (f1 - f2) - (x1 - x2) ** 2 * (f1 - f0)
    den = (x1 - x0) * (f1 - f2) - (x1 - x2) * (f1 - f0)
    vertex = x1 - 0.5 * num / den
    best, f_best = x0, f0  # the first of the smallest
    if f1 < f_best:
        best, f_best = x1, f1
    if f2 < f_best:
        best = x2
    convex = (math.isfinite(vertex) and den * ((x2 - x1) * (x1 - x0)) > 0.0
              and math.isfinite(f0) and math.isfinite(f1) and math.isfinite(f2))
    if not convex:
        return best
    lo = min(x0, x1, x2) - extend
    hi = max(x0, x1, x2) + extend
    return min(max(vertex, lo), hi)


@_per_point
def _search_points(x0: FloatArray, r0: FloatArray, jac: FloatArray, data: FloatArray,
                   unknown: int, constants: FloatArray, tables: FloatArray,
                   horner: FloatArray, n_twist: int, p_alpha: int, mach_lo: float,
                   mach_hi: float, twist_ref: float, twist_lo: float, twist_hi: float,
                   alpha_lo: float, alpha_hi: float, grid: FloatArray, stencils: FloatArray,
                   kind: int, per_point: FloatArray, engine_count: float, e_grids: FloatArray,
                   e_sizes: IntArray, n1_nodes: FloatArray, e_values: FloatArray,
                   f_grids: FloatArray, f_starts: IntArray, f_sizes: IntArray,
                   f_inv_h: FloatArray, f_strides: IntArray, f_offsets: IntArray,
                   f_stack: FloatArray) -> FloatArray:
    """The search of :func:`perfbox.trim.twist.optimise_twist`, point by point.

    Parameters
    ----------
    x0, r0 : ndarray, shape (3, n)
        The solved trims' unknowns and their residuals.
    jac : ndarray, shape (3, 3, n)
        Their Jacobians.
    data, unknown, constants, tables
        As :func:`perfbox.trim.kernel._residual_jacobian`.
    horner : ndarray
        The fit's Mach-polynomial matrix (``WingletFit._horner``).
    n_twist, p_alpha : int
        The fit's twist and α orders.
    mach_lo, mach_hi, twist_ref, twist_lo, twist_hi, alpha_lo, alpha_hi : float
        The fit's Mach range, reference twist and twist range [deg], α range [deg].
    grid, stencils : ndarray
        The coarse candidates and the refinements' half-widths [deg].
    kind : int
        Segment kind (:data:`KINDS`).
    per_point : ndarray, shape (9, n)
        Strategy code, cost index [kg/s], ground speed [m/s], TAS [m/s], T_std/T [-],
        γ [rad], fuel flow [kg/s], pressure altitude [m] and ΔISA [K] of each point.
    engine_count, e_grids, e_sizes, n1_nodes, e_values
        With the thrust unknown: the number of engines, the thrust table's (h, M, ΔISA)
        grids (one after the other) and their sizes, its N1 nodes [%] and values [N].
    f_grids, f_starts, f_sizes, f_inv_h, f_strides, f_offsets, f_stack
        The fuel-flow table (:class:`perfbox.tables.grid_kernel.Packed`).

    Returns
    -------
    ndarray, shape (n,)
        The chosen twist [deg].
    """
    n = x0.shape[1]
    out = np.empty(n)
    q = np.empty(horner.shape[0])
    powers = np.empty(horner.shape[1])
    coeffs = np.empty(n_twist)
    n_grid, n_stages = grid.size, stencils.size
    values = np.empty(n_grid)
    centre = half = 0.0
    i = 0
    xs = np.empty(3)
    fs = np.empty(3)
    thrust_nodes = np.empty(n1_nodes.size)
    fuel_at = np.empty(4)
    fuel_clip = np.ones(4, dtype=np.bool_)
    scratch = np.empty(8 + 2 * f_offsets.size)
    for k in range(n):
        # the point's Mach polynomial of every (coefficient, twist power, α power)
        mach_point = data[_MACH, k]
        mach = mach_lo if mach_point < mach_lo else (
            mach_hi if mach_point > mach_hi else mach_point)
        _mach_rows(horner, mach, powers, q)
        clean = _table_values(tables, constants, x0[0, k], x0[1, k], mach_point)
        angles = _angles(clean[6], x0[0, k])
        state = _state(x0[0, k], x0[2, k], data, k, unknown, constants)
        third0 = _third_polynomial(k, q, n_twist, p_alpha, alpha_lo, alpha_hi, clean, angles,
                                   state, x0, r0, jac, data, constants, coeffs)
        cos_gamma0 = math.cos(per_point[5, k])
        code, fuel_flow = int(per_point[0, k]), per_point[6, k]
        if unknown == 2:
            _thrust_nodes(per_point[7, k], mach_point, per_point[8, k], e_grids, e_sizes,
                          e_values, n1_nodes.size, thrust_nodes)
            fuel_at[0], fuel_at[1], fuel_at[2] = per_point[7, k], mach_point, per_point[8, k]
        # one evaluation site (compiled once): the grid, each stencil, the last vertex
        best_x, best_f = grid[0], math.inf
        vertex = 0.0
        for e in range(n_grid + 3 * n_stages + 1):
            if e < n_grid:
                x = grid[e]
            elif e < n_grid + 3 * n_stages:
                stage, i = divmod(e - n_grid, 3)
                half = stencils[stage]
                if i == 0:
                    centre = min(max(vertex, grid[0] + half), grid[-1] - half)
                # centre - half, centre + 0, centre + half
                x = xs[i] = centre + (i - 1.0) * half
            else:
                x = vertex
            # the candidate's objective: its trim by one Newton correction, with the thrust
            # unknown the fuel flow of its thrust's N1
            third = _third_at(x, coeffs, n_twist, twist_ref, twist_lo, twist_hi, third0)
            wf = fuel_flow
            if unknown == 2:
                wf = engine_count * _fuel_flow_at(
                    third / engine_count, thrust_nodes, n1_nodes, fuel_at, fuel_clip, f_grids,
                    f_starts, f_sizes, f_inv_h, f_strides, f_offsets, f_stack, scratch)
            f = _objective(code, kind, unknown, third, per_point[1, k], per_point[2, k],
                           per_point[3, k], per_point[4, k], cos_gamma0, wf)
            if e == 0 or f < best_f:  # the first of the smallest
                best_x, best_f = x, f
            if e < n_grid:
                values[e] = f
                if e == n_grid - 1:  # the parabola through the best and its neighbours
                    j = 0
                    for i in range(1, n_grid):
                        if values[i] < values[j]:
                            j = i
                    j = min(max(j, 1), n_grid - 2)
                    vertex = _vertex(grid[j - 1], grid[j], grid[j + 1], values[j - 1],
                                     values[j], values[j + 1], 0.0)
            elif e < n_grid + 3 * n_stages:
                fs[i] = f
                if i == 2:  # the vertex may lie outside the stencil by one half-width
                    vertex = min(max(_vertex(xs[0], xs[1], xs[2], fs[0], fs[1], fs[2], half),
                                     grid[0]), grid[-1])
        out[k] = best_x
    return out
