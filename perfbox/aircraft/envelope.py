"""The operating envelope: the one statement of the limits every input is checked against.

An :class:`OperatingEnvelope` belongs to an aircraft (:attr:`Aircraft.envelope
<perfbox.aircraft.model.Aircraft.envelope>`, read from the ``[airframe]``
section of its ``airframe.toml`` and the ranges of its engine tables) or to an
aero-propulsive database (its grids' ranges inside the aircraft's). The trim
API, the flights, the study files and the APDB builder all check their inputs
with its one validator, :meth:`OperatingEnvelope.violations` (or
:meth:`~OperatingEnvelope.require`), so that a value outside a limit is refused
with the same message wherever it is given.

Limits and their quantities (``name`` in messages; the unit in the name):

============================  ===============================================
quantity                      range
============================  ===============================================
``mass_kg``                   [mass_min_kg, mass_max_kg]
``cg_pct_mac``                [cg_min_pct_mac, cg_max_pct_mac]
``cas_kt``                    [cas_min_kt, vmo_kt], above 0 (Vmo)
``mach``                      [mach_min, mmo], above 0 (Mmo)
``altitude_ft``               [altitude_min_ft, altitude_max_ft] (ceiling)
``isa_dev_K``                 [isa_dev_min_K, isa_dev_max_K]
``wind_kt``                   [−wind_max_kt, wind_max_kt] (along or across)
``wind_gradient_kt_per_ft``   [−wind_gradient_max, wind_gradient_max]
============================  ===============================================

With an aircraft's configuration data the envelope carries its
:class:`Placards`, and :meth:`OperatingEnvelope.require_placards` refuses a CAS
above the VFE of a point's flap setting (``(0, 185] kt (VFE flaps 30)``) or
above VLE with the gear down, a flap setting that is not tabulated and a
speedbrake deflection beyond the maximum, in the same message style.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox.errors import EnvelopeError

FloatArray = npt.NDArray[np.float64]
Messages = npt.NDArray[np.object_]

WIND_MAX_KT = 250.0
"""Largest wind component accepted, along or across the track [kt]. The strongest
jet-stream cores observed over the North Atlantic and Japan reach about 200–250 kt."""
WIND_GRADIENT_MAX_KT_PER_FT = 0.01
"""Largest vertical wind gradient accepted [kt/ft]: 10 kt per 1,000 ft, above the
strong shear of a jet-stream's flanks (a few kt per 1,000 ft)."""

QUANTITIES = ("mass_kg", "cg_pct_mac", "cas_kt", "mach", "altitude_ft", "isa_dev_K", "wind_kt",
              "wind_gradient_kt_per_ft")
"""The quantities an envelope limits (see the module docstring)."""
LOWER_LIMITS = frozenset({"mass_min_kg", "cg_min_pct_mac", "altitude_min_ft", "isa_dev_min_K",
                          "cas_min_kt", "mach_min"})
"""The fields that are lower ends of a range (the others are upper ends)."""


@dataclass(frozen=True)
class Bound:
    """The allowed range of one quantity.

    ``low_open`` marks a strict lower limit (speeds must be positive);
    ``label`` names the limit in messages (``"Vmo"``, ``"ceiling"``).
    """

    low: float
    high: float
    unit: str
    low_open: bool = False
    label: str = ""

    def contains(self, values: Any) -> npt.NDArray[np.bool_]:
        """Whether each value lies in the range (NaN never does)."""
        v = np.asarray(values, dtype=float)
        above = v > self.low if self.low_open else v >= self.low
        return above & (v <= self.high)

    def text(self) -> str:
        """The range as written in messages, e.g. ``(0, 335] kt (Vmo)``."""
        unit = f" {self.unit}" if self.unit else ""
        label = f" ({self.label})" if self.label else ""
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]{unit}{label}"


@dataclass(frozen=True)
class Placards:
    """The configuration placards: VFE per flap setting, VLE, the speedbrake maximum.

    ``vfe_kt[i]`` belongs to ``flap_settings_deg[i]`` (Vmo for flaps up) [kt CAS].
    """

    flap_settings_deg: tuple[float, ...]
    vfe_kt: tuple[float, ...]
    vle_kt: float
    speedbrake_max_deg: float

    def bound(self, flap_deg: float | None = None, *, gear: bool = False) -> Bound:
        """The CAS range of a flap setting, or with ``gear`` of the extended gear."""
        if gear:
            return Bound(0.0, self.vle_kt, "kt", True, "VLE, gear down")
        assert flap_deg is not None
        vfe = self.vfe_kt[self.flap_settings_deg.index(float(flap_deg))]
        return Bound(0.0, vfe, "kt", True, f"VFE flaps {flap_deg:g}")


@dataclass(frozen=True)
class OperatingEnvelope:
    """The limits inputs must lie within (units in the names).

    Parameters
    ----------
    mass_min_kg, mass_max_kg : float
        Mass range [kg].
    cg_min_pct_mac, cg_max_pct_mac : float
        Centre-of-gravity range [% MAC].
    vmo_kt, mmo : float
        Maximum operating CAS [kt] and Mach number.
    altitude_min_ft, altitude_max_ft : float
        Pressure-altitude range [ft]: the data's lower end and the certified
        ceiling (or the data's top, if lower).
    isa_dev_min_K, isa_dev_max_K : float
        Temperature-deviation range [K] (the engine tables').
    cas_min_kt, mach_min : float
        Lowest CAS [kt] and Mach number (0 for an aircraft; a database's grids'
        lower ends).
    wind_max_kt : float
        Largest wind component along or across the track [kt].
    wind_gradient_max_kt_per_ft : float
        Largest vertical gradient of the along-track wind [kt/ft].
    source : str
        Whose envelope it is, for messages (``"aircraft 'crj700'"``).
    placards : Placards, optional
        The configuration placards (None: clean flight only).
    """

    mass_min_kg: float
    mass_max_kg: float
    cg_min_pct_mac: float
    cg_max_pct_mac: float
    vmo_kt: float
    mmo: float
    altitude_min_ft: float
    altitude_max_ft: float
    isa_dev_min_K: float
    isa_dev_max_K: float
    cas_min_kt: float = 0.0
    mach_min: float = 0.0
    wind_max_kt: float = WIND_MAX_KT
    wind_gradient_max_kt_per_ft: float = WIND_GRADIENT_MAX_KT_PER_FT
    source: str = "the operating envelope"
    placards: Placards | None = None

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name in ("source", "placards"):
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not math.isfinite(value):
                raise EnvelopeError(f"{self.source}: {f.name} must be a finite number, "
                                    f"got {value!r}")
            object.__setattr__(self, f.name, float(value))
        for name, bound in self.bounds().items():
            if not bound.low <= bound.high:
                raise EnvelopeError(f"{self.source}: the {name} range {bound.text()} is empty")

    # ------------------------------------------------------------------ ranges
    def bounds(self) -> dict[str, Bound]:
        """The allowed range of every quantity (:data:`QUANTITIES`)."""
        wind, grad = self.wind_max_kt, self.wind_gradient_max_kt_per_ft
        return {
            "mass_kg": Bound(self.mass_min_kg, self.mass_max_kg, "kg"),
            "cg_pct_mac": Bound(self.cg_min_pct_mac, self.cg_max_pct_mac, "% MAC"),
            "cas_kt": Bound(self.cas_min_kt, self.vmo_kt, "kt", self.cas_min_kt == 0.0, "Vmo"),
            "mach": Bound(self.mach_min, self.mmo, "", self.mach_min == 0.0, "Mmo"),
            "altitude_ft": Bound(self.altitude_min_ft, self.altitude_max_ft, "ft", False,
                                 "ceiling"),
            "isa_dev_K": Bound(self.isa_dev_min_K, self.isa_dev_max_K, "K"),
            "wind_kt": Bound(-wind, wind, "kt"),
            "wind_gradient_kt_per_ft": Bound(-grad, grad, "kt/ft"),
        }

    @functools.cached_property
    def _bounds(self) -> dict[str, Bound]:
        return self.bounds()  # (made once: the envelope is frozen)

    def bound(self, quantity: str) -> Bound:
        """The allowed range of one quantity."""
        try:
            return self._bounds[quantity]
        except KeyError:
            raise EnvelopeError(f"unknown envelope quantity {quantity!r}; known: "
                                f"{', '.join(QUANTITIES)}") from None

    # --------------------------------------------------------------- validator
    def message(self, name: str, value: float, quantity: str | None = None) -> str:
        """The message for a value outside the range of ``quantity`` (default: ``name``)."""
        bound = self.bound(quantity or name)
        unit = f" {bound.unit}" if bound.unit else ""
        shown = f"{value:.6g}{unit}" if math.isfinite(value) else repr(value)
        return f"{name} = {shown} is outside {bound.text()} of {self.source}"

    def violations(self, name: str, values: Any, quantity: str | None = None) -> Messages:
        """One message per value: ``""`` inside the range, the reason outside.

        Parameters
        ----------
        name : str
            The input's name, as the user gave it (``cas2_kt``).
        values : array_like
            Its values, in the unit of ``quantity``.
        quantity : str, optional
            The limited quantity (:data:`QUANTITIES`); default ``name``.

        Returns
        -------
        ndarray of object
            Messages of the shape of ``values``.
        """
        v = np.asarray(values, dtype=float)
        bad = ~self.bound(quantity or name).contains(v)
        out = np.full(v.shape, "", dtype=object)
        flat = out.reshape(-1)  # a view: out is new and contiguous
        for i in np.flatnonzero(bad):
            flat[i] = self.message(name, float(v.flat[i]), quantity)
        return out

    def require(self, name: str, values: Any, quantity: str | None = None) -> None:
        """Raise :class:`EnvelopeError` for the first value outside the range.

        The message names the input, the value and the allowed range, and says
        how many values are outside when there are several.
        """
        v = np.asarray(values, dtype=float)
        bad = ~self.bound(quantity or name).contains(v)
        if np.any(bad):
            first = float(v[bad].flat[0])
            extra = f" ({int(bad.sum())} of {v.size} values are outside)" if bad.sum() > 1 else ""
            raise EnvelopeError(self.message(name, first, quantity) + extra)

    # ------------------------------------------------------------ derived ones
    def narrowed(self, *, source: str, clean: bool = False, **limits: float
                 ) -> OperatingEnvelope:
        """A copy with some limits tightened (never widened) and another ``source``.

        With ``clean`` the copy has no placards (clean flight only, as for a
        database of clean trims).

        Raises
        ------
        EnvelopeError
            A limit that would widen the envelope.
        """
        for key, value in limits.items():
            current = getattr(self, key)
            widens = value < current if key in LOWER_LIMITS else value > current
            if widens and not math.isclose(value, current, rel_tol=1e-12, abs_tol=1e-12):
                raise EnvelopeError(f"{source}: {key} = {value:g} would widen {self.source}'s "
                                    f"{key} = {current:g}")
        if clean:
            return replace(self, source=source, placards=None, **limits)
        return replace(self, source=source, **limits)

    def as_dict(self) -> dict[str, float]:
        """The numeric limits by field name (units in the names)."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name not in ("source", "placards")}

    # --------------------------------------------------------------- placards
    def placard_violations(self, cas_kt: Any, flap_deg: Any = 0.0, gear_down: Any = False,
                           speedbrake_deg: Any = 0.0, *, name: str = "cas_kt") -> Messages:
        """One message per point: ``""`` within the placards, the reason outside.

        A point is outside when its flap setting is not one of the placards'
        settings (or flaps are asked for without placards), its speedbrake
        deflection is outside [0, maximum], its CAS is above the VFE of its setting,
        or above VLE with the gear down. Arrays broadcast.
        """
        v, f, g, sb = np.broadcast_arrays(np.asarray(cas_kt, dtype=float),
                                          np.asarray(flap_deg, dtype=float),
                                          np.asarray(gear_down, dtype=bool),
                                          np.asarray(speedbrake_deg, dtype=float))
        out = np.full(v.shape, "", dtype=object)
        p = self.placards
        settings = np.array((0.0,) if p is None else p.flap_settings_deg)
        vfe = np.array((np.inf,) if p is None else p.vfe_kt)
        sb_max = 0.0 if p is None else p.speedbrake_max_deg
        vle = np.inf if p is None else p.vle_kt
        # the checks, array-wise; the first failing one names the point
        k = np.clip(np.searchsorted(settings, f), 0, settings.size - 1)
        unknown = settings[k] != f
        brake = ~((sb >= 0.0) & (sb <= sb_max)) & ~unknown
        no_data = g & (p is None) & ~unknown & ~brake
        over_vfe = ~(v <= vfe[k]) & ~unknown & ~brake & ~no_data
        over_vle = g & ~(v <= vle) & ~unknown & ~brake & ~no_data & ~over_vfe
        flat = out.reshape(-1)
        listed = [float(x) for x in settings]
        missing = "" if p is not None else " (the aircraft has no configuration data)"
        for i in np.flatnonzero(unknown):
            flat[i] = (f"flap_deg = {f.flat[i]:.6g} deg is not a flap setting of {self.source}: "
                       f"the settings are {listed} deg{missing}")
        for i in np.flatnonzero(brake):
            flat[i] = (f"speedbrake_deg = {sb.flat[i]:.6g} deg is outside [0, {sb_max:g}] deg "
                       f"(speedbrake maximum) of {self.source}")
        for i in np.flatnonzero(no_data):
            flat[i] = f"gear_down = True needs configuration data, which {self.source} has not"
        if p is not None:
            for i in np.flatnonzero(over_vfe):
                bound = p.bound(float(f.flat[i]))
                flat[i] = f"{name} = {v.flat[i]:.6g} kt is outside {bound.text()} of {self.source}"
            for i in np.flatnonzero(over_vle):
                flat[i] = (f"{name} = {v.flat[i]:.6g} kt is outside {p.bound(gear=True).text()} "
                           f"of {self.source}")
        return out

    def require_placards(self, cas_kt: Any, flap_deg: Any = 0.0, gear_down: Any = False,
                         speedbrake_deg: Any = 0.0, *, name: str = "cas_kt") -> None:
        """Raise :class:`EnvelopeError` for the first point outside the placards
        (:meth:`placard_violations`), saying how many are outside."""
        messages = self.placard_violations(cas_kt, flap_deg, gear_down, speedbrake_deg,
                                           name=name)
        bad = messages != ""
        if np.any(bad):
            extra = (f" ({int(bad.sum())} of {bad.size} values are outside)" if bad.sum() > 1
                     else "")
            raise EnvelopeError(str(messages[bad].flat[0]) + extra)
