"""A segment's node grid compiled, row by row (the optional ``fast`` extra, numba).

:func:`perfbox.flight.segments.subdivide` places a segment's nodes between its
breakpoints in some two dozen whole-array operations, which for the few rows of a
lone flight cost far more than the arithmetic (a gate-to-gate flight builds some
thirty grids). This module places them one row at a time in code that numba compiles,
with the same counts and the same arithmetic, so that its nodes are numpy's bit for bit.
Which path runs is the process-wide choice of :mod:`perfbox.compiled`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import compiled

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]

_per_row = compiled.PerPoint()
_drivers: dict[str, Any] = {}


def subdivide(breaks: FloatArray, step: float) -> FloatArray | None:
    """:func:`perfbox.flight.segments.subdivide` compiled; None where it does not apply
    (the numpy kernels in use, breakpoints not a float64 (m, p) array, p < 2, or a
    step that is not a positive finite number)."""
    if (type(breaks) is not np.ndarray or breaks.dtype != np.float64 or breaks.ndim != 2
            or breaks.shape[1] < 2 or not (0.0 < step < math.inf)
            or compiled.kernel_name() != "numba"):
        return None
    if not _drivers:
        compiled.jit_functions(globals(), _per_row.names, ())
        _drivers.update(counts=globals()["_counts"], fill=globals()["_fill"])
    breaks = compiled.one_layout(breaks)
    counts = np.empty(breaks.shape, dtype=np.intp)  # per piece, then each row's total
    total = _drivers["counts"](breaks, float(step), counts)
    out = np.empty((breaks.shape[0], total + 1))
    _drivers["fill"](breaks, counts, out)
    return out


@_per_row
def _counts(breaks: FloatArray, step: float, counts: IntArray) -> int:
    """Each piece's node count into ``counts[:, :-1]`` (numpy's: ⌈width/step − 1e-9⌉, at
    least one for a piece of positive width, none for an empty one) and each row's total
    into ``counts[:, -1]``; returns the largest total."""
    largest = 0
    for r in range(breaks.shape[0]):
        total = 0
        for i in range(breaks.shape[1] - 1):
            width = breaks[r, i + 1] - breaks[r, i]
            c = 0
            if width > 0.0:
                c = int(np.ceil(width / step - 1e-9))
                if c < 1:
                    c = 1
            counts[r, i] = c
            total += c
        counts[r, breaks.shape[1] - 1] = total
        if total > largest:
            largest = total
    return largest


@_per_row
def _fill(breaks: FloatArray, counts: IntArray, out: FloatArray) -> None:
    """The nodes of every row into ``out`` (m, K): each piece's equal subdivisions from its
    breakpoint, breakpoint + (k / count) · width, then the last breakpoint repeated."""
    p = breaks.shape[1]
    for r in range(breaks.shape[0]):
        j = 0
        for i in range(p - 1):
            c = counts[r, i]
            width = breaks[r, i + 1] - breaks[r, i]
            for k in range(c):
                frac = k / c
                out[r, j] = breaks[r, i] + min(max(frac, 0.0), 1.0) * width
                j += 1
        for jj in range(j, out.shape[1]):
            out[r, jj] = breaks[r, p - 1]
