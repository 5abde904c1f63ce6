"""International Standard Atmosphere with a temperature deviation, and airspeeds.

Conventions
-----------
* ``h`` is the **pressure altitude** [m], a geopotential altitude in the
  standard atmosphere: the pressure follows the *standard* temperature
  profile whatever the deviation. Temperature, density and speed of sound use
  the actual temperature ``T = T_std(h) + isa_dev``, with ``isa_dev`` (ΔISA
  [K]) constant with altitude.
* Layers (ICAO Doc 7488 / U.S. Standard Atmosphere 1976): lapse −6.5 K/km to
  the tropopause at 11,000 m, isothermal 216.65 K to 20,000 m, then +1.0 K/km
  up to 32,000 m. The valid range is −1,000 m to 32,000 m.
* Pressure is continuous across the layer boundaries: the tropopause pressure
  follows from the tropospheric law with R = 287.05287 J/(kg K)
  (22,632.04 Pa; tables computed with the older USSA gas constant print 22,632.06 Pa,
  0.9 ppm higher). This keeps :func:`pressure_altitude` an exact inverse.
* Airspeeds use the subsonic compressible-flow relations (no shock ahead of
  the pitot): Mach numbers are limited to ``[0, 1)`` and calibrated airspeeds
  to ``[0, a0)``, a0 the sea-level standard speed of sound.
* Speed derivatives are taken with respect to the pressure altitude h_p
  (``dtas_dh_*``). The climb rate through the air mass, dH/dt = V sin γ, is a
  geopotential rate; hydrostatics give dh_p/dH = T_std/T
  (:func:`pressure_altitude_rate_ratio`), so dV/dH = (T_std/T) dV/dh_p and a
  pressure-altitude step Δh_p takes Δt = Δh_p (T/T_std) / (V sin γ). The
  energy-share factor uses dV/dH by default, as BADA does.

Every public function broadcasts its arguments: scalars give a
:class:`numpy.float64`, arrays an :class:`numpy.ndarray`, and a
:class:`pandas.Series` argument a Series with the same index. Input outside
the valid range raises :class:`~perfbox.errors.EnvelopeError` naming the
quantity, the first offending value and the allowed range; nothing returns
NaN.

The package: :mod:`.constants` (the ISA constants), :mod:`.isa` (temperature,
pressure, density, speed of sound), :mod:`.airspeeds` (CAS/Mach/TAS, crossover,
speed-schedule rates), and their unchecked array :mod:`.kernels` and argument
:mod:`.checks`.
"""

from __future__ import annotations

from perfbox.atmosphere.airspeeds import (
    cas_to_mach,
    cas_to_tas,
    crossover_altitude,
    dtas_dh_constant_cas,
    dtas_dh_constant_mach,
    energy_share_factor,
    mach_to_cas,
    mach_to_tas,
    tas_to_cas,
    tas_to_mach,
)
from perfbox.atmosphere.constants import (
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
    P_STRAT,
    P_TROP,
    R_AIR,
    RHO0,
    T0,
    T_TROP,
    FloatArray,
    FloatLike,
    FloatResult,
    RateBasis,
)
from perfbox.atmosphere.isa import (
    density,
    isa_table,
    pressure,
    pressure_altitude,
    pressure_altitude_rate_ratio,
    speed_of_sound,
    temperature,
)
from perfbox.atmosphere.kernels import (
    cas_partials_unchecked,
    cas_to_mach_array,
    cas_to_mach_tas_array,
    density_array,
    dtas_dh_constant_cas_unchecked,
    dtas_dh_constant_mach_unchecked,
    mach_to_cas_array,
    mach_to_cas_tas_array,
    rate_ratio_unchecked,
    tas_to_cas_array,
    tas_to_mach_cas_array,
)

__all__ = [
    "RateBasis",
    "FloatArray",
    "FloatLike",
    "FloatResult",
    "R_AIR",
    "KAPPA",
    "P0",
    "T0",
    "LAPSE",
    "H_TROP",
    "T_TROP",
    "H_STRAT",
    "LAPSE_STRAT",
    "H_MIN",
    "H_MAX",
    "MACH_MAX",
    "P_TROP",
    "P_STRAT",
    "A0",
    "RHO0",
    "temperature",
    "pressure",
    "density",
    "speed_of_sound",
    "pressure_altitude",
    "pressure_altitude_rate_ratio",
    "isa_table",
    "cas_to_mach",
    "mach_to_cas",
    "mach_to_tas",
    "tas_to_mach",
    "cas_to_tas",
    "tas_to_cas",
    "crossover_altitude",
    "dtas_dh_constant_cas",
    "dtas_dh_constant_mach",
    "energy_share_factor",
    "cas_to_mach_tas_array",
    "mach_to_cas_tas_array",
    "tas_to_mach_cas_array",
    "cas_to_mach_array",
    "mach_to_cas_array",
    "tas_to_cas_array",
    "density_array",
    "rate_ratio_unchecked",
    "dtas_dh_constant_cas_unchecked",
    "dtas_dh_constant_mach_unchecked",
    "cas_partials_unchecked",
]
