"""The winglet correction's α-independent terms compiled point by point (the optional
``fast`` extra, numba).

:meth:`~perfbox.aircraft.winglet.correction.WingletFit.twist_terms` forms, at each
point's Mach and twist, the polynomial in α of each coefficient's increment: the Mach
polynomials of every (coefficient, twist power, α power), then Horner in the twist
offset. In numpy that is a few dozen passes over arrays of points × terms; this module
makes the same sums one point at a time, in numpy's order of operations, so that the
terms are those of numpy bit for bit. Which path runs is the process-wide choice of
:mod:`perfbox.compiled`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import compiled

FloatArray = npt.NDArray[np.float64]

_per_point = compiled.PerPoint()
_driver: Callable[..., Any] | None = None


def twist_terms(horner: FloatArray, mach: FloatArray, offset: FloatArray, order_twist: int,
                order_alpha: int, mach_range: tuple[float, float]) -> FloatArray:
    """The terms ``g[l, c, k]`` of :meth:`WingletFit.twist_terms` at flat points, compiled.

    Parameters
    ----------
    horner : ndarray, shape (3 n (p + 1), m + 1)
        The fit's Mach-polynomial matrix (``WingletFit._horner``).
    mach : ndarray, shape (k,)
        Mach number of each point [-] (clamped to ``mach_range`` here; NaN stays NaN).
    offset : ndarray, shape (k,)
        Twist offset from the reference twist of each point [deg].
    order_twist, order_alpha : int
        The fit's twist order n and α order p.
    mach_range : tuple of float
        The fit's Mach range [-].

    Returns
    -------
    ndarray, shape (p + 1, 3, k)
    """
    n = mach.size
    horner = np.ascontiguousarray(horner, dtype=float)
    mach, offset = np.array(mach, dtype=float), np.array(offset, dtype=float)
    solve = _compiled()

    def part(a: int, b: int) -> FloatArray:
        out = np.empty((order_alpha + 1, 3, b - a))
        solve(horner, mach[a:b], offset[a:b], order_twist, order_alpha,
              float(mach_range[0]), float(mach_range[1]), out)
        return out

    return compiled.run_joined(part, n)


def _compiled() -> Callable[..., Any]:
    """The compiled :func:`_terms_points`; the module's functions are compiled (or loaded
    from numba's cache) once (the twist search calls :func:`_terms`)."""
    global _driver
    if _driver is None:
        compiled.jit_functions(globals(), _per_point.names, ("_terms", "_mach_rows"))
        _driver = globals()["_terms_points"]
    return _driver


@_per_point
def _terms(q: FloatArray, x: float, n_twist: int, p_alpha: int, g: FloatArray, k: int
           ) -> None:
    """``g[l, c, k]`` from one point's Mach polynomials ``q`` (a row per coefficient c,
    twist power j and α power l) by Horner in the twist offset ``x`` [deg] over j."""
    for l in range(p_alpha + 1):
        for c in range(3):
            row = c * n_twist
            acc = q[(row + n_twist - 1) * (p_alpha + 1) + l] * x
            for j in range(n_twist - 2, -1, -1):
                acc += q[(row + j) * (p_alpha + 1) + l]
                acc *= x
            g[l, c, k] = acc


@_per_point
def _mach_rows(horner: FloatArray, mach: float, powers: FloatArray, q: FloatArray) -> None:
    """``q[row] = Σ_i H[row, i] M^i``, every row's Mach polynomial at one Mach number (the
    caller clamps it), with the powers of ``M`` in ``powers``."""
    powers[0] = 1.0
    for i in range(1, powers.size):
        powers[i] = powers[i - 1] * mach
    for row in range(horner.shape[0]):
        acc = horner[row, 0] * 1.0
        for i in range(1, powers.size):
            acc += horner[row, i] * powers[i]
        q[row] = acc


@_per_point
def _terms_points(horner: FloatArray, mach: FloatArray, offset: FloatArray, n_twist: int,
                  p_alpha: int, mach_lo: float, mach_hi: float, out: FloatArray) -> None:
    """Fill ``out[l, c, k]``: at each point the Mach polynomial ``Σ_i H[row, i] M^i`` of
    every row (coefficient c, twist power j, α power l), then Horner in the offset over j,
    as ``WingletFit.twist_terms`` does over arrays."""
    q = np.empty(horner.shape[0])
    powers = np.empty(horner.shape[1])
    for k in range(mach.size):
        m = mach[k]
        m = mach_lo if m < mach_lo else (mach_hi if m > mach_hi else m)
        _mach_rows(horner, m, powers, q)
        _terms(q, offset[k], n_twist, p_alpha, out, k)
