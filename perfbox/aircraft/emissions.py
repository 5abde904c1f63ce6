"""Engine emissions: CO₂, H₂O and SO₂ from the fuel burned, NOx, CO and HC by BFFM2.

Fuel-proportional species (emission index EI in kg per kg of fuel):

* CO₂ 3.16 kg/kg — the ICAO Carbon Emissions Calculator methodology and
  CORSIA (complete combustion of jet fuel with 86 % carbon by mass);
* H₂O 1.23 kg/kg — IPCC (1999), *Aviation and the Global Atmosphere*, §7
  (13.8 % hydrogen by mass);
* SO₂ = 2 × the fuel's sulphur mass fraction (complete oxidation, molar masses
  64.07 / 32.07); the default 600 ppm gives 1.2 g/kg, inside the
  0.8–1.2 g/kg of the EMEP/EEA air pollutant emission inventory guidebook
  (1.A.3.a) and far below the Jet A-1 specification limit of 3,000 ppm.

NOx, CO and HC by the Boeing Fuel Flow Method 2 (BFFM2; DuBois & Paynter,
SAE 2006-01-1987) from the engine's four ICAO Engine Emissions Databank points
(7, 30, 85 and 100 % of rated thrust, sea-level static):

1. installation correction: the databank fuel flows times r = 1.010, 1.013,
   1.020, 1.100 (bleed and installation effects);
2. reference curves in log–log: NOx through the four points (piecewise
   linear, the end segments extended); CO and HC bilinear, the line through
   the 7 and 30 % points and the horizontal line at the mean of the 85 and
   100 % indices, the larger of the two;
3. the flight fuel flow per engine W_f corrected to sea level,
   W_ff = (W_f / δ) θ^3.8 exp(0.2 M²), with δ = p/p₀ and θ = T/T₀ of the
   ambient air;
4. EI_HC = REI_HC θ^3.3 / δ^1.02, EI_CO = REI_CO θ^3.3 / δ^1.02 and
   EI_NOx = REI_NOx (δ^1.02 / θ^3.3)^½ exp(H), H = −19.0 (ω − 0.0063), the
   specific humidity ω [kg/kg] from the relative humidity φ by
   ω = 0.62198 φ p_v / (p − φ p_v) and the saturation vapour pressure of the
   method's Goff–Gratch form.

Every function broadcasts its arguments (numpy arrays in, arrays out).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import coerce
from perfbox.atmosphere import pressure, temperature
from perfbox.atmosphere.constants import P0, T0
from perfbox.atmosphere.kernels import _p, _t_std
from perfbox.errors import EnvelopeError, TableError
from perfbox.tables.loading import read_toml
from perfbox.units import FT

FloatArray = npt.NDArray[np.float64]

EI_CO2_KG_PER_KG = 3.16
"""CO₂ per kg of fuel [kg/kg] (ICAO Carbon Emissions Calculator; CORSIA)."""
EI_H2O_KG_PER_KG = 1.23
"""H₂O per kg of fuel [kg/kg] (IPCC 1999, §7)."""
FUEL_SULPHUR_PPM = 600.0
"""Default fuel sulphur content [ppm by mass]."""
SO2_PER_SULPHUR = 64.066 / 32.065
"""kg of SO₂ per kg of sulphur (molar masses)."""
INSTALLATION_FACTORS = (1.010, 1.013, 1.020, 1.100)
"""BFFM2 fuel-flow installation factors at 7, 30, 85, 100 % thrust."""
RELATIVE_HUMIDITY = 0.6
"""Default relative humidity of the ambient air [-] for the NOx humidity term."""
THRUST_PCT = (7.0, 30.0, 85.0, 100.0)
"""The ICAO LTO thrust settings [% of rated thrust]."""
SPECIES = ("co2", "h2o", "so2", "nox", "co", "hc")
"""Emitted species, in the order of the history and summary columns."""


@dataclass(frozen=True)
class EmissionsData:
    """An engine's ICAO databank points (per engine, sea-level static).

    Parameters
    ----------
    source : str
        Where the points come from (databank and UID).
    fuel_flow_kgps : tuple of 4 float
        Fuel flow at 7, 30, 85 and 100 % thrust [kg/s], increasing.
    ei_nox_g_per_kg, ei_co_g_per_kg, ei_hc_g_per_kg : tuple of 4 float
        Emission indices at those points [g/kg], positive.
    thrust_pct : tuple of 4 float
        The thrust settings [%] (the ICAO 7, 30, 85, 100).
    installation_factors : tuple of 4 float
        BFFM2 fuel-flow installation factors [-].
    fuel_sulphur_ppm : float
        Fuel sulphur content [ppm by mass] for SO₂.
    """

    source: str
    fuel_flow_kgps: tuple[float, ...]
    ei_nox_g_per_kg: tuple[float, ...]
    ei_co_g_per_kg: tuple[float, ...]
    ei_hc_g_per_kg: tuple[float, ...]
    thrust_pct: tuple[float, ...] = THRUST_PCT
    installation_factors: tuple[float, ...] = INSTALLATION_FACTORS
    fuel_sulphur_ppm: float = FUEL_SULPHUR_PPM

    def __post_init__(self) -> None:
        for name in ("fuel_flow_kgps", "ei_nox_g_per_kg", "ei_co_g_per_kg", "ei_hc_g_per_kg",
                     "thrust_pct", "installation_factors"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape != (4,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
                raise TableError(f"[emissions] {name} must be 4 positive numbers, got "
                                 f"{list(getattr(self, name))}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        if np.any(np.diff(self.fuel_flow_kgps) <= 0):
            raise TableError(f"[emissions] fuel_flow_kgps must increase with thrust, got "
                             f"{list(self.fuel_flow_kgps)}")
        s = self.fuel_sulphur_ppm
        if not (isinstance(s, int | float) and 0.0 <= s <= 3000.0):
            raise TableError(f"[emissions] fuel_sulphur_ppm = {s} is outside [0, 3000] ppm")

    @property
    def reference_fuel_flow_kgps(self) -> FloatArray:
        """The installation-corrected databank fuel flows [kg/s]."""
        return np.asarray(self.fuel_flow_kgps) * np.asarray(self.installation_factors)

    @property
    def ei_so2_kg_per_kg(self) -> float:
        """SO₂ per kg of fuel [kg/kg]."""
        return SO2_PER_SULPHUR * self.fuel_sulphur_ppm * 1e-6


def load_emissions(engine_dir: str | Path) -> EmissionsData | None:
    """The ``[emissions]`` section of an engine directory's ``engine.toml`` (None without one)."""
    manifest = Path(engine_dir) / "engine.toml"
    data = read_toml(manifest).get("emissions")
    if data is None:
        return None
    if not isinstance(data, dict):
        raise TableError(f"manifest {manifest}: [emissions] must be a table")
    known = set(EmissionsData.__dataclass_fields__)
    unknown = sorted(set(data) - known)
    if unknown:
        raise TableError(f"manifest {manifest}: unknown key(s) {unknown} in [emissions]; "
                         f"known keys are {sorted(known)}")
    try:
        return EmissionsData(**{k: (tuple(v) if isinstance(v, list) else v)
                                for k, v in data.items()})
    except TypeError as exc:
        raise TableError(f"manifest {manifest}: [emissions]: {exc}") from None


# ------------------------------------------------------------- BFFM2 pieces
def _log_interp(x: FloatArray, xp: FloatArray, yp: FloatArray) -> FloatArray:
    """Piecewise-linear interpolation of log10 y in log10 x, end segments extended."""
    lx, lxp, lyp = np.log10(x), np.log10(xp), np.log10(yp)
    k = np.clip(np.searchsorted(lxp, lx) - 1, 0, lxp.size - 2)
    slope = (lyp[k + 1] - lyp[k]) / (lxp[k + 1] - lxp[k])
    return 10.0 ** (lyp[k] + slope * (lx - lxp[k]))


def _bilinear(x: FloatArray, xp: FloatArray, yp: FloatArray) -> FloatArray:
    """The CO/HC curve: the larger of the 7–30 % line and the 85/100 % mean level."""
    lx, lxp, lyp = np.log10(x), np.log10(xp), np.log10(yp)
    slope = (lyp[1] - lyp[0]) / (lxp[1] - lxp[0])
    low = lyp[0] + slope * (lx - lxp[0])
    high = np.log10(0.5 * (yp[2] + yp[3]))
    return 10.0 ** np.maximum(low, high)


def reference_indices(data: EmissionsData, fuel_flow_ref_kgps: Any) -> dict[str, FloatArray]:
    """The sea-level reference indices REI [g/kg] at a corrected fuel flow [kg/s per engine]."""
    wff = np.asarray(fuel_flow_ref_kgps, dtype=float)
    xp = data.reference_fuel_flow_kgps
    return {"nox": _log_interp(wff, xp, np.asarray(data.ei_nox_g_per_kg)),
            "co": _bilinear(wff, xp, np.asarray(data.ei_co_g_per_kg)),
            "hc": _bilinear(wff, xp, np.asarray(data.ei_hc_g_per_kg))}


def saturation_vapour_pressure_Pa(temperature_K: Any) -> FloatArray:
    """Saturation vapour pressure over water [Pa] of BFFM2's Goff–Gratch form."""
    t_c = np.asarray(temperature_K, dtype=float) - 273.15
    r = 373.16 / (t_c + 273.16)
    beta = (7.90298 * (1.0 - r) + 3.00571 + 5.02808 * np.log10(r)
            + 1.3816e-7 * (1.0 - 10.0 ** (11.344 * (1.0 - 1.0 / r)))
            + 8.1328e-3 * (10.0 ** (3.49149 * (1.0 - r)) - 1.0))
    return 0.014504 * 10.0 ** beta * 6894.757  # psia -> Pa


def specific_humidity(pressure_Pa: Any, temperature_K: Any, relative_humidity: Any) -> FloatArray:
    """Specific humidity ω [kg/kg] of air at p [Pa], T [K] and relative humidity φ [-]."""
    pv = np.asarray(relative_humidity, dtype=float) * saturation_vapour_pressure_Pa(
        temperature_K)
    return 0.62198 * pv / (np.asarray(pressure_Pa, dtype=float) - pv)


def bffm2(
    data: EmissionsData,
    *,
    fuel_flow_kgps: Any,
    altitude_ft: Any,
    mach: Any,
    isa_dev_K: Any = 0.0,
    relative_humidity: Any = RELATIVE_HUMIDITY,
) -> dict[str, FloatArray]:
    """NOx, CO and HC emission indices [g/kg] in flight by BFFM2.

    Parameters
    ----------
    data : EmissionsData
        The engine's databank points.
    fuel_flow_kgps : array_like
        Fuel flow per engine [kg/s], > 0.
    altitude_ft : array_like
        Pressure altitude [ft].
    mach : array_like
        Mach number [-].
    isa_dev_K : array_like
        Temperature deviation from ISA [K].
    relative_humidity : array_like
        Relative humidity of the ambient air [-] in [0, 1].

    Returns
    -------
    dict of str to ndarray
        ``nox``, ``co``, ``hc`` [g/kg], broadcast over the inputs.
    """
    wf = coerce.real_array("fuel_flow_kgps", fuel_flow_kgps)
    if np.any(wf <= 0):
        raise EnvelopeError(f"fuel_flow_kgps = {wf[wf <= 0].ravel()[0]:.6g} kg/s must be > 0")
    phi = coerce.real_array("relative_humidity", relative_humidity)
    if np.any((phi < 0) | (phi > 1)):
        raise EnvelopeError(f"relative_humidity = {phi[(phi < 0) | (phi > 1)].ravel()[0]:.6g} "
                            "is outside [0, 1]")
    h = coerce.real_array("altitude_ft", altitude_ft) * FT
    m = coerce.real_array("mach", mach)
    t = np.asarray(temperature(h, isa_dev=coerce.real_array("isa_dev_K", isa_dev_K)), float)
    p = np.asarray(pressure(h), dtype=float)
    return _bffm2(data, wf, m, t, p, phi)


def _bffm2(data: EmissionsData, wf: FloatArray, m: FloatArray, t: FloatArray, p: FloatArray,
           phi: Any) -> dict[str, FloatArray]:
    """:func:`bffm2` of checked arrays: fuel flow per engine [kg/s] > 0, Mach, the ambient
    temperature [K] and pressure [Pa], relative humidity [-] in [0, 1]."""
    theta, delta = t / T0, p / P0
    wff = wf / delta * theta ** 3.8 * np.exp(0.2 * m * m)
    rei = reference_indices(data, wff)
    omega = specific_humidity(p, t, phi)
    hum = -19.0 * (omega - 0.0063)
    alt = theta ** 3.3 / delta ** 1.02
    return {"nox": rei["nox"] * np.sqrt(1.0 / alt) * np.exp(hum),
            "co": rei["co"] * alt, "hc": rei["hc"] * alt}


def fuel_indices(data: EmissionsData | None) -> dict[str, float]:
    """The emission indices that follow from the fuel alone [kg/kg]: CO₂ and H₂O at the
    constants of this module, SO₂ from the databank's fuel sulphur (the module's default
    sulphur when ``data`` is None)."""
    so2 = (SO2_PER_SULPHUR * FUEL_SULPHUR_PPM * 1e-6 if data is None else
           data.ei_so2_kg_per_kg)
    return {"co2": EI_CO2_KG_PER_KG, "h2o": EI_H2O_KG_PER_KG, "so2": float(so2)}


def flown_indices(data: EmissionsData | None, fuel_flow_kgps: FloatArray,
                  altitude_ft: FloatArray, mach: FloatArray, isa_dev_K: FloatArray,
                  relative_humidity: float) -> dict[str, FloatArray]:
    """:func:`emission_indices` at flown nodes, whose altitudes [ft], Mach numbers and ΔISA
    [K] the flight has checked (flat arrays of one size; the relative humidity [-] in
    [0, 1]): the same values without the argument checks, the atmosphere's kernels
    called directly."""

    def at(ok: npt.NDArray[np.bool_]) -> dict[str, FloatArray]:
        assert data is not None  # (_indices asks only with databank points)
        h = altitude_ft[ok] * FT
        return _bffm2(data, fuel_flow_kgps[ok], mach[ok], _t_std(h) + isa_dev_K[ok], _p(h),
                      np.asarray(relative_humidity, dtype=float))

    return _indices(data, fuel_flow_kgps, fuel_flow_kgps.shape, at)


def _indices(data: EmissionsData | None, wf: FloatArray, shape: tuple[int, ...],
             bffm2_at: Any) -> dict[str, FloatArray]:
    """Every species' index [kg/kg] over ``shape``: CO₂, H₂O and SO₂ from the fuel, NOx,
    CO and HC from ``bffm2_at(ok)`` (their BFFM2 indices [g/kg] where the fuel flow per
    engine ``wf`` [kg/s] is finite and positive, NaN elsewhere and without ``data``)."""
    out = {s: np.full(shape, value) for s, value in fuel_indices(data).items()}
    ok = np.broadcast_to(np.isfinite(wf) & (wf > 0), shape)
    g = {s: np.full(shape, np.nan) for s in ("nox", "co", "hc")}
    if data is not None and np.any(ok):
        ei = bffm2_at(ok)
        for s in g:
            g[s][ok] = ei[s]
    for s in ("nox", "co", "hc"):
        out[s] = g[s] * 1e-3
    return out


def emission_indices(
    data: EmissionsData | None,
    *,
    fuel_flow_kgps: Any,
    altitude_ft: Any,
    mach: Any,
    isa_dev_K: Any = 0.0,
    relative_humidity: Any = RELATIVE_HUMIDITY,
) -> dict[str, FloatArray]:
    """Every species' emission index [kg/kg] (NaN for NOx/CO/HC without databank points).

    ``fuel_flow_kgps`` is per engine. CO₂ and H₂O at the constants of this
    module, SO₂ from the fuel sulphur (the default when ``data`` is None).
    """
    wf = np.asarray(fuel_flow_kgps, dtype=float)
    shape = np.broadcast_shapes(wf.shape, np.shape(altitude_ft), np.shape(mach),
                                np.shape(isa_dev_K))

    def at(ok: npt.NDArray[np.bool_]) -> dict[str, FloatArray]:
        assert data is not None  # (_indices asks only with databank points)
        args = [np.broadcast_to(np.asarray(a, dtype=float), shape)[ok]
                for a in (wf, altitude_ft, mach, isa_dev_K, relative_humidity)]
        return bffm2(data, fuel_flow_kgps=args[0], altitude_ft=args[1], mach=args[2],
                     isa_dev_K=args[3], relative_humidity=args[4])

    return _indices(data, wf, shape, at)
