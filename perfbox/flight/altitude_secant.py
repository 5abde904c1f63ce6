"""The secant step on an acceleration's Picard altitudes.

An acceleration (or a deceleration) at a vertical speed, or at a given dV/dt, is swept
over a CAS grid, and its nodes' altitudes come out of the integration: a Picard pass
trims every node at the altitudes (and masses) the pass before integrated, then
integrates the rates per unit of CAS again,

    y_j = y_0 + ∫ F(V, h, m) dV,    F = (dt, dx, dm, dh)/dV   [s, m, kg, m per m/s],

from the start's state. The first pass trims at the start's altitude and misses the end's
by about the height the acceleration gains (hundreds of metres); each pass after shrinks
the error by the rates' sensitivity to the altitude, a few per cent per pass on the
CRJ700's accelerations.

Two passes measure that sensitivity: between them every node's altitude moved by Δh and
its rates by ΔF, so G = ΔF/Δh [per m/s] is the secant of each rate in the altitude along
the direction the iteration moves (the mass moving with the altitude, as the time does).
The next pass then starts from the states of the secant method on the fixed point: the
pass's integration, linearised in each node's altitude about the altitudes it trimmed at,
solved node after node (the recurrence of
:func:`perfbox.flight.mass_newton.corrected`, with G of dh/dV), and the time, distance
and mass moved by their own G times the altitude's change. The fixed point and its
convergence test are the Picard iteration's; only the passes' starting states move, so
that the error of a pass is of higher order in the ones before (a pass fewer, typically).
The compiled acceleration passes (:mod:`perfbox.flight.compiled_accel`) take the same
steps.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from perfbox.flight import mass_newton

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

MIN_CHANGE_M = 1e-3
"""The least change of a node's altitude between two passes [m] whose rates give a secant
(below it the rates' own convergence noise would); a node that moved less has G = 0."""


def slopes(f: FloatArray, f_before: FloatArray, h: FloatArray, h_before: FloatArray,
           used: BoolArray) -> FloatArray:
    """G = ΔF/Δh of each rate at each node (4, m, K), between the pass before (its rates
    ``f_before`` at the altitudes ``h_before``) and this one (``f`` at ``h``); zero where
    either pass did not integrate the node (``used`` False) or the altitude moved by less
    than :data:`MIN_CHANGE_M`.

    Parameters
    ----------
    f, f_before : ndarray, shape (4, m, K)
        The rates dt/dV, dx/dV, dm/dV, dh/dV [s, m, kg, m per m/s].
    h, h_before : ndarray, shape (m, K)
        The nodes' altitudes the passes trimmed at [m].
    used : ndarray of bool, shape (m, K)
        The nodes both passes integrated.
    """
    dh = h - h_before
    ok = used & (np.abs(dh) >= MIN_CHANGE_M)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = (f - f_before) / np.where(ok, dh, 1.0)
    return np.where(ok[None] & np.isfinite(g), g, 0.0)


def stepped(s: FloatArray, h_at: FloatArray, new: FloatArray, g: FloatArray,
            euler: bool) -> FloatArray:
    """The next pass's states (4, m, K): ``new`` (t, x, m, h) integrated by the pass from
    the trims at the altitudes ``h_at`` (m, K), moved by the secant step.

    The altitudes are corrected as :func:`perfbox.flight.mass_newton.corrected` corrects
    the masses (with ``g[3]``); each other state q by ∫ G_q (h' - h_at) dV, h' the
    corrected altitudes, in the pass's rule (the trapezoidal rule or Euler). A row the
    altitude's step leaves uncorrected keeps ``new`` whole.
    """
    h_next, ok = mass_newton.correction(s, h_at, new[3], g[3], euler)
    change = g[:3] * (h_next - h_at)[None]
    ds = np.diff(s, axis=1)
    inc = ds * change[:, :, :-1] if euler else 0.5 * ds * (change[:, :, :-1] + change[:, :, 1:])
    out = new.copy()
    out[:3, :, 1:] += np.cumsum(inc, axis=2)
    out[3] = h_next
    ok &= np.isfinite(out).all(axis=(0, 2))
    return np.where(ok[None, :, None], out, new)

