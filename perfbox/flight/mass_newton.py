"""The Newton step on a climb's Picard masses.

A Picard pass of a climb (or of an idle descent) trims every node at the masses the pass
before integrated, then integrates the masses again over the altitude grid,

    m_j = m_{j-1} + ∫ F(h, m) dh,    F = -W_f / RoC   [kg/m],

and starts the next pass from them: the masses' error shrinks by about the sensitivity of
the rates to the mass, the fuel burned over the aircraft's mass (1-3 % per pass on the
CRJ700's climbs). Each pass also knows that sensitivity. At a rating the fuel flow W_f
does not depend on the mass; the rate of climb does through the path angle, and the trim's
Jacobian J at its solution gives it, ∂x/∂m = -J⁻¹ ∂r/∂m, with ∂r/∂m from the weight and
inertia terms of the residuals (:mod:`perfbox.trim.balance`: r₁ = (T cos(α+φ) - D -
W sin γ (k_v1 + k_w cos γ) - m dV/dt)/W, r₂ = (T sin(α+φ) + L - W cos γ)/W):

    ∂r₁/∂m = -(sin γ (k_v1 + k_w cos γ) + m dV/dt / W)/m,   ∂r₂/∂m = -cos γ / m,

the aerodynamic and thrust terms divided by W = m g, at the solution (where the residuals
vanish). With G = ∂F/∂m = W_f (∂RoC/∂m)/RoC², the next pass starts from the masses of
Newton's method on the fixed point: the pass's integration, linearised in each node's mass
about the masses it trimmed at, solved node after node (:func:`corrected`). The fixed point
and its convergence test are the Picard iteration's; only the passes' starting masses
move, so that a pass's remaining error is of second order in the one before.

Each pass's trims also start from the last pass's unknowns moved along their derivatives
in the mass to the node's new mass (the same derivatives), so that a late pass's Newton
iteration often converges at its first evaluation. The compiled climb passes
(:mod:`perfbox.flight.compiled_climb`) take the same steps, in the same operations.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from perfbox.trim.solver import solve_3x3

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
ArrayLike = npt.ArrayLike

MIN_DENOMINATOR = 0.5
"""A row is left to the plain Picard step where a node's implicit factor 1 - Δh G/2 of the
trapezoidal step falls below this (a fuel rate so steep in the mass that the linearisation
is not to be trusted)."""


def unknowns_slope(jac: FloatArray, gamma: FloatArray, kv1: ArrayLike, kw: ArrayLike,
                   inertia: ArrayLike, weight: FloatArray, mass: FloatArray) -> FloatArray:
    """The derivatives of solved trims' unknowns (α, δ_stab, γ) in the mass [rad/kg],
    (3, n).

    Parameters
    ----------
    jac : ndarray, shape (3, 3, n)
        The Jacobian of the scaled residuals in (α, δ_stab, γ) at the solution.
    gamma : ndarray, shape (n,)
        Flight-path angle [rad].
    kv1, kw : array_like, broadcast to (n,)
        The along-path weight term's factors: 1 + the acceleration factor, and the wind
        gradient's [-].
    inertia : array_like, broadcast to (n,)
        The inertia term m dV/dt [N].
    weight, mass : ndarray, shape (n,)
        W [N] and m [kg].
    """
    sin_g, cos_g = np.sin(gamma), np.cos(gamma)
    dr = np.stack((-(sin_g * (kv1 + kw * cos_g) + inertia / weight) / mass, -cos_g / mass,
                   np.zeros_like(gamma)))
    return solve_3x3(jac, -dr)


def fuel_slope(slope: FloatArray, gamma: FloatArray, tas: FloatArray, ratio: FloatArray,
               fuel: FloatArray) -> FloatArray:
    """G = ∂F/∂m [1/m] of F = -W_f/RoC, RoC = V sin γ (T_std/T), at a rating's fuel flow
    ``fuel`` [kg/s], from the path angle's derivative in the mass ``slope`` [rad/kg], the
    TAS [m/s] and T_std/T."""
    roc = tas * np.sin(gamma) * ratio
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return fuel * (tas * np.cos(gamma) * ratio * slope) / (roc * roc)


def corrected(s: FloatArray, mass_at: FloatArray, mass_new: FloatArray, g: FloatArray,
              euler: bool) -> FloatArray:
    """The next pass's masses (m, K): ``mass_new`` integrated by the pass from the trims at
    ``mass_at``, corrected node after node by the linearised step.

    For the trapezoidal rule, with e_j = mass_new_j - mass_at_j and the correction c (0 at
    the first node),

        c_j (1 - Δh_j G_j / 2) = c_{j-1} (1 + Δh_j G_{j-1} / 2)
                                 + Δh_j (G_{j-1} e_{j-1} + G_j e_j) / 2,

    for Euler c_j = c_{j-1} + Δh_j G_{j-1} (e_{j-1} + c_{j-1}). ``g`` (m, K) is each node's
    G [1/m], zero where the node is not integrated (a bad node, past the first bad one, past
    the row's last). A row whose step is not finite, or whose implicit factor falls below
    :data:`MIN_DENOMINATOR`, keeps ``mass_new``.
    """
    return correction(s, mass_at, mass_new, g, euler)[0]


def correction(s: FloatArray, at: FloatArray, new: FloatArray, g: FloatArray, euler: bool
               ) -> tuple[FloatArray, BoolArray]:
    """The step of :func:`corrected` of any state integrated over ``s`` (m, K) whose rates'
    derivative in that state is ``g``: the corrected states, and which rows it corrected
    (the others keep ``new``)."""
    m, k = s.shape
    out = new.copy()
    c = np.zeros(m)
    ok = np.ones(m, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for j in range(1, k):
            ds = s[:, j] - s[:, j - 1]
            e0 = new[:, j - 1] - at[:, j - 1]
            if euler:
                c = c + ds * g[:, j - 1] * (e0 + c)
            else:
                e1 = new[:, j] - at[:, j]
                den = 1.0 - 0.5 * ds * g[:, j]
                ok &= den >= MIN_DENOMINATOR
                c = (c * (1.0 + 0.5 * ds * g[:, j - 1])
                     + 0.5 * ds * (g[:, j - 1] * e0 + g[:, j] * e1)) / den
            out[:, j] += c
    ok &= np.isfinite(out).all(axis=1)
    return np.where(ok[:, None], out, new), ok
