"""The atmosphere's array fast paths compiled, point by point (the optional ``fast`` extra).

A trajectory node needs its Mach number, TAS or CAS, its density, the ratio T_std/T
and the speed schedule's dV/dh; a sweep asks for them several times over a few dozen
nodes, where numpy's dozens of whole-array operations (and the range checks) cost far
more than the arithmetic. This module computes the same values one point at a time in
code that numba compiles, in numpy's order of operations (:mod:`perfbox.atmosphere.kernels`:
the same operations on the same constants, numpy's minimum, maximum and ``where`` for
NaN), and tests the same ranges as the checked functions, point by point.

Each driver returns whether every point was in range; where one was not, the caller
runs the numpy function, which raises the error naming the quantity, the value and
the allowed range. Which path runs is the process-wide choice of :mod:`perfbox.compiled`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import compiled
from perfbox.atmosphere.constants import (
    _EXP,
    _HALF_KM1,
    _K_STRAT,
    _LN_P0,
    _N_STRAT,
    _N_TROP,
    A0,
    H_MAX,
    H_MIN,
    H_STRAT,
    H_TROP,
    KAPPA,
    LAPSE,
    LAPSE_STRAT,
    MACH_MAX,
    P0,
    R_AIR,
    T0,
    T_TROP,
)
from perfbox.units import G0

FloatArray = npt.NDArray[np.float64]

MAX_POINTS = 2048
"""The most points a fast path computes compiled: beyond, numpy's whole-array loops are as
fast (measured: 3,000 points take the same time either way)."""

_per_point = compiled.PerPoint()
_INLINE = ("_minimum", "_maximum", "_t_std", "_p", "_sound", "_dt_dh", "_qc_from_cas",
           "_mach_from_qc", "_qc_over_p", "_dv_dh_cas", "_temperature_ok", "_range")
_drivers: dict[str, Any] = {}


def _driver(name: str) -> Any:
    """The compiled driver ``name``; the module's functions are compiled (or loaded from
    numba's cache) together, on the first call."""
    if not _drivers:
        compiled.jit_functions(globals(), _per_point.names, _INLINE)
        _drivers.update((n, globals()[n]) for n in _per_point.names if n not in _INLINE)
    return _drivers[name]


def compute(name: str, outputs: int, *arrays: Any) -> list[FloatArray] | None:
    """The driver ``name`` over the points of ``arrays``: its ``outputs`` arrays, shaped
    as the inputs; None where the fast path does not apply (numpy's kernels then compute):
    the kernels are numpy, an argument is not a float64 ndarray of the first one's shape
    (a scalar, a 0-d array, a Series, arrays to broadcast), there are more than
    :data:`MAX_POINTS` points, or a point is out of range (numpy's checked function then
    raises)."""
    first = arrays[0]
    if (type(first) is not np.ndarray or first.dtype != np.float64 or first.ndim == 0
            or first.size > MAX_POINTS):
        return None
    shape = first.shape
    flat = []
    for a in arrays:
        if type(a) is not np.ndarray or a.dtype != np.float64 or a.shape != shape:
            return None
        flat.append(compiled.one_layout(a).reshape(-1))
    if compiled.kernel_name() != "numba":
        return None
    driver = _drivers.get(name) or _driver(name)
    out = [np.empty(first.size) for _ in range(outputs)]
    if not driver(*flat, *out):
        return None
    return out if len(shape) == 1 else [o.reshape(shape) for o in out]


# ------------------------------------------------------------------ per point
@_per_point
def _minimum(a: float, b: float) -> float:
    """numpy's minimum of a value and a constant (NaN stays NaN)."""
    return b if a > b else a


@_per_point
def _maximum(a: float, b: float) -> float:
    """numpy's maximum of a value and a constant (NaN stays NaN)."""
    return b if a < b else a


@_per_point
def _t_std(h: float) -> float:
    return T0 - LAPSE * _minimum(h, H_TROP) - LAPSE_STRAT * _maximum(h - H_STRAT, 0.0)


@_per_point
def _p(h: float) -> float:
    t1 = T0 - LAPSE * _minimum(h, H_TROP)
    t3 = T_TROP - LAPSE_STRAT * _maximum(h - H_STRAT, 0.0)
    dh2 = _minimum(_maximum(h, H_TROP), H_STRAT) - H_TROP
    log_p = (_LN_P0 + _N_TROP * math.log(t1 / T0) - _K_STRAT * dh2
             + _N_STRAT * math.log(t3 / T_TROP))
    return math.exp(log_p)


@_per_point
def _sound(t: float) -> float:
    return math.sqrt((KAPPA * R_AIR) * t)


@_per_point
def _dt_dh(h: float) -> float:
    if h < H_TROP:
        return -LAPSE
    return 0.0 if h < H_STRAT else -LAPSE_STRAT


@_per_point
def _qc_from_cas(cas: float) -> float:
    return P0 * math.expm1(_EXP * math.log1p(_HALF_KM1 * (cas / A0) ** 2))


@_per_point
def _mach_from_qc(qc_over_p: float) -> float:
    return math.sqrt(math.expm1(math.log1p(qc_over_p) / _EXP) / _HALF_KM1)


@_per_point
def _qc_over_p(mach: float) -> float:
    return math.expm1(_EXP * math.log1p(_HALF_KM1 * mach**2))


@_per_point
def _dv_dh_cas(mach: float, h: float, t: float) -> float:
    """dV/dh_p along a constant-CAS schedule at Mach, h [m] and T [K] (kernels._cas_rates)."""
    a = _sound(t)
    num = _qc_over_p(mach)
    den = mach * (1.0 + _HALF_KM1 * mach**2) ** (_EXP - 1.0)
    ratio = num / den if den > 0.0 else 0.0
    dmach_dh = G0 / (KAPPA * R_AIR * _t_std(h)) * ratio
    return a * dmach_dh + mach * a / (2.0 * t) * _dt_dh(h)


@_per_point
def _range(v: float, lo: float, hi: float, lo_open: bool, hi_open: bool) -> bool:
    """The range test of :func:`perfbox.atmosphere.checks._require`."""
    low = v > lo if lo_open else v >= lo
    high = v < hi if hi_open else v <= hi
    ok = low and high
    if math.isinf(lo) or math.isinf(hi):
        ok = ok and math.isfinite(v)
    return ok


@_per_point
def _temperature_ok(h: float, isa_dev: float, t: float) -> bool:
    """The checks of kernels._temperature: the altitude, the deviation, T > 0."""
    return (_range(h, H_MIN, H_MAX, False, False)
            and _range(isa_dev, -math.inf, math.inf, False, False)
            and _range(t, 0.0, math.inf, True, False))


# ------------------------------------------------------------------ drivers
@_per_point
def _cas_to_mach_tas(cas: FloatArray, h: FloatArray, isa_dev: FloatArray,
                     mach_out: FloatArray, tas_out: FloatArray) -> bool:
    """kernels.cas_to_mach_tas_array; False at the first point out of range."""
    for i in range(cas.size):
        t = _t_std(h[i]) + isa_dev[i]
        if not (_temperature_ok(h[i], isa_dev[i], t) and _range(cas[i], 0.0, A0, False, True)):
            return False
        mach = _mach_from_qc(_qc_from_cas(cas[i]) / _p(h[i]))
        if not _range(mach, 0.0, MACH_MAX, False, True):
            return False
        mach_out[i] = mach
        tas_out[i] = mach * _sound(t)
    return True


@_per_point
def _mach_to_cas_tas(mach: FloatArray, h: FloatArray, isa_dev: FloatArray,
                     cas_out: FloatArray, tas_out: FloatArray) -> bool:
    """kernels.mach_to_cas_tas_array; False at the first point out of range."""
    for i in range(mach.size):
        t = _t_std(h[i]) + isa_dev[i]
        if not (_temperature_ok(h[i], isa_dev[i], t)
                and _range(mach[i], 0.0, MACH_MAX, False, True)):
            return False
        qc = _p(h[i]) * _qc_over_p(mach[i])
        cas = A0 * _mach_from_qc(qc / P0)
        if not _range(cas, 0.0, A0, False, True):
            return False
        cas_out[i] = cas
        tas_out[i] = mach[i] * _sound(t)
    return True


@_per_point
def _density(h: FloatArray, isa_dev: FloatArray, out: FloatArray) -> bool:
    """kernels.density_array; False at the first point out of range."""
    for i in range(h.size):
        t = _t_std(h[i]) + isa_dev[i]
        if not _temperature_ok(h[i], isa_dev[i], t):
            return False
        out[i] = _p(h[i]) / (R_AIR * t)
    return True


@_per_point
def _rate_ratio(h: FloatArray, isa_dev: FloatArray, out: FloatArray) -> bool:
    """kernels.rate_ratio_unchecked (no range: always True)."""
    for i in range(h.size):
        t_std = _t_std(h[i])
        out[i] = t_std / (t_std + isa_dev[i])
    return True


@_per_point
def _dtas_dh_cas(cas: FloatArray, h: FloatArray, isa_dev: FloatArray, out: FloatArray
                 ) -> bool:
    """kernels.dtas_dh_constant_cas_unchecked (no range: always True)."""
    for i in range(cas.size):
        mach = _mach_from_qc(_qc_from_cas(cas[i]) / _p(h[i]))
        out[i] = _dv_dh_cas(mach, h[i], _t_std(h[i]) + isa_dev[i])
    return True


@_per_point
def _dtas_dh_mach(mach: FloatArray, h: FloatArray, isa_dev: FloatArray, out: FloatArray
                  ) -> bool:
    """kernels.dtas_dh_constant_mach_unchecked (no range: always True)."""
    for i in range(mach.size):
        t = _t_std(h[i]) + isa_dev[i]
        v = mach[i] * _sound(t)
        out[i] = v / (2.0 * t) * _dt_dh(h[i])
    return True


@_per_point
def _cas_partials(tas: FloatArray, h: FloatArray, isa_dev: FloatArray,
                  dcas_dtas_out: FloatArray, dcas_dh_out: FloatArray) -> bool:
    """kernels.cas_partials_unchecked (no range: always True)."""
    for i in range(tas.size):
        t = _t_std(h[i]) + isa_dev[i]
        a = _sound(t)
        mach = tas[i] / a
        p = _p(h[i])
        qc = p * _qc_over_p(mach)
        cas = A0 * _mach_from_qc(qc / P0)
        d = (A0 * A0 * p * mach * (1.0 + _HALF_KM1 * mach**2) ** (_EXP - 1.0)
             * (1.0 + qc / P0) ** (1.0 / _EXP - 1.0) / (P0 * cas * a))
        dcas_dtas_out[i] = d
        dcas_dh_out[i] = -d * _dv_dh_cas(mach, h[i], t)
    return True
