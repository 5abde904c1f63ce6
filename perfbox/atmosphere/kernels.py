"""The array kernels of the atmosphere: float64 arrays in, arrays out, no checks (the public
functions check their arguments first), and the fast paths used at a trajectory node."""

from __future__ import annotations

import math

import numpy as np

from perfbox.atmosphere import node_kernel
from perfbox.atmosphere.checks import (
    _check_altitude,
    _check_mach,
    _require,
)
from perfbox.atmosphere.constants import (
    _EXP,
    _HALF_KM1,
    _K_STRAT,
    _LN_P0,
    _N_STRAT,
    _N_TROP,
    A0,
    H_STRAT,
    H_TROP,
    KAPPA,
    LAPSE,
    LAPSE_STRAT,
    P0,
    P_STRAT,
    P_TROP,
    R_AIR,
    T0,
    T_TROP,
    FloatArray,
)
from perfbox.units import G0

# ---------------------------------------------------------------- core physics


def _t_std(h: FloatArray) -> FloatArray:
    """Standard temperature [K] (no checks)."""
    return T0 - LAPSE * np.minimum(h, H_TROP) - LAPSE_STRAT * np.maximum(h - H_STRAT, 0.0)


def _dt_dh(h: FloatArray) -> FloatArray:
    """dT/dh [K/m]: the layer at or above h (the one a climb enters at a boundary)."""
    return np.where(h < H_TROP, -LAPSE, np.where(h < H_STRAT, 0.0, -LAPSE_STRAT))


def _p(h: FloatArray) -> FloatArray:
    """Pressure [Pa] (no checks): the three layers' laws summed in log space, continuous."""
    t1 = T0 - LAPSE * np.minimum(h, H_TROP)
    t3 = T_TROP - LAPSE_STRAT * np.maximum(h - H_STRAT, 0.0)
    dh2 = np.minimum(np.maximum(h, H_TROP), H_STRAT) - H_TROP  # (np.clip, without its overhead)
    log_p = _LN_P0 + _N_TROP * np.log(t1 / T0) - _K_STRAT * dh2 + _N_STRAT * np.log(t3 / T_TROP)
    return np.exp(log_p)


def _h_from_p(p: FloatArray) -> FloatArray:
    """Pressure altitude [m] of a pressure [Pa] (no checks; extrapolates past the ends)."""
    h1 = (T0 / LAPSE) * -np.expm1(np.log(p / P0) / _N_TROP)
    h2 = H_TROP + np.log(P_TROP / p) / _K_STRAT
    h3 = H_STRAT + (T_TROP / -LAPSE_STRAT) * np.expm1(np.log(p / P_STRAT) / _N_STRAT)
    return np.where(p >= P_TROP, h1, np.where(p >= P_STRAT, h2, h3))


def _temperature(h: FloatArray, isa_dev: FloatArray) -> FloatArray:
    """Checked actual temperature [K]."""
    _check_altitude(h)
    _require("temperature deviation isa_dev", isa_dev, -math.inf, math.inf, "K")
    t = _t_std(h) + isa_dev
    where = (("h", h, "m"), ("isa_dev", isa_dev, "K"))
    _require(
        "temperature T = T_std(h) + isa_dev", t, 0.0, math.inf, "K", lo_open=True, context=where
    )
    return t


def _sound(t: FloatArray) -> FloatArray:
    return np.sqrt((KAPPA * R_AIR) * t)


def _qc_from_cas(cas: FloatArray) -> FloatArray:
    """Impact pressure [Pa] of a calibrated airspeed (subsonic)."""
    return P0 * np.expm1(_EXP * np.log1p(_HALF_KM1 * (cas / A0) ** 2))


def _mach_from_qc(qc_over_p: FloatArray) -> FloatArray:
    return np.sqrt(np.expm1(np.log1p(qc_over_p) / _EXP) / _HALF_KM1)


def _cas_from_qc(qc: FloatArray) -> FloatArray:
    """Calibrated airspeed [m/s] of an impact pressure [Pa] (subsonic)."""
    return A0 * _mach_from_qc(qc / P0)


def _qc_over_p(mach: FloatArray) -> FloatArray:
    return np.expm1(_EXP * np.log1p(_HALF_KM1 * mach**2))


def _cas_to_mach(cas: FloatArray, h: FloatArray) -> FloatArray:
    """Checked Mach number of a CAS at pressure altitude h."""
    _check_altitude(h)
    _require("calibrated airspeed cas", cas, 0.0, A0, "m/s", hi_open=True)
    mach = _mach_from_qc(_qc_from_cas(cas) / _p(h))
    _check_mach("Mach number", mach, context=(("cas", cas, "m/s"), ("h", h, "m")))
    return mach


def _mach_to_cas(mach: FloatArray, h: FloatArray) -> FloatArray:
    """Checked CAS of a Mach number at pressure altitude h."""
    _check_altitude(h)
    _check_mach("Mach number mach", mach)
    qc = _p(h) * _qc_over_p(mach)
    cas = _cas_from_qc(qc)
    where = (("mach", mach, ""), ("h", h, "m"))
    _require("calibrated airspeed", cas, 0.0, A0, "m/s", hi_open=True, context=where)
    return cas


def _tas_to_mach(tas: FloatArray, h: FloatArray, isa_dev: FloatArray) -> FloatArray:
    _require("true airspeed tas", tas, 0.0, math.inf, "m/s")
    mach = tas / _sound(_temperature(h, isa_dev))
    _check_mach("Mach number", mach, context=(("tas", tas, "m/s"), ("h", h, "m")))
    return mach


def _schedule_cas(cas: FloatArray, h: FloatArray, d: FloatArray) -> tuple[FloatArray, ...]:
    """Checked (V, dV/dh_p, T) along a constant-CAS schedule (see dtas_dh_constant_cas)."""
    mach = _cas_to_mach(cas, h)
    return _cas_rates(mach, h, _temperature(h, d))


def _cas_rates(mach: FloatArray, h: FloatArray, t: FloatArray) -> tuple[FloatArray, ...]:
    """(V, dV/dh_p, T) along a constant-CAS schedule at Mach, h and T (no checks)."""
    a = _sound(t)
    num = _qc_over_p(mach)  # (1 + 0.2 M^2)^3.5 - 1 = q_c/p
    den = mach * (1.0 + _HALF_KM1 * mach**2) ** (_EXP - 1.0)
    ratio = np.divide(num, den, out=np.zeros(np.broadcast(num, den).shape), where=den > 0.0)
    dmach_dh = G0 / (KAPPA * R_AIR * _t_std(h)) * ratio
    return mach * a, a * dmach_dh + mach * a / (2.0 * t) * _dt_dh(h), t


def _schedule_mach(mach: FloatArray, h: FloatArray, d: FloatArray) -> tuple[FloatArray, ...]:
    """Checked (V, dV/dh_p, T) along a constant-Mach schedule."""
    _check_mach("Mach number mach", mach)
    return _mach_rates(mach, h, _temperature(h, d))


def _mach_rates(mach: FloatArray, h: FloatArray, t: FloatArray) -> tuple[FloatArray, ...]:
    """(V, dV/dh_p, T) along a constant-Mach schedule at Mach, h and T (no checks)."""
    v = mach * _sound(t)
    return v, v / (2.0 * t) * _dt_dh(h), t


# ---------------------------------------------------------------- array fast paths
# For perfbox's own integrators, which call the atmosphere several times per
# trajectory node: float64 ndarrays of one shape in, ndarrays out. The
# ``*_array`` functions give the values of the public functions and raise the
# same EnvelopeError on the same input, without the Series handling and the
# broadcasting; the ``*_unchecked`` ones also skip the range checks, for
# altitudes, deviations and speeds that a checked call has already accepted.
# With the compiled kernels in use, each computes up to node_kernel.MAX_POINTS points
# compiled (:mod:`perfbox.atmosphere.node_kernel`: the same numbers, the same checks).


def cas_to_mach_tas_array(
    cas: FloatArray, h: FloatArray, isa_dev: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(:func:`cas_to_mach`, :func:`cas_to_tas`) [-], [m/s] of a CAS [m/s] at h [m], ΔISA [K]."""
    fast = node_kernel.compute("_cas_to_mach_tas", 2, cas, h, isa_dev)
    if fast is not None:
        return fast[0], fast[1]
    t = _temperature(h, isa_dev)
    mach = _cas_to_mach(cas, h)
    return mach, mach * _sound(t)


def mach_to_cas_tas_array(
    mach: FloatArray, h: FloatArray, isa_dev: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(:func:`mach_to_cas`, :func:`mach_to_tas`) [m/s] of a Mach number at h [m], ΔISA [K]."""
    fast = node_kernel.compute("_mach_to_cas_tas", 2, mach, h, isa_dev)
    if fast is not None:
        return fast[0], fast[1]
    t = _temperature(h, isa_dev)
    return _mach_to_cas(mach, h), mach * _sound(t)


def tas_to_mach_cas_array(
    tas: FloatArray, h: FloatArray, isa_dev: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(:func:`tas_to_mach`, :func:`tas_to_cas`) [-], [m/s] of a TAS [m/s] at h [m], ΔISA [K]."""
    mach = _tas_to_mach(tas, h, isa_dev)
    return mach, _mach_to_cas(mach, h)


def cas_to_mach_array(cas: FloatArray, h: FloatArray, isa_dev: FloatArray) -> FloatArray:
    """:func:`cas_to_mach` [-] of a CAS [m/s] at pressure altitude h [m], ΔISA [K]."""
    fast = node_kernel.compute("_cas_to_mach_tas", 2, cas, h, isa_dev)
    if fast is not None:
        return fast[0]
    _temperature(h, isa_dev)
    return _cas_to_mach(cas, h)


def mach_to_cas_array(mach: FloatArray, h: FloatArray, isa_dev: FloatArray) -> FloatArray:
    """:func:`mach_to_cas` [m/s] of a Mach number at pressure altitude h [m], ΔISA [K]."""
    fast = node_kernel.compute("_mach_to_cas_tas", 2, mach, h, isa_dev)
    if fast is not None:
        return fast[0]
    _temperature(h, isa_dev)
    return _mach_to_cas(mach, h)


def tas_to_cas_array(tas: FloatArray, h: FloatArray, isa_dev: FloatArray) -> FloatArray:
    """:func:`tas_to_cas` [m/s] of a TAS [m/s] at pressure altitude h [m], ΔISA [K]."""
    return _mach_to_cas(_tas_to_mach(tas, h, isa_dev), h)


def density_array(h: FloatArray, isa_dev: FloatArray) -> FloatArray:
    """:func:`density` [kg/m^3] at pressure altitude h [m] and ΔISA [K]."""
    fast = node_kernel.compute("_density", 1, h, isa_dev)
    if fast is not None:
        return fast[0]
    return _p(h) / (R_AIR * _temperature(h, isa_dev))


def rate_ratio_unchecked(h: FloatArray, isa_dev: FloatArray) -> FloatArray:
    """:func:`pressure_altitude_rate_ratio` T_std/T [-] at h [m], ΔISA [K], without checks."""
    fast = node_kernel.compute("_rate_ratio", 1, h, isa_dev)
    if fast is not None:
        return fast[0]
    t_std = _t_std(h)
    return t_std / (t_std + isa_dev)


def dtas_dh_constant_cas_unchecked(
    cas: FloatArray, h: FloatArray, isa_dev: FloatArray
) -> FloatArray:
    """:func:`dtas_dh_constant_cas` [1/s] of a CAS [m/s] at h [m], ΔISA [K], without checks."""
    fast = node_kernel.compute("_dtas_dh_cas", 1, cas, h, isa_dev)
    if fast is not None:
        return fast[0]
    mach = _mach_from_qc(_qc_from_cas(cas) / _p(h))
    return _cas_rates(mach, h, _t_std(h) + isa_dev)[1]


def dtas_dh_constant_mach_unchecked(
    mach: FloatArray, h: FloatArray, isa_dev: FloatArray
) -> FloatArray:
    """:func:`dtas_dh_constant_mach` [1/s] at Mach, h [m] and ΔISA [K], without checks."""
    fast = node_kernel.compute("_dtas_dh_mach", 1, mach, h, isa_dev)
    if fast is not None:
        return fast[0]
    return _mach_rates(mach, h, _t_std(h) + isa_dev)[1]


def cas_partials_unchecked(
    tas: FloatArray, h: FloatArray, isa_dev: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Partial derivatives of the CAS of a TAS [m/s] at h [m], ΔISA [K], without checks.

    With M = V/a, q_c = p ((1 + (κ−1)/2 M²)^(κ/(κ−1)) − 1) and V_c of q_c (the
    subsonic laws of :func:`tas_to_cas`), differentiated in closed form:

    - ∂V_c/∂V at constant h_p = a0² p M (1 + (κ−1)/2 M²)^(1/(κ−1))
      (1 + q_c/p0)^(−1/κ) / (p0 V_c a);
    - ∂V_c/∂h_p at constant V = −∂V_c/∂V · dV/dh_p|CAS (a change of pressure
      altitude at constant CAS changes the TAS by :func:`dtas_dh_constant_cas`), with
      dT/dh of the layer at or above h.

    Returns
    -------
    dcas_dtas : ndarray
        ∂V_c/∂V [-].
    dcas_dh : ndarray
        ∂V_c/∂h_p [1/s].
    """
    fast = node_kernel.compute("_cas_partials", 2, tas, h, isa_dev)
    if fast is not None:
        return fast[0], fast[1]
    t = _t_std(h) + isa_dev
    a = _sound(t)
    mach = tas / a
    p = _p(h)
    qc = p * _qc_over_p(mach)
    with np.errstate(divide="ignore", invalid="ignore"):
        cas = _cas_from_qc(qc)
        dcas_dtas = (A0 * A0 * p * mach * (1.0 + _HALF_KM1 * mach**2) ** (_EXP - 1.0)
                     * (1.0 + qc / P0) ** (1.0 / _EXP - 1.0) / (P0 * cas * a))
    return dcas_dtas, -dcas_dtas * _cas_rates(mach, h, t)[1]
