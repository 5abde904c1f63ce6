"""Trim sweeps in the shape of their inputs, surviving points outside the envelope.

:func:`sweep` wraps a trim function of :mod:`perfbox.trim.api` into the
public one (``perfbox.trim_climb`` …). The wrapper

- checks every point against the aircraft's operating envelope (its one
  validator: finite inputs, altitude, ΔISA, mass and CG limits, Vmo, Mmo), the
  winglet data's twist range and the engine tables' Mach range (and, for a
  path trim, the configuration placards), and, with
  ``on_error="raise"`` (the default), raises
  :class:`~perfbox.errors.EnvelopeError` naming the first point outside, its
  quantity, value and limit; with ``on_error="nan"`` it trims the other points
  and returns those outside as NaN, flagged per point in ``envelope``
  (a message), ``envelope_quantity``, ``envelope_value`` and
  ``envelope_limit``;
- keeps the inputs ``isa_dev_K``, ``cg_pct_mac``, ``twist_deg`` and the input's
  index (a Series' index, a MultiIndex for a grid) for
  :meth:`~perfbox.trim.result.TrimResultView.to_frame`;
- adds the aerodynamic coefficients ``CL``, ``CD`` and the drag ``drag_N`` [N]
  at the trimmed α and δ_stab (unless the trim gives its own, as a path trim
  does with its configuration's increments).
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from dataclasses import fields, replace
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt
import pandas as pd

from perfbox import atmosphere as atm
from perfbox import coerce
from perfbox.aircraft.model import load_aircraft
from perfbox.errors import EnvelopeError
from perfbox.trim.api import TrimResult
from perfbox.units import DEG, FT, KT

if TYPE_CHECKING:
    from perfbox.aircraft.model import Aircraft

OnError = Literal["raise", "nan"]
FloatArray = npt.NDArray[np.float64]

ARRAY_INPUTS = ("altitude_ft", "cas_kt", "mach", "mass_kg", "isa_dev_K", "cg_pct_mac",
                "twist_deg", "vs_fpm", "dvdt_kt_per_s", "wind_gradient_kt_per_ft", "n1_pct",
                "gamma_deg", "flap_deg", "gear_down", "speedbrake_deg")
"""Keyword arguments of the trim functions that broadcast as arrays."""
KAPPA = 1.4  # ratio of specific heats of air, q = κ/2 p M²

ON_ERROR_DOC = """
    on_error : {"raise", "nan"}
        What a point outside the operating envelope does: ``"raise"`` an
        :class:`~perfbox.errors.EnvelopeError` naming the point, the quantity,
        its value and the limit; ``"nan"`` trim the other points and return
        NaN there, flagged in ``envelope``, ``envelope_quantity``,
        ``envelope_value`` and ``envelope_limit`` (see :mod:`perfbox.trim.sweep`).
"""


def violations(aircraft: Aircraft, values: dict[str, FloatArray]
               ) -> tuple[np.ndarray, np.ndarray, FloatArray, FloatArray]:
    """The first envelope violation of every point, by the aircraft's one validator
    (:meth:`perfbox.aircraft.envelope.OperatingEnvelope.violations`), the winglet
    data's twist range and the engine tables' Mach range.

    Parameters
    ----------
    aircraft : Aircraft
    values : dict of str to ndarray
        Flat arrays of the same size, in the units of their names
        (``altitude_ft``, ``cas_kt`` or ``mach``, ``mass_kg``, …).

    Returns
    -------
    message, quantity : ndarray of str
        ``"mach = 0.9 is outside (0, 0.85] (Mmo) of aircraft 'crj700'"`` and
        ``"mach"``; ``""`` inside.
    value, limit : ndarray
        The offending value and the limit it passes [units of the quantity];
        NaN inside.
    """
    n = next(iter(values.values())).size
    message = np.full(n, "", dtype=object)
    quantity = np.full(n, "", dtype=object)
    value = np.full(n, np.nan)
    limit = np.full(n, np.nan)
    flagged = np.zeros(n, dtype=bool)  # (a point keeps its first violation)

    def flag(name: str, v: FloatArray, bad: np.ndarray, lim: Any, text: Any) -> None:
        """``text``: one message, one per point, or a function of the flagged points'
        values that makes theirs (formatted only where a point is flagged)."""
        new = bad & ~flagged
        if new.any():
            flagged[new] = True
            quantity[new], value[new] = name, v[new]
            limit[new] = np.broadcast_to(np.asarray(lim, dtype=float), (n,))[new]
            if callable(text):
                message[new] = np.asarray(text(v[new]), dtype=object)
            elif isinstance(text, np.ndarray):
                message[new] = text[new]
            else:
                message[new] = text

    def check(name: str, v: FloatArray) -> None:
        bound = envelope.bound(name)
        bad = ~bound.contains(v)
        if not bad.any():
            return
        low = (v <= bound.low) if bound.low_open else (v < bound.low)
        flag(name, v, bad, np.where(low, bound.low, bound.high),
             lambda out: [envelope.message(name, float(x)) for x in out])

    for name, v in values.items():
        flag(name, v, ~np.isfinite(v), np.nan, f"{name} must be finite")
    envelope = aircraft.envelope
    ok = {k: np.where(np.isfinite(v), v, 0.0) for k, v in values.items()}
    isa = ok.get("isa_dev_K", np.zeros(n))
    for name in ("altitude_ft", "isa_dev_K", "mass_kg", "cg_pct_mac", "wind_gradient_kt_per_ft"):
        if name in ok:
            check(name, ok[name])
    # the speeds where the altitude and ISA deviation are valid (others are flagged)
    h = np.clip(ok["altitude_ft"], envelope.altitude_min_ft, envelope.altitude_max_ft) * FT
    t = np.clip(isa, envelope.isa_dev_min_K, envelope.isa_dev_max_K)
    if "cas_kt" in ok:
        check("cas_kt", ok["cas_kt"])
        mach = atm.cas_to_mach(np.clip(ok["cas_kt"], 1.0, envelope.vmo_kt) * KT, h, isa_dev=t)
        check("mach", mach)
    else:
        mach = ok["mach"]
        check("mach", mach)
        check("cas_kt", atm.mach_to_cas(np.clip(mach, 0.01, envelope.mmo), h, isa_dev=t) / KT)
    lo, hi = aircraft.engine.mach_range
    flag("mach", mach, (mach < lo) | (mach > hi), np.where(mach < lo, lo, hi),
         lambda bad: [f"mach = {m:.6g} is outside the engine tables' [{lo:g}, {hi:g}]"
                      for m in bad])
    if any(k in ok for k in ("flap_deg", "gear_down", "speedbrake_deg")):
        _placards(envelope, ok, flag)
    if "twist_deg" in ok and aircraft.aero.winglet is not None:
        lo, hi = aircraft.aero.twist_range_deg
        tw = ok["twist_deg"]
        flag("twist_deg", tw, (tw < lo) | (tw > hi), np.where(tw < lo, lo, hi),
             lambda bad: [f"twist_deg = {x:.6g} deg is outside the winglet data's "
                          f"[{lo:g}, {hi:g}] deg" for x in bad])
    return message, quantity, value, limit


def _placards(envelope: Any, ok: dict[str, FloatArray], flag: Callable[..., None]) -> None:
    """Flag the points outside the configuration placards (a path trim's inputs)."""
    n = ok["altitude_ft"].size
    cas = ok.get("cas_kt")
    if cas is None:
        h = np.clip(ok["altitude_ft"], envelope.altitude_min_ft, envelope.altitude_max_ft) * FT
        cas = atm.mach_to_cas(np.clip(ok["mach"], 0.01, envelope.mmo), h,
                              isa_dev=ok.get("isa_dev_K", np.zeros(n))) / KT
    flap = ok.get("flap_deg", np.zeros(n))
    gear = ok.get("gear_down", np.zeros(n)) != 0.0
    sb = ok.get("speedbrake_deg", np.zeros(n))
    messages = envelope.placard_violations(cas, flap, gear, sb)
    bad = messages != ""
    if not bad.any():
        return
    p = envelope.placards
    for name, prefix, value in (("flap_deg", "flap_deg", flap),
                                ("speedbrake_deg", "speedbrake_deg", sb),
                                ("gear_down", "gear_down", gear.astype(float)),
                                ("cas_kt", "", cas)):
        hit = bad & (np.char.startswith(messages.astype(str), prefix) if prefix else True)
        if name == "speedbrake_deg":
            limit = np.where(sb < 0.0, 0.0, np.nan if p is None else p.speedbrake_max_deg)
        elif name == "cas_kt" and p is not None:
            k = np.clip(np.searchsorted(p.flap_settings_deg, flap), 0,
                        len(p.flap_settings_deg) - 1)
            vfe = np.asarray(p.vfe_kt)[k]
            limit = np.where(gear & (cas <= vfe), p.vle_kt, vfe)
        else:
            limit = np.nan
        flag(name, value, hit, limit, messages)


def _given(kwargs: dict[str, Any]) -> dict[str, Any]:
    given = {k: kwargs[k] for k in ARRAY_INPUTS if kwargs.get(k) is not None}
    gear = given.get("gear_down")
    if gear is not None and np.asarray(gear).dtype == bool:
        # a flag, broadcast and substituted like the numbers (a Series keeps its index)
        given["gear_down"] = (gear.astype(float) if isinstance(gear, pd.Series | pd.Index)
                              else np.asarray(gear, dtype=float))
    return given


def input_index(given: dict[str, Any], shape: tuple[int, ...]) -> pd.Index | None:
    """The index of a result of ``shape`` from the raw inputs.

    A 1-D result keeps the index of a Series input of its length; a grid
    (2-D or more) gets a MultiIndex with one level per axis, taken from the
    first input that varies along that axis alone (positions otherwise);
    None for anything else (a RangeIndex).
    """
    if len(shape) == 1:
        for v in given.values():
            if isinstance(v, pd.Series | pd.Index) and len(v) == shape[0]:
                return v if isinstance(v, pd.Index) else v.index
        return None
    if len(shape) < 2:
        return None
    levels, names = [], []
    for axis, size in enumerate(shape):
        level, name = np.arange(size), f"axis_{axis}"
        for key, raw in given.items():
            a = np.asarray(raw, dtype=float)
            dims = (1,) * (len(shape) - a.ndim) + a.shape
            varying = [d for d, s in enumerate(dims) if s > 1]
            if varying == [axis]:
                level, name = np.ravel(a), key
                break
        levels.append(level)
        names.append(name)
    return pd.MultiIndex.from_product(levels, names=names)


def _coefficients(aircraft: Aircraft, r: TrimResult, cg: Any, twist: Any) -> dict[str, Any]:
    """C_L, C_D and drag [N] at the trimmed angles (NaN outside the tables)."""
    alpha = np.asarray(r.alpha_deg, dtype=float)
    good = np.isfinite(alpha)
    shape = alpha.shape
    cl, cd, drag = (np.full(shape, np.nan) for _ in range(3))
    if np.any(good):
        mach = np.asarray(r.mach, dtype=float)[good]
        c = aircraft.aero.coefficients(
            alpha[good] * DEG, np.asarray(r.dstab_deg, dtype=float)[good] * DEG, mach,
            cg_pct_mac=np.broadcast_to(cg, shape)[good],
            twist_deg=None if twist is None else np.broadcast_to(twist, shape)[good],
            policy="nan")
        cl[good], cd[good] = c.CL, c.CD
        p = atm.pressure(np.asarray(r.altitude_ft, dtype=float)[good] * FT)
        drag[good] = 0.5 * KAPPA * p * mach**2 * aircraft.airframe.s_ref_m2 * c.CD
    scalar = shape == ()
    return {k: (float(v) if scalar else v) for k, v in (("CL", cl), ("CD", cd),
                                                         ("drag_N", drag))}


def _blank(r: TrimResult, bad: np.ndarray) -> dict[str, Any]:
    """The fields of ``r`` with the points ``bad`` (flat) as NaN / False."""
    out: dict[str, Any] = {}
    for f in fields(r):
        v = getattr(r, f.name)
        if not isinstance(v, np.ndarray) or v.size != bad.size:
            continue
        flat = v.reshape(-1).copy()
        if flat.dtype == bool:
            flat[bad] = False
        else:
            flat = flat.astype(float)
            flat[bad] = np.nan
        out[f.name] = flat.reshape(v.shape)
    return out


def _run(func: Callable[..., TrimResult], aircraft: Aircraft | str, on_error: OnError,
         kwargs: dict[str, Any]) -> TrimResult:
    coerce.choice("on_error", on_error, ("raise", "nan"))
    ac = load_aircraft(aircraft) if isinstance(aircraft, str) else aircraft
    given = _given(kwargs)
    if ("altitude_ft" not in given or "mass_kg" not in given
            or ("cas_kt" in given) == ("mach" in given)):
        return func(ac, **kwargs)  # the trim itself names what is missing or doubled
    shape, flat = coerce.broadcast({k: coerce.real_array(k, v) for k, v in given.items()})
    size = int(np.prod(shape, dtype=int))
    flat.setdefault("isa_dev_K", np.zeros(size))
    message, quantity, value, limit = violations(ac, flat)
    bad = message != ""
    if bad.any() and (on_error == "raise" or bad.all()):
        k = int(np.argmax(bad))
        point = ", ".join(f"{n} {v[k]:.6g}" for n, v in flat.items() if n in given)
        where = f"point {k} of {bad.size}" if bad.size > 1 else "the point"
        raise EnvelopeError(f"{message[k]} at {where} ({point})"
                            + ("; on_error='nan' returns the other points as NaN"
                               if bad.size > 1 and not bad.all() else ""))
    call = dict(kwargs)
    if bad.any():  # stand in the first good point for the bad ones, blank them after
        k = int(np.argmin(bad))
        for name in given:
            fixed = flat[name].copy()
            fixed[bad] = flat[name][k]
            call[name] = fixed.reshape(shape)
    r = func(ac, **call)
    extra: dict[str, Any] = _blank(r, bad) if bad.any() else {}
    for name in ("altitude_ft", "cas_kt", "mach", "mass_kg"):  # say which point it was
        if name in extra and name in given:
            extra[name] = flat[name].reshape(shape)
    if on_error == "nan":
        as_shape = (lambda a: a.reshape(shape)) if shape else (lambda a: a.reshape(())[()])
        extra.update(envelope=as_shape(message), envelope_quantity=as_shape(quantity),
                     envelope_value=as_shape(value), envelope_limit=as_shape(limit))
    isa = kwargs.get("isa_dev_K", 0.0)
    cg = kwargs.get("cg_pct_mac", 25.0)
    twist = kwargs.get("twist_deg")
    shown_twist = ac.aero.twist_ref_deg if twist is None else twist
    r = replace(r, **extra)
    coefficients = {} if r.CL is not None else _coefficients(  # a path trim has its own
        ac, r, np.asarray(cg, float), None if twist is None else np.asarray(twist, float))

    def shaped(v: Any) -> Any:
        a = np.broadcast_to(np.asarray(v, dtype=float), shape)
        return float(a) if shape == () else a.copy()

    return replace(r, **coefficients, isa_dev_K=shaped(isa), cg_pct_mac=shaped(cg),
                   twist_deg=shaped(shown_twist), index=input_index(given, shape), shape=shape)


def sweep(func: Callable[..., TrimResult]) -> Callable[..., TrimResult]:
    """The public form of a trim function of :mod:`perfbox.trim.api`: envelope
    checks per point with ``on_error``, the inputs and the index kept, C_L,
    C_D and drag added (see the module docstring)."""

    @functools.wraps(func)
    def wrapper(aircraft: Aircraft | str, *, on_error: OnError = "raise",
                **kwargs: Any) -> TrimResult:
        return _run(func, aircraft, on_error, kwargs)

    signature = inspect.signature(func)
    parameters = [*signature.parameters.values(),
                  inspect.Parameter("on_error", inspect.Parameter.KEYWORD_ONLY,
                                    default="raise", annotation="OnError")]
    wrapper.__signature__ = signature.replace(parameters=parameters)  # type: ignore[attr-defined]
    doc = func.__doc__ or ""
    marker = "\n    Returns\n"
    wrapper.__doc__ = (doc.replace(marker, ON_ERROR_DOC + marker, 1) if marker in doc
                       else doc.rstrip() + "\n\n    Parameters\n    ----------" + ON_ERROR_DOC)
    return wrapper
