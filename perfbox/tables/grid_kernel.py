"""The table lookups of :class:`~perfbox.tables.grid.GridGroup` compiled point by point.

:meth:`GridGroup.evaluate_stacked` interpolates a group's tables at flat points with a
few dozen numpy operations per call, whatever the number of points: for the trim's many
small batches the operations' own cost dominates, and for large ones their temporaries.
With the compiled kernels in use (:mod:`perfbox.compiled`) it hands the
interpolation to :func:`evaluate`, which does the same per point in code that numba
compiles: the same cell (at a node, the cell above it; NaN, the first), the same
fractions, the axes interpolated from the last to the first as ``low + (high − low) f``
on the pairs of corners, each slope ``(high − low) / Δx`` at its own axis carried
through the later ones like the values — so the results are numpy's, operation for
operation. The bounds test, the ``"raise"`` error and the ``"nan"`` policy's blanking
stay in numpy (:meth:`GridGroup.evaluate_stacked`).
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import compiled

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]


class Packed:
    """A group's grids, cell strides, corner offsets and values as the compiled lookup
    reads them."""

    def __init__(self, group: Any) -> None:
        grids = [np.asarray(g, dtype=float) for g in group.grids]
        self.grids = np.ascontiguousarray(np.concatenate(grids))
        sizes = [g.size for g in grids]
        self.starts = np.cumsum([0, *sizes[:-1]]).astype(np.intp)
        self.sizes = np.asarray(sizes, dtype=np.intp)
        # 1/spacing of a uniform grid (0: bisection), the test of GridGroup.uniform
        self.inv_h = np.array([(g.size - 1) / (g[-1] - g[0]) if u and g.size > 2 else 0.0
                               for g, u in zip(grids, group.uniform, strict=True)])
        self.strides = np.asarray(group.strides, dtype=np.intp)
        self.offsets = np.ascontiguousarray(group._offsets.reshape(-1))
        self.stack = group._stack

    def arrays(self) -> tuple[npt.NDArray[Any], ...]:
        """The arrays the compiled lookups take, in their order: grids, starts, sizes,
        inv_h, strides, offsets, stack."""
        return (self.grids, self.starts, self.sizes, self.inv_h, self.strides, self.offsets,
                self.stack)

    @classmethod
    def blank(cls, d: int) -> Packed:
        """A placeholder of ``d`` axes (for a compiled call that does not look it up)."""
        out = cls.__new__(cls)
        out.grids, out.inv_h = np.zeros(2 * d), np.zeros(d)
        out.starts = np.arange(0, 2 * d, 2, dtype=np.intp)
        out.sizes = np.full(d, 2, dtype=np.intp)
        out.strides = np.ones(d, dtype=np.intp)
        out.offsets = np.zeros(1 << d, dtype=np.intp)
        out.stack = np.zeros((1, 1 << d))
        return out


def packed(group: Any) -> Packed:
    """The arrays of a :class:`~perfbox.tables.grid.GridGroup` the compiled lookup reads
    (made once per group)."""
    found = _PACKED.get(group)
    if found is None:
        found = _PACKED[group] = Packed(group)
    return found


_PACKED: weakref.WeakKeyDictionary[Any, Packed] = weakref.WeakKeyDictionary()


def evaluate(group: Any, coords: list[FloatArray], clip: list[bool], slopes: int
             ) -> tuple[FloatArray, FloatArray]:
    """Interpolate every table of a group at flat points, compiled.

    Parameters
    ----------
    group : GridGroup
        The tables (:class:`perfbox.tables.grid.GridGroup`, which calls this).
    coords : list of ndarray
        One (n,) array per axis [SI].
    clip : list of bool
        Per axis, whether the coordinates are clipped to the grid first (where some
        point lies outside it, as :meth:`GridGroup._locate` does).
    slopes : int
        The slopes along the first ``slopes`` axes are computed.

    Returns
    -------
    values : ndarray, shape (tables, n)
    slopes : ndarray, shape (slopes, tables, n)
    """
    found = packed(group)
    points = np.ascontiguousarray(np.stack(np.broadcast_arrays(*coords)), dtype=float)
    return _compiled()(points, np.asarray(clip, dtype=np.bool_), *found.arrays(), slopes)


# ------------------------------------------------------------------ compiling
_per_point = compiled.PerPoint()  # the per-point functions, compiled on first use
_INLINE = ("_cell", "_locate_one", "_inside_one", "_blend")
_driver: Callable[..., Any] | None = None


def _compiled() -> Callable[..., Any]:
    """The compiled :func:`_interpolate`, compiled (or loaded from numba's cache) once."""
    global _driver
    if _driver is None:
        compiled.jit_functions(globals(), _per_point.names, _INLINE)
        _driver = globals()["_interpolate"]
    return _driver


# ------------------------------------------------------------------ per point
@_per_point
def _cell(grids: FloatArray, start: int, size: int, inv_h: float, x: float) -> int:
    """Cell of ``x`` (inside the grid ``grids[start:start + size]``): the number of
    interior nodes at or below it.

    As :func:`perfbox.tables.grid.cell_index`: at a node, the cell above it; from the
    top interior node on, the last cell; NaN, the first (the clip path's convention).
    On a uniform grid (``inv_h`` = 1/spacing > 0) the cell is computed and corrected
    by one either way, else found by bisection.
    """
    top = size - 2
    if not x == x:
        return 0
    if inv_h > 0.0:
        # (conditional expressions, not branches: they compile to selects)
        i = int((x - grids[start]) * inv_h)
        i = top if i > top else i
        i = 0 if i < 0 else i
        up = grids[start + min(i + 1, top + 1)] <= x
        i = i + 1 if up and i < top else i
        down = grids[start + i] > x
        return i - 1 if down and i > 0 else i
    lo, hi = 0, top  # the answer lies in [lo, hi]
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if grids[start + mid] <= x:
            lo = mid
        else:
            hi = mid - 1
    return lo


@_per_point
def _locate_one(x: FloatArray, clip: npt.NDArray[np.bool_], grids: FloatArray,
                starts: IntArray, sizes: IntArray, inv_h: FloatArray, strides: IntArray,
                frac: FloatArray, inv_dx: FloatArray) -> int:
    """The cell of one point ``x`` (d,): its fractions and 1/Δx into ``frac`` and
    ``inv_dx``, and the flat index of its lower corner (as ``GridGroup._locate``)."""
    base = 0
    for k in range(x.size):
        s, m = starts[k], sizes[k]
        xk = x[k]
        if clip[k]:  # NaN stays NaN
            lo, hi = grids[s], grids[s + m - 1]
            xk = lo if xk < lo else (hi if xk > hi else xk)
        i = _cell(grids, s, m, inv_h[k], xk)
        inv = 1.0 / (grids[s + i + 1] - grids[s + i])
        frac[k] = (xk - grids[s + i]) * inv
        inv_dx[k] = inv
        base += i * strides[k]
    return base


@_per_point
def _inside_one(x: FloatArray, grids: FloatArray, starts: IntArray, sizes: IntArray) -> bool:
    """Whether one point ``x`` (d,) lies within the grids on every axis, with the 1e-9
    relative tolerance of ``GridGroup._limits`` (NaN: outside). For a compiled caller
    that needs a point's in-range flag (the bounds of a batch stay in numpy)."""
    inside = True
    for k in range(x.size):
        lo, hi = grids[starts[k]], grids[starts[k] + sizes[k] - 1]
        inside = inside and x[k] >= lo - 1e-9 * (hi - lo) and x[k] <= hi + 1e-9 * (hi - lo)
    return inside


@_per_point
def _blend(v: FloatArray, frac: FloatArray, inv_dx: FloatArray, g: FloatArray,
           slopes: int) -> float:
    """The multilinear value of one table at one point from its cell corners ``v``
    (2^d, axis 0 the most significant bit; overwritten), and into ``g[a, 0]`` the slope
    along each of the first ``slopes`` axes, as :func:`perfbox.tables.grid._multilinear`."""
    size = v.size
    for k in range(frac.size - 1, -1, -1):
        half = size // 2
        f = frac[k]
        for a in range(k + 1, slopes):  # the slopes found so far, carried
            for j in range(half):
                g0 = g[a, 2 * j]
                g[a, j] = g0 + (g[a, 2 * j + 1] - g0) * f
        for j in range(half):
            low = v[2 * j]
            step = v[2 * j + 1] - low
            if k < slopes:
                g[k, j] = step * inv_dx[k]
            v[j] = low + step * f
        size = half
    return v[0]


@_per_point
def _interpolate(points: FloatArray, clip: npt.NDArray[np.bool_], grids: FloatArray,
                 starts: IntArray, sizes: IntArray, inv_h: FloatArray, strides: IntArray,
                 offsets: IntArray, stack: FloatArray, slopes: int
                 ) -> tuple[FloatArray, FloatArray]:
    """The multilinear interpolation of :func:`perfbox.tables.grid._multilinear`, point by
    point (arguments of :class:`Packed` and :func:`evaluate`)."""
    d, n = points.shape
    n_tables = stack.shape[0]
    corners = offsets.size
    values = np.empty((n_tables, n))
    grads = np.empty((slopes, n_tables, n))
    x = np.empty(d)
    frac = np.empty(d)
    inv_dx = np.empty(d)
    v = np.empty(corners)
    g = np.empty((max(slopes, 1), corners))
    for p in range(n):
        for k in range(d):
            x[k] = points[k, p]
        base = _locate_one(x, clip, grids, starts, sizes, inv_h, strides, frac, inv_dx)
        for t in range(n_tables):
            for c in range(corners):
                v[c] = stack[t, base + offsets[c]]
            values[t, p] = _blend(v, frac, inv_dx, g, slopes)
            for a in range(slopes):
                grads[a, t, p] = g[a, 0]
    return values, grads
