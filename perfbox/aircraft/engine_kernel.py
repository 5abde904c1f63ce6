"""The N1 that gives a thrust, compiled point by point (the optional ``fast`` extra, numba).

:meth:`perfbox.aircraft.engine.EngineModel.n1_for_thrust` inverts the thrust table
exactly: at each point it interpolates the thrust at every N1 node over (h, M, ΔISA),
then bisects the N1 columns for the cell that holds the thrust and interpolates in it.
In numpy that is a few dozen array operations per call, which for the few points of a
level-flight sweep cost far more than the arithmetic. This module does the same steps
one point at a time in code that numba compiles, in numpy's order of operations, so
that its N1 are those of numpy bit for bit. The twist search
(:mod:`perfbox.trim.twist_kernel`) calls the same functions for each level-flight
candidate's fuel flow.

:func:`rated_thrust_and_fuel_flow` does in one compiled call what a rated trim's
inputs take two table lookups for: the N1 of a thrust rating at (h, M, ΔISA), then the
thrust and fuel flow at that N1; :func:`level_state` what a trim with the thrust
unknown takes five for: the N1 of the thrust, the thrust and fuel flow there, the
N1 of MCR, and on a path the idle thrust. Both with the cells, fractions and
interpolation of :mod:`perfbox.tables.grid_kernel` (numpy's, operation for operation).

Which path runs is the process-wide choice of :mod:`perfbox.compiled`.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import compiled
from perfbox.tables import grid_kernel

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


class ThrustPack:
    """The thrust table as the compiled functions read it: its (h, M, ΔISA) grids one
    after the other [SI] and their sizes, its N1 nodes [%] and its values [N], flat
    (writable copies, so that one compiled signature serves every caller)."""

    def __init__(self, grids: list[FloatArray], n1_nodes: FloatArray,
                 values: FloatArray) -> None:
        self.grids = np.array(np.concatenate(grids), dtype=float)
        self.sizes = np.array([g.size for g in grids], dtype=np.intp)
        self.n1 = np.array(n1_nodes, dtype=float)
        self.values = np.array(np.reshape(values, -1), dtype=float)

    @classmethod
    def of(cls, engine: Any) -> ThrustPack:
        """The thrust table of an :class:`~perfbox.aircraft.engine.EngineModel`, packed
        once per engine model."""
        found = _PACKS.get(engine)
        if found is None:
            table = engine._thrust
            found = _PACKS[engine] = cls([np.asarray(g, dtype=float) for g in table.grids[:3]],
                                         engine._n1_nodes, table.values)
        return found


_PACKS: weakref.WeakKeyDictionary[Any, ThrustPack] = weakref.WeakKeyDictionary()


def _flat(x: Any, shape: tuple[int, ...], n: int) -> FloatArray:
    """A writable contiguous float array of the ``n`` points of ``shape``."""
    a = np.asarray(x, dtype=float)
    if a.shape == shape and a.flags.writeable and a.flags.c_contiguous:
        return a.reshape(n)
    return np.array(np.broadcast_to(a, shape), dtype=float).reshape(n)


def n1_for_thrust(engine: Any, altitude: Any, mach: Any, isa_dev: Any, thrust: Any,
                  shape: tuple[int, ...]) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """N1 [%] giving a thrust per engine [N], compiled, flat over the points of the
    arguments' broadcast ``shape``.

    The steps of :meth:`~perfbox.aircraft.engine.EngineModel.n1_for_thrust` under
    ``policy="clip"``: (h, M, ΔISA) clipped to the table, the thrust clipped to the
    point's range.

    Returns
    -------
    n1 : ndarray, shape (n,)
        N1 [%].
    outside : ndarray of bool, shape (n,)
        Where (h, M, ΔISA) lie outside the table's range (by more than 1e-9 of a span)
        or the thrust outside the point's range (its thrust at the lowest and the
        highest N1 node), NaN included: the points ``n1_for_thrust`` refuses under
        ``policy="raise"`` and makes NaN under ``"nan"``.
    """
    pack = ThrustPack.of(engine)
    n = math.prod(shape)
    return _compiled()(_flat(altitude, shape, n), _flat(mach, shape, n),
                       _flat(isa_dev, shape, n), _flat(thrust, shape, n), pack.grids,
                       pack.sizes, pack.n1, pack.values)


def rated_thrust_and_fuel_flow(rating: Any, pair: Any, altitude: FloatArray,
                               mach: FloatArray, isa_dev: FloatArray
                               ) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """N1 [%] of a rating and the thrust [N] and fuel flow [kg/s] per engine there, at
    flat points, compiled.

    As ``GridGroup.evaluate`` of the rating's group under ``policy="raise"``, then of
    the thrust and fuel-flow ``pair`` (a :class:`~perfbox.tables.grid.GridGroup` over
    h, M, ΔISA, N1) under ``"clip"``. None when a point lies outside the rating's table
    (the caller's numpy lookup then raises its error).
    """
    points = np.empty((3, altitude.size))
    points[0], points[1], points[2] = altitude, mach, isa_dev
    solve, table, engine = _compiled("_rated_points"), _arrays(rating), _arrays(pair)

    def part(a: int, b: int) -> tuple[Any, ...]:
        return solve(compiled.part_of(points, a, b), table, engine)

    parts = compiled.run_split(part, altitude.size)
    if not all(found[0] for found in parts):
        return None
    return compiled.joined([found[1:] for found in parts])


def level_state(pack: ThrustPack, mcr: Any, idle: Any, pair: Any, altitude: FloatArray,
                mach: FloatArray, isa_dev: FloatArray, thrust: FloatArray
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                           FloatArray | None] | None:
    """The engine state of trims with the thrust unknown, at flat points, compiled.

    As ``EngineModel.n1_for_thrust`` (``policy="clip"``) of the thrust per engine
    ``thrust`` [N], ``thrust_and_fuel_flow`` of the ``pair`` group there (``"clip"``),
    the ``mcr`` rating group (``"raise"``) and, unless ``idle`` is None, the idle
    thrust: the ``idle`` rating group (``"raise"``), then the pair's thrust at its N1
    (``"clip"``), each lookup clipping as its own numpy call would.

    Returns
    -------
    tuple or None
        N1 [%], the thrust [N] and fuel flow [kg/s] per engine there, the N1 of MCR [%]
        and the idle thrust per engine [N] (None without ``idle``); None when a point
        lies outside a rating's table (the caller's numpy lookup then raises).
    """
    n = altitude.size
    points = np.empty((3, n))
    points[0], points[1], points[2] = altitude, mach, isa_dev
    found = _compiled("_level_points")(
        points, np.array(thrust, dtype=float), pack.grids, pack.sizes, pack.n1, pack.values,
        _arrays(mcr), _arrays(idle if idle is not None else mcr), idle is not None,
        _arrays(pair))
    ok, n1, achieved, fuel, n1_mcr, idle_thrust = found
    if not ok:
        return None
    return n1, achieved, fuel, n1_mcr, idle_thrust if idle is not None else None


def _arrays(group: Any) -> tuple[Any, ...]:
    """A group as the compiled functions take it: its packed arrays
    (:func:`perfbox.tables.grid_kernel.packed`) and its bounds with their tolerance
    (``GridGroup._limits``, (axes, 2)), made once per group."""
    found = _ARRAYS.get(group)
    if found is None:
        found = _ARRAYS[group] = (*grid_kernel.packed(group).arrays(),
                                  np.array(group._limits, dtype=float))
    return found


_ARRAYS: weakref.WeakKeyDictionary[Any, tuple[Any, ...]] = weakref.WeakKeyDictionary()


# ------------------------------------------------------------------ compiling
_per_point = compiled.PerPoint()  # the per-point functions, compiled on first use
_driver: Callable[..., Any] | None = None
_INLINE = ("_thrust_nodes", "_n1_in_nodes", "_lookup_values", "_in_limits")
_FROM_GRID = ("_cell", "_locate_one", "_blend")
"""The table kernel's functions these call."""


def _compiled(driver: str = "_n1_points") -> Callable[..., Any]:
    """A compiled driver (:func:`_n1_points`, :func:`_rated_points` or
    :func:`_level_points`); the module's functions are compiled (or loaded from numba's
    cache) together, once."""
    global _driver
    if _driver is None:
        grid_kernel._compiled()
        compiled.jit_functions(globals(), _per_point.names, _INLINE,
                               imported={name: getattr(grid_kernel, name)
                                         for name in _FROM_GRID})
        _driver = globals()["_n1_points"]
    return globals()[driver]


# the plain functions until _compiled
_cell, _locate_one, _blend = grid_kernel._cell, grid_kernel._locate_one, grid_kernel._blend


# ------------------------------------------------------------------ per point
@_per_point
def _thrust_nodes(altitude: float, mach: float, isa_dev: float, grids: FloatArray,
                  sizes: IntArray, values: FloatArray, n_n1: int, out: FloatArray) -> bool:
    """The thrust per engine at every N1 node at one (h, M, ΔISA) into ``out``, as
    ``EngineModel._cells`` and ``_at_column`` form it: the 8 corners' weights, the
    product of (f or 1 − f) along h, M, ΔISA, and their sum in corner order.

    Returns whether the point lies in the grids' range (within 1e-9 of each span;
    False for NaN)."""
    index = np.empty(3, dtype=np.intp)
    frac = np.empty(3)
    start = 0
    inside = True
    for a in range(3):
        size = sizes[a]
        x = altitude if a == 0 else (mach if a == 1 else isa_dev)
        lo, hi = grids[start], grids[start + size - 1]
        tol = 1e-9 * (hi - lo)
        inside = inside and (x >= lo - tol) and (x <= hi + tol)
        x = lo if x < lo else (hi if x > hi else x)  # NaN stays NaN
        i = _cell(grids, start, size, 0.0, x)
        index[a] = i
        frac[a] = (x - grids[start + i]) / (grids[start + i + 1] - grids[start + i])
        start += size
    strides = (sizes[1] * sizes[2] * n_n1, sizes[2] * n_n1, n_n1)
    for col in range(n_n1):
        total = 0.0
        for corner in range(8):
            offset = 0
            weight = 1.0
            for a in range(3):
                bit = (corner >> (2 - a)) & 1
                offset += (index[a] + bit) * strides[a]
                weight = weight * (frac[a] if bit else 1.0 - frac[a])
            total += weight * values[offset + col]
        out[col] = total
    return inside


@_per_point
def _n1_in_nodes(thrust: float, thrust_nodes: FloatArray, n1_nodes: FloatArray) -> float:
    """The N1 [%] of a thrust per engine [N] among one point's ``thrust_nodes`` (the
    bisection of ``EngineModel.n1_for_thrust`` under ``policy="clip"``: the thrust
    clipped to the nodes' range, the bracketing cell halved to one, linear in it)."""
    top = n1_nodes.size - 1
    low, high = thrust_nodes[0], thrust_nodes[top]
    fc = min(max(thrust, low), high) if thrust == thrust else thrust
    lo, hi = 0, top
    f_lo, f_hi = low, high
    while hi - lo > 1:
        mid = (lo + hi) // 2
        f_mid = thrust_nodes[mid]
        if f_mid <= fc:
            lo, f_lo = mid, f_mid
        else:
            hi, f_hi = mid, f_mid
    return n1_nodes[lo] + (fc - f_lo) / (f_hi - f_lo) * (n1_nodes[hi] - n1_nodes[lo])


@_per_point
def _n1_points(altitude: FloatArray, mach: FloatArray, isa_dev: FloatArray,
               thrust: FloatArray, grids: FloatArray, sizes: IntArray, n1_nodes: FloatArray,
               values: FloatArray) -> tuple[Any, ...]:
    """:func:`n1_for_thrust` point by point (the arrays of :class:`ThrustPack`)."""
    n = altitude.size
    n1 = np.empty(n)
    outside = np.empty(n, dtype=np.bool_)
    nodes = np.empty(n1_nodes.size)
    top = n1_nodes.size - 1
    for k in range(n):
        inside = _thrust_nodes(altitude[k], mach[k], isa_dev[k], grids, sizes, values,
                               n1_nodes.size, nodes)
        f = thrust[k]
        outside[k] = not (inside and f >= nodes[0] and f <= nodes[top])
        n1[k] = _n1_in_nodes(f, nodes, n1_nodes)
    return n1, outside


@_per_point
def _lookup_values(x: FloatArray, clip: npt.NDArray[np.bool_], grids: FloatArray,
                   starts: IntArray, sizes: IntArray, inv_h: FloatArray, strides: IntArray,
                   offsets: IntArray, stack: FloatArray, frac: FloatArray, inv_dx: FloatArray,
                   v: FloatArray, g: FloatArray, out: FloatArray) -> None:
    """Every table of a packed group at one point ``x`` into ``out`` (values only), as
    :func:`perfbox.tables.grid_kernel._interpolate` does."""
    base = _locate_one(x, clip, grids, starts, sizes, inv_h, strides, frac, inv_dx)
    for t in range(stack.shape[0]):
        for c in range(offsets.size):
            v[c] = stack[t, base + offsets[c]]
        out[t] = _blend(v, frac, inv_dx, g, 0)


@_per_point
def _rated_points(points: FloatArray, rating: tuple[Any, ...], pair: tuple[Any, ...]
                  ) -> tuple[Any, ...]:
    """:func:`rated_thrust_and_fuel_flow` point by point: the rating group at (h, M,
    ΔISA), then the thrust and fuel-flow pair at (h, M, ΔISA, N1) (the groups as
    :func:`_arrays` gives them)."""
    n = points.shape[1]
    n1 = np.empty(n)
    thrust = np.empty(n)
    fuel = np.empty(n)
    if not _in_limits(points, 3, rating[7]):
        return False, n1, thrust, fuel
    _group_at(points, n1, rating, n1, n1[:0])
    _group_at(points, n1, pair, thrust, fuel)
    return True, n1, thrust, fuel


@_per_point
def _in_limits(points: FloatArray, rows: int, limits: FloatArray) -> bool:
    """Whether every point (the first ``rows`` rows of ``points``, one per axis) lies
    within a group's bounds (``GridGroup._limits``; False for NaN)."""
    for k in range(rows):
        for p in range(points.shape[1]):
            x = points[k, p]
            if not (x >= limits[k, 0] and x <= limits[k, 1]):
                return False
    return True


@_per_point
def _group_at(points: FloatArray, n1: FloatArray, group: tuple[Any, ...], out1: FloatArray,
              out2: FloatArray) -> None:
    """A group (as :func:`_arrays` gives it) at every point: over (h, M, ΔISA) a rating
    group, over (h, M, ΔISA, ``n1``) the thrust and fuel-flow pair; each axis clipped
    when some point lies outside it, as one numpy lookup clips. The first table into
    ``out1`` and, where ``out2`` has the points' size, the second into ``out2``."""
    grids, starts, sizes, inv_h, strides, offsets, stack, limits = group
    d, n = sizes.size, points.shape[1]
    clip = np.zeros(d, dtype=np.bool_)
    for p in range(n):
        for k in range(d):
            xk = points[k, p] if k < 3 else n1[p]
            if not (xk >= limits[k, 0] and xk <= limits[k, 1]):
                clip[k] = True
    x = np.empty(d)
    frac = np.empty(d)
    inv_dx = np.empty(d)
    v = np.empty(offsets.size)
    g = np.empty((1, offsets.size))
    out = np.empty(stack.shape[0])
    for p in range(n):
        for k in range(d):
            x[k] = points[k, p] if k < 3 else n1[p]
        _lookup_values(x, clip, grids, starts, sizes, inv_h, strides, offsets, stack, frac,
                       inv_dx, v, g, out)
        out1[p] = out[0]
        if out2.size == n:
            out2[p] = out[1]


@_per_point
def _level_points(points: FloatArray, thrust: FloatArray, grids: FloatArray,
                  sizes: IntArray, n1_nodes: FloatArray, values: FloatArray,
                  mcr: tuple[Any, ...], idle: tuple[Any, ...], with_idle: bool,
                  pair: tuple[Any, ...]) -> tuple[Any, ...]:
    """:func:`level_state` point by point (the thrust table of :class:`ThrustPack`; the
    groups as :func:`_arrays` gives them)."""
    n = points.shape[1]
    n1 = np.empty(n)
    achieved = np.empty(n)
    fuel = np.empty(n)
    n1_mcr = np.empty(n)
    idle_thrust = np.empty(n if with_idle else 0)
    if not _in_limits(points, 3, mcr[7]) or (with_idle and not _in_limits(points, 3, idle[7])):
        return False, n1, achieved, fuel, n1_mcr, idle_thrust
    nodes = np.empty(n1_nodes.size)
    for p in range(n):
        _thrust_nodes(points[0, p], points[1, p], points[2, p], grids, sizes, values,
                      n1_nodes.size, nodes)
        n1[p] = _n1_in_nodes(thrust[p], nodes, n1_nodes)
    _group_at(points, n1, mcr, n1_mcr, n1_mcr[:0])
    _group_at(points, n1, pair, achieved, fuel)
    if with_idle:
        n1_idle = np.empty(n)
        _group_at(points, n1_idle, idle, n1_idle, n1_idle[:0])
        _group_at(points, n1_idle, pair, idle_thrust, idle_thrust[:0])
    return True, n1, achieved, fuel, n1_mcr, idle_thrust
