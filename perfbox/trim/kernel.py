"""A compiled per-point trim solver (the optional ``fast`` extra, numba).

:func:`perfbox.trim.solver.newton_batch` solves a batch of trims with numpy: every
iteration is a few hundred array operations on the active points, so for the trim's
small systems the cost is mostly the operations' own overhead. This module does the
same damped Newton iteration one point at a time in code that numba compiles: the
same start, step limit (the whole step scaled), up to four step halvings while the
largest scaled residual does not fall, the same tolerance on every scaled residual,
the same iteration limit, and a singular Jacobian leaves the point unconverged. The
residuals and the analytic Jacobian are those of
:meth:`perfbox.trim.balance.Problem.evaluate` with γ, dV/dt, the thrust or the
speedbrake deflection as the third unknown, the table lookups those of
:class:`perfbox.tables.grid.GridGroup` under the ``"clip"`` policy and the winglet
increments those of :meth:`perfbox.aircraft.winglet.correction.WingletFit.delta_at`.
With a configuration (flaps, gear, speedbrakes) its increments are those of
:meth:`perfbox.aircraft.configuration.ConfigurationSet.coefficient_increments`: the
flap and speedbrake tables looked up at each evaluation by the per-point cell search
and blend of :mod:`perfbox.tables.grid_kernel`, the gear's (which depend on the Mach
number alone) once per point before the iteration. The numpy path stays the
reference: the scipy method and the scipy fallback of the points that do not converge
are solved by it, and so is everything when numba is not installed.

Which path solves is the process-wide choice of :mod:`perfbox.compiled`
(:func:`set_kernel`, ``PERFBOX_KERNEL``); numba is imported, and the kernel compiled (or
loaded from numba's cache beside this file), on the first solve that uses it.

The per-point functions below are plain Python until :func:`_compiled` hands them to
numba; each works on one point, so every point's result is independent of its batch.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from perfbox import compiled
from perfbox.aircraft.aero import AeroModel
from perfbox.aircraft.configuration import ConfigurationSet
from perfbox.aircraft.winglet.correction import TwistTerms, WingletFit
from perfbox.compiled import (  # noqa: F401  (the choice, where it was first)
    ENVIRONMENT,
    KERNELS,
    kernel_name,
    numba_available,
    set_kernel,
)
from perfbox.tables import grid_kernel
from perfbox.tables.grid_kernel import _blend, _cell, _inside_one, _locate_one
from perfbox.trim.balance import Unknown
from perfbox.trim.solver import BatchSolution
from perfbox.units import DEG

if TYPE_CHECKING:
    from perfbox.trim.balance import Problem

FloatArray = npt.NDArray[np.float64]

_UNKNOWN_CODE = {Unknown.GAMMA: 0, Unknown.DVDT: 1, Unknown.THRUST: 2, Unknown.SPEEDBRAKE: 3}
"""The third unknowns the kernel solves for, by their code in the compiled functions."""


def applies(problem: Problem) -> bool:
    """Whether the compiled kernel is in use and solves this problem.

    It solves the trims of an :class:`AeroModel` whose tail tables resolve into slices
    at δ_elev = 0, at the baseline twist or with the winglet terms of a
    :class:`WingletFit`: clean (no configuration) with γ, dV/dt or the thrust as the
    third unknown, or with the flaps, gear and speedbrakes of a
    :class:`~perfbox.aircraft.configuration.ConfigurationSet` (increments over (setting,
    α, M), (M) and (deflection, α, M)) with any of the four, the speedbrake deflection
    included.
    """
    if kernel_name() != "numba":
        return False
    s = problem.s
    if s.unknown not in _UNKNOWN_CODE:
        return False
    if s.config is None:
        if s.unknown is Unknown.SPEEDBRAKE:  # (numpy's Problem needs a configuration too)
            return False
    elif not isinstance(problem.configs, ConfigurationSet) or _config_tables(
            problem.configs) is None:
        return False
    aero = problem.ac.aero
    if not isinstance(aero, AeroModel):
        return False
    if problem.twist_terms is None:
        if s.twist_deg is not None:  # a correction without twist terms: numpy's delta
            return False
    elif not (isinstance(aero.winglet, WingletFit) and isinstance(problem.twist_terms,
                                                                 TwistTerms)):
        return False
    return _tables(aero) is not None


# ------------------------------------------------------------------ the inputs
_TABLES: weakref.WeakKeyDictionary[AeroModel, FloatArray | None] = weakref.WeakKeyDictionary()

_ORDER = ("cl_wb", "cd_wb", "cm_wb", "downwash", "cl_ht", "cd_ht")
"""The tables of the kernel, by their number in :func:`_tables`."""

HEADER = 8
"""Numbers per table at the head of :func:`_tables`' array."""


def _tables(aero: AeroModel) -> FloatArray | None:
    """The six 2-D tables of the kernel in one array (a compiled call passes it at the
    cost of one reference).

    Table ``t`` of :data:`_ORDER` is described by the numbers ``HEADER t`` ...
    ``HEADER t + 6``: where its first grid starts and its length, where its second grid
    starts and its length, where its values start (row-major over the two grids), and
    the inverse spacing of each grid (0 where the grid is not uniform: the same test as
    :class:`~perfbox.tables.grid.GridGroup`'s), and 1 where the table has the grids of
    the one before it and is looked up at the same point (the wing-body tables at (α, M),
    the tail tables at (α_ht, M)), else 0. The wing-body tables over (α, M) as they
    are; the tail tables as the model's slices at δ_elev = 0
    (:meth:`AeroModel._tail_groups`). None when the tail tables do not resolve into 2-D
    slices there.
    """
    if aero in _TABLES:
        return _TABLES[aero]
    groups = list(aero._wb_groups) + list(aero._tail_groups(np.asarray(0.0)))
    packed = None
    if all(len(group.grids) == 2 for group in groups):
        found: dict[str, tuple[Any, ...]] = {}
        for group in groups:
            g0, g1 = (np.asarray(g, dtype=float) for g in group.grids)
            inv_h = [(g.size - 1) / (g[-1] - g[0]) if uniform and g.size > 2 else 0.0
                     for g, uniform in zip((g0, g1), group.uniform, strict=True)]
            for name, column in zip(group.names, group.columns, strict=True):
                found[name] = (g0, g1, np.asarray(column, dtype=float), *inv_h)
        head = np.zeros(HEADER * len(_ORDER))
        parts = [head]
        start = head.size
        for t, name in enumerate(_ORDER):
            g0, g1, values, inv_h0, inv_h1 = found[name]
            before = found[_ORDER[t - 1]]
            same = t not in (0, 4) and np.array_equal(g0, before[0]) and np.array_equal(
                g1, before[1]) and (inv_h0, inv_h1) == before[3:]
            head[HEADER * t:HEADER * (t + 1)] = (start, g0.size, start + g0.size, g1.size,
                                                 start + g0.size + g1.size, inv_h0, inv_h1,
                                                 float(same))
            parts += [g0, g1, values]
            start += g0.size + g1.size + values.size
        packed = np.concatenate(parts)
    _TABLES[aero] = packed
    return packed


ConfigTables = tuple[tuple[npt.NDArray[Any], ...], tuple[npt.NDArray[Any], ...]]

_CONFIG_TABLES: weakref.WeakKeyDictionary[ConfigurationSet, ConfigTables | None] = (
    weakref.WeakKeyDictionary())


_BLANK_CONFIG: ConfigTables = (grid_kernel.Packed.blank(3).arrays(),
                               grid_kernel.Packed.blank(3).arrays())
"""The placeholder of a clean problem's configuration tables (the same array types, so
that the driver keeps one compiled signature)."""


def _config_tables(configs: ConfigurationSet) -> ConfigTables | None:
    """The flap and speedbrake groups of a configuration set as the compiled lookup reads
    them (:func:`perfbox.tables.grid_kernel.packed`), in one pair: the flaps over
    (setting, α, M), the speedbrakes over (deflection, α, M), each three tables ΔC_L,
    ΔC_D, ΔC_M. None unless both have three axes and the gear's one (its increments are
    looked up per point before the iteration, :func:`point_inputs`)."""
    if configs in _CONFIG_TABLES:
        return _CONFIG_TABLES[configs]
    groups = (configs._flaps, configs._speedbrakes)
    found: ConfigTables | None = None
    if all(len(group.grids) == 3 and len(group.names) == 3 for group in groups) and len(
            configs._gear.grids) == 1:
        flaps, brakes = (grid_kernel.packed(group).arrays() for group in groups)
        found = (flaps, brakes)
    _CONFIG_TABLES[configs] = found
    return found


# rows of the per-point inputs
(MACH, CG, WEIGHT, QS, QSC, MASS, KV1, KW, THRUST, GAMMA, MOMENT, INERTIA, FLAP, BRAKE,
 GEAR, GEAR_CL, GEAR_CD, GEAR_CM, GEAR_IN) = range(19)


def _gear_rows(configs: ConfigurationSet, mach: FloatArray, gear: npt.NDArray[np.bool_]
               ) -> FloatArray:
    """The gear increments ΔC_L, ΔC_D, ΔC_M about x_ref at each point's Mach (zeros with
    the gear up) and whether the point is in the gear table's range or the gear up (1/0),
    rows (4, n): as :meth:`ConfigurationSet._lookup` finds them, by the compiled lookup
    (:func:`perfbox.tables.grid_kernel._interpolate`), the Mach clipped to the table."""
    n = mach.size
    rows = np.zeros((4, n))
    rows[3] = 1.0
    if gear.any():
        group = configs._gear
        found = grid_kernel.packed(group)
        points = np.ascontiguousarray(mach, dtype=float).reshape(1, n)
        values, _ = grid_kernel._compiled()(points, _CLIP_ONE, *found.arrays(), 0)
        rows[:3] = np.where(gear, values, 0.0)
        lo, hi = group._limits[0]
        rows[3] = ((mach >= lo) & (mach <= hi)) | ~gear
    return rows


_CLIP_ONE = np.ones(1, dtype=np.bool_)
"""The gear lookup's clip flag (its one axis clipped, as the trim kernel's lookups)."""


def _flat(values: npt.NDArray[Any], n: int) -> npt.NDArray[Any]:
    """A configuration's array at ``n`` points (flat already, or broadcast from one)."""
    return values.reshape(n) if values.size == n else np.broadcast_to(values, (n,))


def point_inputs(problem: Problem) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The arrays the compiled functions read a problem from (where :func:`applies`).

    Returns
    -------
    data : ndarray, shape (19, n)
        The per-point inputs, rows :data:`MACH` ... :data:`GEAR_IN`: those of the clean
        trim, then the configuration's flap setting and speedbrake deflection [rad] and
        whether the gear is down (1/0), and the gear's increments (:func:`_gear_rows`);
        zeros (ones for :data:`GEAR_IN`) for a clean problem.
    constants : ndarray, shape (9,)
        φ_T [rad], d_T [m], k, k_x, k_z [-], i_t [rad], x_ref [% MAC], the configuration
        tables' moment reference [% MAC] and the largest deflection the speedbrake table
        is looked up at [rad] (beyond it the increments continue linearly, as
        :meth:`ConfigurationSet._lookup` continues them).
    tables : ndarray
        The tables of :func:`_tables`.
    """
    s = problem.s
    n = s.size
    aero = problem.ac.aero
    tables = _tables(aero)
    assert tables is not None
    data = np.zeros((19, n))
    for row, values in enumerate((s.mach, s.cg_pct_mac, problem.weight, problem.qs,
                                  problem.qsc, s.mass, problem.kv1, s.wind_factor, s.thrust,
                                  s.gamma, problem.moment, problem.inertia)):
        if values is not None:
            data[row] = values
    af = aero.airframe
    x_ref_config = sb_top = 0.0
    configs = problem.configs
    if s.config is None:
        data[GEAR_IN] = 1.0
    else:
        assert isinstance(configs, ConfigurationSet)
        cfg = s.config
        data[FLAP] = _flat(cfg.flap_deg, n) * DEG
        data[BRAKE] = _flat(cfg.speedbrake_deg, n) * DEG
        gear = _flat(cfg.gear_down, n)
        data[GEAR] = gear
        data[GEAR_CL:] = _gear_rows(configs, np.asarray(s.mach, dtype=float), gear)
        x_ref_config = configs.x_ref_pct_mac
        sb_top = configs._sb_top * (1.0 - 1e-12)
    constants = np.array([problem.phi, problem.d_t, aero._k, aero._kx, aero._kz,
                          aero._incidence, af.x_ref_pct_mac, x_ref_config, sb_top],
                         dtype=float)
    return data, constants, tables


@dataclass(frozen=True)
class Prepared:
    """A problem as the compiled solver reads it (:func:`prepare`).

    ``data`` (19, n) holds the per-point inputs (:func:`point_inputs`); ``g`` the winglet
    terms (a (1, 3, 1) placeholder without them, ``twist`` False); ``config`` the
    configuration's tables (a placeholder of the same types for a clean problem).
    """

    data: FloatArray
    constants: FloatArray
    tables: FloatArray
    unknown: int
    max_step: FloatArray
    tol: float
    max_iter: int
    twist: bool
    g: FloatArray
    alpha_lo_deg: float
    alpha_hi_deg: float
    configured: bool
    config: ConfigTables

    def args(self, start: int, stop: int) -> tuple[Any, ...]:
        """The arguments of the compiled solver after ``x0`` for the points
        ``start:stop``."""
        cut = compiled.part_of
        return (cut(self.data, start, stop), self.unknown, self.max_step, self.tol,
                self.max_iter, self.constants, self.tables, self.twist,
                cut(self.g, start, stop) if self.twist else self.g, self.alpha_lo_deg,
                self.alpha_hi_deg, self.configured, self.config)


def prepare(problem: Problem, max_step: FloatArray, *, tol: float, max_iter: int = 40
            ) -> Prepared:
    """The arrays and settings the compiled solver reads a problem from (where
    :func:`applies`); ``max_step``, ``tol`` and ``max_iter`` as :func:`newton`."""
    s = problem.s
    aero = problem.ac.aero
    data, constants, tables = point_inputs(problem)
    n = s.size
    terms = problem.twist_terms
    if terms is None:
        g, alpha_range, twist = np.zeros((1, 3, 1)), (0.0, 0.0), False
    else:
        assert isinstance(aero.winglet, WingletFit)
        g = np.array(terms.g, dtype=float, order="C")
        if terms.nan is not None:  # NaN terms give NaN increments, as delta_at's mask
            g[:, :, np.broadcast_to(terms.nan, (n,))] = np.nan
        alpha_range, twist = aero.winglet.alpha_range_deg, True
    config = _BLANK_CONFIG
    if s.config is not None:
        assert isinstance(problem.configs, ConfigurationSet)
        found = _config_tables(problem.configs)
        assert found is not None
        config = found
    return Prepared(data=data, constants=constants, tables=tables,
                    unknown=_UNKNOWN_CODE[s.unknown],
                    max_step=np.ascontiguousarray(max_step, dtype=float), tol=float(tol),
                    max_iter=int(max_iter), twist=twist, g=g,
                    alpha_lo_deg=float(alpha_range[0]), alpha_hi_deg=float(alpha_range[1]),
                    configured=s.config is not None, config=config)


def newton(problem: Problem, x0: FloatArray, max_step: FloatArray, *, tol: float,
           max_iter: int = 40) -> BatchSolution:
    """Solve a problem with the compiled kernel (where :func:`applies`).

    Parameters
    ----------
    problem : Problem
        The trims; its ``in_range`` is set at each point's solution.
    x0 : ndarray, shape (3, n)
        Initial unknowns.
    max_step : ndarray, shape (3,)
        Largest change of each unknown in one iteration.
    tol : float
        Convergence tolerance on every scaled residual.
    max_iter : int
        Iteration limit.

    Returns
    -------
    BatchSolution
        As :func:`perfbox.trim.solver.newton_batch` returns it.
    """
    prepared = prepare(problem, max_step, tol=tol, max_iter=max_iter)
    solve = _compiled()
    x0 = np.ascontiguousarray(x0, dtype=float)

    def part(a: int, b: int) -> tuple[Any, ...]:
        return solve(compiled.part_of(x0, a, b), *prepared.args(a, b))

    x, residual, converged, iterations, in_range, _ = compiled.run_joined(part,
                                                                       problem.s.size)
    problem.in_range[:] = in_range
    return BatchSolution(x=x, residual=residual, converged=converged, iterations=iterations)


_per_point = compiled.PerPoint()  # the per-point functions, compiled on first use
_driver: Callable[..., Any] | None = None
_INLINE = ("_locate", "_lookup", "_polynomial", "_max_abs", "_newton_step",
           "_winglet", "_table_values", "_angles", "_combined",
           "_coefficients", "_state", "_residual", "_residual_jacobian", "_increments")
"""Inlined by numba into their callers: a compiled call that passes arrays counts their
references (atomic operations), which costs more than most of these functions
themselves. The driver evaluates the residuals at one place, and the lookups of a
kind of table are one loop, so that each is compiled once. :func:`_increments` (the
configuration's lookups, called only for a configured problem) is inlined too: as a call
it passed its two groups' tables and its work arrays (some twenty arrays) at every
evaluation, and the configured iterations took 3x the time they take inlined (the
approach decelerations of 500 whole flights, 49,000 trims: 96 ms against 32 ms in the
kernel, on a two-core machine), for a first compile about 3 s longer."""


def _compiled() -> Callable[..., Any]:
    """The compiled :func:`_newton_points`, compiled (or loaded from numba's cache) once
    (:func:`perfbox.compiled.jit_functions`), with the table kernel's cell search,
    bounds test and multilinear blend."""
    global _driver
    if _driver is None:
        grid_kernel._compiled()
        compiled.jit_functions(globals(), _per_point.names, _INLINE, imported={
            name: getattr(grid_kernel, name)
            for name in ("_cell", "_locate_one", "_inside_one", "_blend")})
        _driver = globals()["_newton_points"]
    return _driver


# ------------------------------------------------------------------ per point
@_per_point
def _locate(tables: FloatArray, t: int, x0: float, x1: float) -> tuple[Any, ...]:
    """The cell of a point in a table's grids, under the ``"clip"`` policy of
    :class:`perfbox.tables.grid.GridGroup`.

    In range within 1e-9 of each axis's span; the coordinates clipped to the grid (NaN
    stays NaN and propagates); the fractions and the inverse width as its ``_locate``
    forms them.

    Parameters
    ----------
    tables : ndarray
        The tables of :func:`_tables`.
    t : int
        The table's number.
    x0, x1 : float
        The point [SI].

    Returns
    -------
    tuple
        The cell (i, j), the fractions (f0, f1) in it, 1 / its width along the first
        axis [per SI unit], and whether the point is in the table's range.
    """
    head = HEADER * t
    s0, n0 = int(tables[head]), int(tables[head + 1])
    s1, n1 = int(tables[head + 2]), int(tables[head + 3])
    lo0, hi0, lo1, hi1 = tables[s0], tables[s0 + n0 - 1], tables[s1], tables[s1 + n1 - 1]
    tol0, tol1 = 1e-9 * (hi0 - lo0), 1e-9 * (hi1 - lo1)
    inside = (x0 >= lo0 - tol0) and (x0 <= hi0 + tol0) and (x1 >= lo1 - tol1) and (
        x1 <= hi1 + tol1)
    x0 = lo0 if x0 < lo0 else (hi0 if x0 > hi0 else x0)
    x1 = lo1 if x1 < lo1 else (hi1 if x1 > hi1 else x1)
    i = _cell(tables, s0, n0, tables[head + 5], x0)
    j = _cell(tables, s1, n1, tables[head + 6], x1)
    inv0 = 1.0 / (tables[s0 + i + 1] - tables[s0 + i])
    inv1 = 1.0 / (tables[s1 + j + 1] - tables[s1 + j])
    return i, j, (x0 - tables[s0 + i]) * inv0, (x1 - tables[s1 + j]) * inv1, inv0, inside


@_per_point
def _lookup(tables: FloatArray, t: int, x0: float, x1: float, previous: tuple[Any, ...]
            ) -> tuple[float, float, tuple[Any, ...]]:
    """Bilinear value and slope along the first axis of one 2-D table.

    The operations of :func:`perfbox.tables.grid._multilinear` in its order.

    Parameters
    ----------
    tables : ndarray
        The tables of :func:`_tables`.
    t : int
        The table's number.
    x0, x1 : float
        The point [SI].
    previous : tuple
        The cell (:func:`_locate`) of the previous table at the same point: used when
        the tables share their grids (the header says so), as a
        :class:`~perfbox.tables.grid.GridGroup` finds the cell once for its tables.

    Returns
    -------
    value, slope0 : float
        The value and its derivative along the first axis [per SI unit].
    cell : tuple
        The cell of the point (:func:`_locate`).
    """
    head = HEADER * t
    cell = previous if tables[head + 7] != 0.0 else _locate(tables, t, x0, x1)
    i, j, f0, f1, inv0 = cell[0], cell[1], cell[2], cell[3], cell[4]
    n1 = int(tables[head + 3])
    a = int(tables[head + 4]) + i * n1 + j  # the corner (i, j); (i + 1, j) is a row on
    low = tables[a] + (tables[a + 1] - tables[a]) * f1
    high = tables[a + n1] + (tables[a + n1 + 1] - tables[a + n1]) * f1
    step = high - low
    return low + step * f0, step * inv0, cell


@_per_point
def _polynomial(g: FloatArray, c: int, k: int, a: float, ext: float) -> tuple[float, float]:
    """Value and slope [per deg] of the polynomial ``sum_l g[l, c, k] a^l`` by Horner's
    rule, continued along its tangent by ``ext`` [deg] (the steps of ``delta_at``)."""
    p = g.shape[0] - 1
    value = g[p, c, k]
    slope = g[p, c, k] * float(p)
    for l in range(p - 1, -1, -1):
        value = value * a + g[l, c, k]
        if l > 0:
            slope = slope * a + g[l, c, k] * float(l)
    if ext != 0.0:
        value = value + slope * ext
    return value, slope


@_per_point
def _winglet(g: FloatArray, k: int, alpha: float, alpha_lo_deg: float, alpha_hi_deg: float
             ) -> tuple[float, float, float, float, float, float]:
    """Winglet increments of one point as :meth:`WingletFit.delta_at` gives them.

    The polynomial in α [deg] of the point's terms ``g[:, :, k]``, α clipped to the
    fit's range [deg] and continued along the tangent outside (NaN terms, of a twist
    outside the fit under ``policy="nan"``, give NaN increments and slopes).

    Returns
    -------
    tuple of float
        (ΔC_L, ΔC_D, ΔC_M, and their derivatives per radian).
    """
    alpha_deg = alpha * (1.0 / DEG)
    a = alpha_deg
    if a < alpha_lo_deg:
        a = alpha_lo_deg
    elif a > alpha_hi_deg:
        a = alpha_hi_deg
    ext = alpha_deg - a
    v_cl, s_cl = _polynomial(g, 0, k, a, ext)
    v_cd, s_cd = _polynomial(g, 1, k, a, ext)
    v_cm, s_cm = _polynomial(g, 2, k, a, ext)
    per_rad = 1.0 / DEG
    return v_cl, v_cd, v_cm, s_cl * per_rad, s_cd * per_rad, s_cm * per_rad


@_per_point
def _table_values(tables: FloatArray, constants: FloatArray, alpha: float, dstab: float,
                  mach: float) -> tuple[Any, ...]:
    """The six tables at one point: the wing-body tables at (α, M), then the tail tables
    at (α_ht, M), with α_ht = α − ε + δ_stab + i_t.

    Returns
    -------
    tuple
        C_L,wb, C_D,wb, C_M,wb, ε and their α slopes, then C_L,ht, C_D,ht and their α_ht
        slopes, as (value, slope) pairs in that order, and whether every table was
        evaluated in its range.
    """
    cell = (0, 0, 0.0, 0.0, 0.0, True)  # (no previous cell for the first table)
    cl_w = dcl_w = cd_w = dcd_w = cm_w = dcm_w = eps = de_da = 0.0
    in_range = True
    for t in range(4):
        value, slope, cell = _lookup(tables, t, alpha, mach, cell)
        in_range = in_range and cell[5]
        if t == 0:
            cl_w, dcl_w = value, slope
        elif t == 1:
            cd_w, dcd_w = value, slope
        elif t == 2:
            cm_w, dcm_w = value, slope
        else:
            eps, de_da = value, slope
    a_ht = alpha - eps + dstab + constants[5]
    cell = (0, 0, 0.0, 0.0, 0.0, True)
    cl_h = dclh_dah = cd_h = dcdh_dah = 0.0
    for t in range(4, 6):
        value, slope, cell = _lookup(tables, t, a_ht, mach, cell)
        in_range = in_range and cell[5]
        if t == 4:
            cl_h, dclh_dah = value, slope
        else:
            cd_h, dcdh_dah = value, slope
    return (cl_w, dcl_w, cd_w, dcd_w, cm_w, dcm_w, eps, de_da, cl_h, dclh_dah, cd_h,
            dcdh_dah, in_range)


@_per_point
def _angles(eps: float, alpha: float) -> tuple[float, float, float, float]:
    """cos ε, sin ε, cos α, sin α (which :func:`_combined` takes)."""
    return math.cos(eps), math.sin(eps), math.cos(alpha), math.sin(alpha)


@_per_point
def _combined(constants: FloatArray, cl_w: float, cd_w: float, cm_w: float, cl_h: float,
              cd_h: float, angles: tuple[float, float, float, float], cg: float
              ) -> tuple[Any, ...]:
    """C_L, C_D and C_M about the CG of the wing-body coefficients (with any winglet
    increments) and the tail's, as :meth:`perfbox.aircraft.aero.AeroModel.coefficients`
    combines them; ``angles`` are those of the downwash ε and α (:func:`_angles`).

    Returns
    -------
    tuple
        C_L, C_D, C_M (about the reference point), C_M,cg and the CG's offset from the
        reference point [MAC], which the slopes use.
    """
    kk, kx, kz = constants[2], constants[3], constants[4]
    ce, se, ca, sa = angles
    l_cos, d_sin, d_cos, l_sin = cl_h * ce, cd_h * se, cd_h * ce, cl_h * se
    cl = cl_w + kk * (l_cos - d_sin)
    cd = cd_w + kk * (d_cos + l_sin)
    cm = cm_w + kz * (d_cos - l_sin) - kx * (l_cos + d_sin)
    dx = (cg - constants[6]) / 100.0
    cm_cg = cm + dx * (cl * ca + cd * sa)
    return cl, cd, cm, cm_cg, dx


@_per_point
def _coefficients(tables: FloatArray, constants: FloatArray, twist: bool, g: FloatArray,
                  alpha_lo_deg: float, alpha_hi_deg: float, k: int, alpha: float,
                  dstab: float, mach: float, cg: float) -> tuple[Any, ...]:
    """C_L, C_D, C_M about the CG and their α and δ_stab derivatives at one point.

    As :meth:`perfbox.aircraft.aero.AeroModel.coefficients` (``policy="clip"``, δ_elev =
    0, the winglet increments of the point's terms when ``twist``), term by term.

    Parameters
    ----------
    tables : ndarray
        The tables of :func:`_tables`.
    constants : ndarray
        φ_T [rad], d_T [m], k, k_x, k_z [-], i_t [rad], x_ref [% MAC].
    twist : bool
        Whether the winglet terms ``g`` apply (else they are a placeholder).
    g, alpha_lo_deg, alpha_hi_deg
        The winglet terms (see :func:`_winglet`).
    k : int
        The point's index among the terms.
    alpha, dstab : float
        Angle of attack and stabiliser angle [rad].
    mach, cg : float
        Mach number [-], centre of gravity [% MAC].

    Returns
    -------
    tuple
        C_L, C_D, C_M,cg, their α derivatives, their δ_stab derivatives [1/rad], and
        whether every table was evaluated in its range.
    """
    (cl_w, dcl_w, cd_w, dcd_w, cm_w, dcm_w, eps, de_da, cl_h, dclh_dah, cd_h, dcdh_dah,
     in_range) = _table_values(tables, constants, alpha, dstab, mach)
    if twist:
        d_cl, d_cd, d_cm, dd_cl, dd_cd, dd_cm = _winglet(g, k, alpha, alpha_lo_deg,
                                                         alpha_hi_deg)
        cl_w, cd_w, cm_w = cl_w + d_cl, cd_w + d_cd, cm_w + d_cm
        dcl_w, dcd_w, dcm_w = dcl_w + dd_cl, dcd_w + dd_cd, dcm_w + dd_cm
    angles = _angles(eps, alpha)
    ce, se, ca, sa = angles
    cl, cd, _, cm_cg, dx = _combined(constants, cl_w, cd_w, cm_w, cl_h, cd_h, angles, cg)
    kk, kx, kz = constants[2], constants[3], constants[4]
    # d/d alpha: alpha_ht' = 1 - eps', (cos eps)' = -sin eps eps', (sin eps)' = cos eps eps'
    dah_da = 1.0 - de_da
    dclh, dcdh = dclh_dah * dah_da, dcdh_dah * dah_da
    dce, dse = -se * de_da, ce * de_da
    dl_cos = dclh * ce + cl_h * dce
    dd_cos = dcdh * ce + cd_h * dce
    d_sin_a, d_sin_b = dcdh * se, cd_h * dse
    l_sin_a, l_sin_b = dclh * se, cl_h * dse
    dcl_da = dcl_w + kk * (dl_cos - d_sin_a - d_sin_b)
    dcd_da = dcd_w + kk * (dd_cos + l_sin_a + l_sin_b)
    dcm_da = dcm_w + kz * (dd_cos - l_sin_a - l_sin_b) - kx * (dl_cos + d_sin_a + d_sin_b)
    dcmcg_da = dcm_da + dx * (dcl_da * ca - cl * sa + dcd_da * sa + cd * ca)
    # d/d dstab: alpha_ht' = 1, eps' = 0
    l_cos_s, d_sin_s = dclh_dah * ce, dcdh_dah * se
    d_cos_s, l_sin_s = dcdh_dah * ce, dclh_dah * se
    dcl_ds = kk * (l_cos_s - d_sin_s)
    dcd_ds = kk * (d_cos_s + l_sin_s)
    dcm_ds = kz * (d_cos_s - l_sin_s) - kx * (l_cos_s + d_sin_s)
    dcmcg_ds = dcm_ds + dx * (dcl_ds * ca + dcd_ds * sa)
    return (cl, cd, cm_cg, dcl_da, dcd_da, dcmcg_da, dcl_ds, dcd_ds, dcmcg_ds, in_range)


@_per_point
def _increments(config: Any, work: Any, data: FloatArray, k: int, unknown: int, u: float,
                alpha: float, constants: FloatArray) -> tuple[Any, ...]:
    """The configuration's increments at one point, moment about the CG, and their slopes,
    as :meth:`perfbox.aircraft.configuration.ConfigurationSet.coefficient_increments`
    (``policy="clip"``) forms them, term by term.

    The flaps' increments (looked up where the setting is not 0), the gear's (down), the
    speedbrakes' (where the deflection is not 0: the trim's unknown ``u`` when
    ``unknown`` is 3, else the configuration's) at the deflection held within the table
    and continued linearly beyond it along their deflection slope; with the speedbrake
    unknown at 0, their deflection slopes alone. The table lookups are those of
    :mod:`perfbox.tables.grid_kernel` (the cell, the fractions, the blend).

    Parameters
    ----------
    config : tuple
        The flap and speedbrake groups (:func:`_config_tables`).
    work : tuple of ndarray
        Room for one point's lookup: its coordinates (3,), the clip flags (3,, all
        True), fractions (3,), 1/Δx (3,), cell corners (8,), slopes (2, 8) and the sums
        (9,).
    data : ndarray, shape (19, n)
        The per-point inputs (:func:`point_inputs`).
    k : int
        The point.
    unknown : int
        The third unknown's code (3: the speedbrake deflection ``u`` [rad]).
    alpha : float
        Angle of attack [rad].
    constants : ndarray
        As :func:`point_inputs`.

    Returns
    -------
    tuple
        ΔC_L, ΔC_D, ΔC_M,cg, their α derivatives, their speedbrake derivatives [1/rad],
        and whether every table looked up was evaluated in its range.
    """
    x, clip, frac, inv_dx, v, grad, acc = work
    sb = u if unknown == 3 else data[BRAKE, k]
    top = constants[8]
    held = 0.0 if sb < 0.0 else sb  # (NaN stays NaN)
    held = top if held > top else held
    beyond = sb - held
    acc[:] = 0.0  # the increments ΔC_L, ΔC_D, ΔC_M, their α slopes, their δ_sb slopes
    inside = True
    # one loop over the two groups of 3-D tables, so that the lookup is compiled once
    for group in range(2):
        if group == 1 and data[GEAR, k] != 0.0:
            for t in range(3):
                acc[t] = acc[t] + data[GEAR_CL + t, k]
            inside = inside and data[GEAR_IN, k] != 0.0
        setting = data[FLAP, k] if group == 0 else sb
        added = setting != 0.0
        if not (added or (group == 1 and unknown == 3)):
            continue
        grids, starts, sizes, inv_h, strides, offsets, stack = config[group]
        x[0] = setting if group == 0 else held
        x[1] = alpha
        x[2] = data[MACH, k]
        if added:
            inside = inside and _inside_one(x, grids, starts, sizes)
        base = _locate_one(x, clip, grids, starts, sizes, inv_h, strides, frac, inv_dx)
        for t in range(stack.shape[0]):
            for c in range(offsets.size):
                v[c] = stack[t, base + offsets[c]]
            value = _blend(v, frac, inv_dx, grad, 2)
            if added:
                acc[t] = acc[t] + value
                acc[3 + t] = acc[3 + t] + grad[1, 0]
            if group == 1:
                acc[6 + t] = acc[6 + t] + grad[0, 0]
                if added:  # continued beyond the held deflection
                    acc[t] = acc[t] + grad[0, 0] * beyond
    cl, cd, cm, a_cl, a_cd, a_cm, s_cl, s_cd, s_cm = (acc[0], acc[1], acc[2], acc[3], acc[4],
                                                      acc[5], acc[6], acc[7], acc[8])
    dx = (data[CG, k] - constants[7]) / 100.0
    ca, sa = math.cos(alpha), math.sin(alpha)
    cm_cg = cm + dx * (cl * ca + cd * sa)
    a_cm_cg = a_cm + dx * (a_cl * ca - cl * sa + a_cd * sa + cd * ca)
    s_cm_cg = s_cm + dx * (s_cl * ca + s_cd * sa)
    return cl, cd, cm_cg, a_cl, a_cd, a_cm_cg, s_cl, s_cd, s_cm_cg, inside


@_per_point
def _state(alpha: float, u: float, data: FloatArray, k: int, unknown: int,
           constants: FloatArray) -> tuple[Any, ...]:
    """The terms of the trim equations at one point that do not depend on the
    aerodynamic coefficients.

    Returns
    -------
    tuple
        The thrust [N], T cos(α + φ_T), T sin(α + φ_T) [N], W sin γ (k_v1 + k_w cos γ),
        W cos γ [N], the inertia term m dV/dt [N] and the thrust's moment coefficient [-],
        then sin γ, cos γ, cos(α + φ_T), sin(α + φ_T), which the Jacobian uses.
    """
    w, qsc, mass = data[WEIGHT, k], data[QSC, k], data[MASS, k]
    kv1, kw = data[KV1, k], data[KW, k]
    thrust, gamma = data[THRUST, k], data[GAMMA, k]
    moment, inertia = data[MOMENT, k], data[INERTIA, k]
    if unknown == 2:
        thrust = u
        moment = thrust * constants[1] / qsc
    elif unknown == 0:
        gamma = u
    elif unknown == 1:
        inertia = mass * u
    ta = alpha + constants[0]
    cos_ta, sin_ta = math.cos(ta), math.sin(ta)
    sin_g, cos_g = math.sin(gamma), math.cos(gamma)
    return (thrust, thrust * cos_ta, thrust * sin_ta, w * sin_g * (kv1 + kw * cos_g),
            w * cos_g, inertia, moment, sin_g, cos_g, cos_ta, sin_ta)


@_per_point
def _residual(state: tuple[Any, ...], w: float, qs: float, cl: float, cd: float,
              cm_cg: float) -> tuple[float, float, float]:
    """The scaled residuals of the trim equations from :func:`_state` and the
    coefficients: (1) and (2) divided by the weight, (3) the moment coefficient."""
    _, t_cos, t_sin, weight_x, weight_z, inertia, moment = state[:7]
    lift = qs * cl
    drag = qs * cd
    r1 = t_cos - drag - weight_x - inertia
    r2 = t_sin + lift - weight_z
    return (r1 / w, r2 / w, cm_cg - moment)


@_per_point
def _residual_jacobian(alpha: float, dstab: float, u: float, data: FloatArray, k: int,
                       unknown: int, constants: FloatArray, tables: FloatArray, twist: bool,
                       g: FloatArray, alpha_lo_deg: float, alpha_hi_deg: float,
                       configured: bool, increments: tuple[Any, ...]) -> tuple[Any, ...]:
    """Scaled residuals and Jacobian of the trim equations at one point.

    As :meth:`perfbox.trim.balance.Problem.evaluate`: (1) and (2) scaled by the weight,
    (3) the moment coefficient; with a configuration its increments added to the clean
    coefficients (:func:`_increments`).

    Parameters
    ----------
    alpha, dstab : float
        Angle of attack and stabiliser angle [rad].
    u : float
        The third unknown: γ [rad], dV/dt [m/s^2], the thrust [N] or the speedbrake
        deflection [rad], by ``unknown`` 0, 1, 2, 3.
    data : ndarray, shape (19, n)
        The per-point inputs, rows :data:`MACH` ... :data:`GEAR_IN`.
    k : int
        The point.
    configured : bool
        Whether the problem has a configuration.
    increments : tuple
        Its increments at the point (:func:`_increments`; unused without one).

    Other parameters are those of :func:`_coefficients`.

    Returns
    -------
    residual : (float, float, float)
    jacobian : tuple of three (float, float, float)
        The rows ∂residual_i/∂(α, δ_stab, u).
    in_range : bool
        Whether every table was evaluated in its range.
    """
    (cl, cd, cm, dcl_da, dcd_da, dcm_da, dcl_ds, dcd_ds, dcm_ds,
     in_range) = _coefficients(tables, constants, twist, g, alpha_lo_deg, alpha_hi_deg, k,
                               alpha, dstab, data[MACH, k], data[CG, k])
    i_cl, i_cd, i_cm, a_cl, a_cd, a_cm, sb_cl, sb_cd, sb_cm, inside = increments
    if configured:
        cl, cd, cm = cl + i_cl, cd + i_cd, cm + i_cm
        dcl_da, dcd_da, dcm_da = dcl_da + a_cl, dcd_da + a_cd, dcm_da + a_cm
        in_range = in_range and inside
    w, qs, qsc, mass = data[WEIGHT, k], data[QS, k], data[QSC, k], data[MASS, k]
    kv1, kw = data[KV1, k], data[KW, k]
    state = _state(alpha, u, data, k, unknown, constants)
    residual = _residual(state, w, qs, cl, cd, cm)
    thrust = state[0]
    sin_g, cos_g, cos_ta, sin_ta = state[7], state[8], state[9], state[10]
    d_t = constants[1]
    row1 = ((-thrust * sin_ta - qs * dcd_da) / w, -qs * dcd_ds / w)
    row2 = ((thrust * cos_ta + qs * dcl_da) / w, qs * dcl_ds / w)
    row3 = (dcm_da, dcm_ds)
    if unknown == 0:
        third = (-cos_g * kv1 - kw * (cos_g * cos_g - sin_g * sin_g), sin_g, 0.0)
    elif unknown == 1:
        third = (-mass / w, 0.0, 0.0)
    elif unknown == 3:
        third = (-qs * sb_cd / w, qs * sb_cl / w, sb_cm)
    else:
        third = (cos_ta / w, sin_ta / w, -d_t / qsc)
    jacobian = ((row1[0], row1[1], third[0]), (row2[0], row2[1], third[1]),
                (row3[0], row3[1], third[2]))
    return residual, jacobian, in_range


@_per_point
def _max_abs(r: tuple[float, float, float]) -> float:
    """The largest |r_i|, NaN when any is NaN (as numpy's ``max``)."""
    m = abs(r[0])
    for v in (abs(r[1]), abs(r[2])):
        if v > m or v != v:  # a NaN stays
            m = v
    return m


@_per_point
def _newton_step(jac: Any, r: tuple[float, float, float]) -> tuple[float, float, float]:
    """The Newton step: ``J step = -r`` solved by Cramer's rule as
    :func:`perfbox.trim.solver.solve_3x3` does (not finite where J is singular)."""
    (a, b, c), (d, e, f), (g, h, k) = jac
    r0, r1, r2 = -r[0], -r[1], -r[2]
    ek_fh = e * k - f * h
    fg_dk = f * g - d * k
    dh_eg = d * h - e * g
    det = a * ek_fh + b * fg_dk + c * dh_eg
    inv = 1.0 / det
    return ((ek_fh * r0 + (c * h - b * k) * r1 + (b * f - c * e) * r2) * inv,
            (fg_dk * r0 + (a * k - c * g) * r1 + (c * d - a * f) * r2) * inv,
            (dh_eg * r0 + (b * g - a * h) * r1 + (a * e - b * d) * r2) * inv)


@_per_point
def _newton_points(x0: FloatArray, data: FloatArray, unknown: int, max_step: FloatArray,
                   tol: float, max_iter: int, constants: FloatArray, tables: FloatArray,
                   twist: bool, g: FloatArray, alpha_lo_deg: float, alpha_hi_deg: float,
                   configured: bool, config: Any) -> tuple[Any, ...]:
    """The damped Newton iteration of :func:`perfbox.trim.solver.newton_batch`, point by point.

    Parameters
    ----------
    x0 : ndarray, shape (3, n)
        Initial unknowns.
    data, unknown, constants, tables, twist, g, alpha_lo_deg, alpha_hi_deg, configured, config
        As :func:`_residual_jacobian`.
    max_step : ndarray, shape (3,)
        Largest change of each unknown in one iteration (the whole step is scaled).
    tol : float
        Convergence tolerance on every scaled residual.
    max_iter : int
        Iteration limit.

    Returns
    -------
    x, residual : ndarray, shape (3, n)
    converged : ndarray of bool, shape (n,)
    iterations : ndarray of int, shape (n,)
    in_range : ndarray of bool, shape (n,)
        In the tables at the point's last evaluation (its ``x``).
    jacobian : ndarray, shape (3, 3, n)
        The Jacobian there (``[i, j]``: of residual i in unknown j), which the twist search
        of the compiled passes starts from.
    """
    n = x0.shape[1]
    x_out = np.empty((3, n))
    r_out = np.empty((3, n))
    jac_out = np.empty((3, 3, n))
    converged = np.zeros(n, dtype=np.bool_)
    iterations = np.zeros(n, dtype=np.int64)
    in_range = np.zeros(n, dtype=np.bool_)
    limit0, limit1, limit2 = max_step[0], max_step[1], max_step[2]
    work = (np.empty(3), np.ones(3, dtype=np.bool_), np.empty(3), np.empty(3), np.empty(8),
            np.empty((2, 8)), np.empty(9))  # one point's configuration lookup (_increments)
    none = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True)  # (a clean problem's)
    for k in range(n):
        # One evaluation site (the functions it calls are compiled into it once): the
        # start, then each trial point, accepted when its largest residual is smaller or
        # after the fourth halving of its step.
        trial = (x0[0, k], x0[1, k], x0[2, k])
        x, r, jac, inside = trial, (0.0, 0.0, 0.0), ((0.0, 0.0, 0.0),) * 3, False
        r_max = math.inf
        s0 = s1 = s2 = 0.0
        halvings = -1  # -1: the start is being evaluated
        done = False
        count = 0
        while True:
            increments = none
            if configured:
                increments = _increments(config, work, data, k, unknown, trial[2], trial[0],
                                         constants)
            r_new, jac_new, inside_new = _residual_jacobian(
                trial[0], trial[1], trial[2], data, k, unknown, constants, tables, twist, g,
                alpha_lo_deg, alpha_hi_deg, configured, increments)
            new_max = _max_abs(r_new)
            if halvings in (0, 1, 2, 3) and not new_max < r_max:
                halvings += 1  # no better: halve the step
                s0, s1, s2 = s0 * 0.5, s1 * 0.5, s2 * 0.5
                trial = (x[0] + s0, x[1] + s1, x[2] + s2)
                continue
            x, r, jac, r_max, inside = trial, r_new, jac_new, new_max, inside_new
            if halvings >= 0:
                count += 1
            if count >= max_iter:
                break
            if r_max < tol:  # every residual below tol (False for NaN)
                done = True
                break
            s0, s1, s2 = _newton_step(jac, r)
            if not (np.isfinite(s0) and np.isfinite(s1) and np.isfinite(s2)):
                break  # singular: left to the fallback
            # the largest share of its limit, NaN-propagating as numpy's max and maximum
            scale = _max_abs((abs(s0) / limit0, abs(s1) / limit1, abs(s2) / limit2))
            scale = scale if not scale < 1.0 else 1.0
            s0, s1, s2 = s0 / scale, s1 / scale, s2 / scale
            trial = (x[0] + s0, x[1] + s1, x[2] + s2)
            halvings = 0
        for i in range(3):
            x_out[i, k] = x[i]
            r_out[i, k] = r[i]
            for j in range(3):
                jac_out[i, j, k] = jac[i][j]
        converged[k] = done
        iterations[k] = count
        in_range[k] = inside
    return x_out, r_out, converged, iterations, in_range, jac_out
