"""Interpolation of several tables that share one grid, with one cell search.

The aerodynamic model interpolates the wing-body C_L, C_D, C_M (and the tail's
C_L, C_D) at the same points of the same grid, and the engine model its
thrust and fuel flow; a :class:`GridGroup` finds the cell of each point once
and interpolates every table of the group from it, multilinearly as
:class:`perfbox.tables.Table` does (same values, slopes and out-of-range
policies). It is tuned for the trim's many small batches.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from perfbox import compiled
from perfbox.errors import TableError
from perfbox.tables import Policy, Table, grid_kernel

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


SEARCH_POINTS = 256
"""Up to this many points a binary search finds the cells faster, even on a uniform grid."""

STACK_POINTS = 256
"""Up to this many points a group interpolates all its tables at once, else one by one."""

COMPILED_VALUES_POINTS = 256
"""With the compiled kernels in use, values without slopes on fewer than four axes are
interpolated compiled up to this many points, by numpy beyond (measured: numpy's
vectorised search and blend are faster there, 0.5-0.9x for 500 to 30,000 points on two
and three axes; with slopes, or on four axes, the compiled one is faster at any size)."""


def cell_index(grid: FloatArray, x: FloatArray, uniform: bool) -> npt.NDArray[np.intp]:
    """Cell of each point: ``searchsorted(grid, x, side="right") - 1`` clipped to [0, n - 2].

    On a uniform grid the index is computed arithmetically and then corrected
    by one either way, which gives the same cells (at a node, the cell above
    it) an order of magnitude faster than a binary search for many points.
    """
    n = grid.size
    if not uniform:
        # the interior nodes count the cells directly: 0 below grid[1], n - 2 from grid[-2]
        return np.searchsorted(grid[1:-1], x, side="right")
    inv = (n - 1) / (grid[-1] - grid[0])
    i = _clip_index(((x - grid[0]) * inv).astype(np.intp), n - 2)
    i += (grid[np.minimum(i + 1, n - 1)] <= x) & (i < n - 2)
    i -= (grid[i] > x) & (i > 0)
    return i


def _clip_index(i: npt.NDArray[np.intp], top: int) -> npt.NDArray[np.intp]:
    """``np.clip(i, 0, top)`` for integer indices, without its call overhead."""
    return np.minimum(np.maximum(i, 0), top)


class GridGroup:
    """Tables that share one grid, interpolated together.

    The results equal those of each :class:`~perfbox.tables.Table` (the same
    multilinear interpolant and the same cell convention for the slopes); the
    cell search is done once for all the tables of the group.

    Parameters
    ----------
    names : sequence of str
        Table names.
    tables : sequence of Table
        Tables with identical axes and grids.
    """

    def __init__(self, names: list[str], tables: list[Table]) -> None:
        first = tables[0]
        self.names = names
        self.axes = first.axes
        self.grids = first.grids
        self.labels = first.labels
        self.factors = first.factors
        self.source = first.source
        self.columns = [np.ascontiguousarray(t.values.reshape(-1)) for t in tables]
        shape = first.values.shape
        self.strides = [int(np.prod(shape[k + 1:])) for k in range(len(shape))]
        self.uniform = [
            bool(np.allclose(np.diff(g), (g[-1] - g[0]) / (g.size - 1), rtol=1e-9, atol=0.0))
            for g in self.grids
        ]
        # every table's values side by side, so that one gather serves them all
        self._stack = np.ascontiguousarray(np.stack(self.columns))
        # inclusive bounds with the 1e-9 relative tolerance of Table.in_range
        self._limits = [
            (g[0] - 1e-9 * (g[-1] - g[0]), g[-1] + 1e-9 * (g[-1] - g[0])) for g in self.grids
        ]
        self._inner = [g[1:-1] for g in self.grids]  # cell search without clipping
        self._inv_width = [1.0 / np.diff(g) for g in self.grids]
        d = len(self.grids)
        self._offsets = np.array([
            sum(self.strides[k] for k in range(d) if (corner >> (d - 1 - k)) & 1)
            for corner in range(1 << d)
        ], dtype=np.intp)[:, None]

    def evaluate(
        self, coords: list[FloatArray], policy: Policy, gradient: bool
    ) -> tuple[list[FloatArray], list[list[FloatArray]], BoolArray]:
        """Interpolate every table of the group at flat points.

        Returns
        -------
        values : list of ndarray
            One (n,) array per table.
        slopes : list of list of ndarray
            Per table, the (n,) slope along each axis (empty lists without
            ``gradient``).
        inside : ndarray of bool
            Points inside the bounds on every axis.
        """
        values, slopes, inside = self.evaluate_stacked(coords, policy, gradient)
        return list(values), [[s[t] for s in slopes] for t in range(len(values))], inside

    def evaluate_stacked(
        self, coords: list[FloatArray], policy: Policy, gradient: bool, *,
        leading: int | None = None,
    ) -> tuple[FloatArray, list[FloatArray], BoolArray]:
        """:meth:`evaluate` with the tables stacked: values (tables, n), slopes per axis.

        Parameters
        ----------
        leading : int, optional
            With ``gradient``, the slopes along the first ``leading`` axes
            only (all axes by default).

        Returns
        -------
        values : ndarray, shape (tables, n)
        slopes : list of ndarray, shape (tables, n)
            One per axis (of the ``leading`` ones), empty without ``gradient``.
        inside : ndarray of bool, shape (n,)
        """
        if compiled.kernel_name() == "numba" and (
                gradient or len(self.grids) >= 4 or coords[0].size <= COMPILED_VALUES_POINTS):
            return self._evaluate_compiled(coords, policy, gradient, leading)
        inside, base, fracs, inv_dx = self._locate(coords, policy)
        indices = base + self._offsets  # flat index of each corner, shape (corners, points)
        wanted = (len(fracs) if leading is None else leading) if gradient else 0
        if base.size <= STACK_POINTS:
            # few points: interpolate all the tables at once, shape (tables, points)
            values, slopes = _multilinear(self._stack[:, indices], fracs, inv_dx, wanted)
        else:
            # many points: one table at a time keeps the temporaries small
            results = [
                _multilinear(column[indices], fracs, inv_dx, wanted) for column in self.columns
            ]
            values = np.stack([r[0] for r in results])
            slopes = [np.stack([r[1][k] for r in results]) for k in range(wanted)]
        if policy == "nan" and not inside.all():
            values, slopes = _nan_outside(values, slopes, inside)
        return values, slopes, inside

    def _evaluate_compiled(
        self, coords: list[FloatArray], policy: Policy, gradient: bool, leading: int | None
    ) -> tuple[FloatArray, list[FloatArray], BoolArray]:
        """:meth:`evaluate_stacked` by :func:`perfbox.tables.grid_kernel.evaluate`: the
        bounds, the error and the NaN policy here, the interpolation compiled."""
        oks, inside = self._bounds(coords)
        outside = not inside.all()
        if outside and policy == "raise":
            self._locate(coords, policy)  # raises, naming the first axis and value outside
        wanted = (len(self.grids) if leading is None else leading) if gradient else 0
        clip = [outside and not bool(ok.all()) for ok in oks]
        values, grads = grid_kernel.evaluate(self, coords, clip, wanted)
        slopes = list(grads)
        if policy == "nan" and outside:
            values, slopes = _nan_outside(values, slopes, inside)
        return values, slopes, inside

    def _bounds(self, coords: list[FloatArray]) -> tuple[list[BoolArray], BoolArray]:
        """Per axis, the points within its bounds (with :attr:`_limits`' tolerance), and
        the points within them on every axis."""
        oks = [(x >= lo) & (x <= hi) for x, (lo, hi) in zip(coords, self._limits, strict=True)]
        inside = oks[0]
        for ok in oks[1:]:
            inside = inside & ok
        return oks, inside

    def _locate(
        self, coords: list[FloatArray], policy: Policy
    ) -> tuple[BoolArray, npt.NDArray[np.intp], list[FloatArray], list[FloatArray]]:
        """Bounds mask, flat index of the lower corner, fractions and 1/Δx of each point."""
        oks, inside = self._bounds(coords)
        outside = not inside.all()
        many = coords[0].size > SEARCH_POINTS
        base: npt.NDArray[np.intp] | None = None
        fracs, inv_dx = [], []
        for k, (grid, x) in enumerate(zip(self.grids, coords, strict=True)):
            if outside and not oks[k].all():
                lo, hi = grid[0], grid[-1]
                if policy == "raise":
                    bad = float(x[np.argmin(oks[k])]) / self.factors[k]
                    raise TableError(
                        f"table {self.names[0]!r}: {self.labels[k]} = {bad:.6g} is outside the "
                        f"table's range [{lo / self.factors[k]:.6g}, {hi / self.factors[k]:.6g}]"
                        + (f" ({self.source})" if self.source else "")
                    )
                x = np.clip(x, lo, hi)  # NaN stays NaN and propagates to the result
                i = cell_index(grid, np.nan_to_num(x, nan=lo), self.uniform[k] and many)
            elif many and self.uniform[k]:
                i = cell_index(grid, x, True)
            else:
                i = self._inner[k].searchsorted(x, side="right")
            inv = self._inv_width[k][i]
            fracs.append((x - grid[i]) * inv)
            inv_dx.append(inv)
            term = i if self.strides[k] == 1 else i * self.strides[k]
            base = term if base is None else base + term
        assert base is not None
        return inside, base, fracs, inv_dx


def _nan_outside(values: FloatArray, slopes: list[FloatArray], inside: BoolArray
                 ) -> tuple[FloatArray, list[FloatArray]]:
    """The values and slopes NaN at the points outside (the ``"nan"`` policy)."""
    return (np.where(inside, values, np.nan), [np.where(inside, g, np.nan) for g in slopes])


def _multilinear(
    corners: FloatArray,
    fracs: list[FloatArray],
    inv_dx: list[FloatArray],
    slopes: int,
) -> tuple[FloatArray, list[FloatArray]]:
    """Multilinear value and the slopes along the first ``slopes`` axes, from the cell corners.

    ``corners`` has the shape (..., 2^d, points), the corners ordered with
    axis 0 as the most significant bit. The axes are interpolated from the
    last to the first, ``low + (high - low) f`` on the pairs of corners that
    differ in that axis; the slope along an axis is ``(high - low) / Δx`` at
    its own step, carried through the later steps like the values.
    """
    v = corners
    grads: list[FloatArray] = []
    for k in range(len(fracs) - 1, -1, -1):
        pairs = v.reshape(*v.shape[:-2], v.shape[-2] // 2, 2, v.shape[-1])
        low = pairs[..., 0, :]
        step = pairs[..., 1, :] - low
        f = fracs[k]
        if grads:
            carried = []
            for g in grads:
                gp = g.reshape(pairs.shape)
                g0 = gp[..., 0, :]
                carried.append(g0 + (gp[..., 1, :] - g0) * f)
            grads = carried
        if k < slopes:
            grads.insert(0, step * inv_dx[k])
        v = low + step * f
    return v[..., 0, :], [g[..., 0, :] for g in grads]
