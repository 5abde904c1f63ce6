"""Tests of perfbox.atmosphere against published tables and closed forms."""

from __future__ import annotations

import argparse
import io
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perfbox import atmosphere as atm
from perfbox.cli import atmosphere as command
from perfbox.errors import EnvelopeError, PerfboxError
from perfbox.units import FT, G0, KT

# U.S. Standard Atmosphere 1976 (NOAA/NASA/USAF), identical below 32 km to the
# ICAO Standard Atmosphere (Doc 7488/3), tabulated at geopotential altitude H:
# H [m] -> (T [K], p [Pa], rho [kg/m^3], a [m/s]). Compared at rtol 1e-4, which
# covers the rounding of the printed digits (at most 6e-5 relative here).
USSA_1976 = {
    0.0: (288.15, 101325.0, 1.2250, 340.294),
    5000.0: (255.65, 54019.9, 0.73612, 320.529),
    11000.0: (216.65, 22632.1, 0.36392, 295.069),
    15000.0: (216.65, 12044.6, 0.19367, 295.069),
    20000.0: (216.65, 5474.89, 0.088035, 295.069),
}
# The +1 K/km layer of the same standard: H -> (T, p, rho), rtol 1e-4.
USSA_1976_UPPER = {
    25000.0: (221.65, 2511.02, 0.039466),
    32000.0: (228.65, 868.019, 0.013225),
}


@pytest.mark.parametrize("h", sorted(USSA_1976))
def test_standard_table(h: float) -> None:
    t_ref, p_ref, rho_ref, a_ref = USSA_1976[h]
    assert atm.temperature(h) == pytest.approx(t_ref, rel=1e-4)
    assert atm.pressure(h) == pytest.approx(p_ref, rel=1e-4)
    assert atm.density(h) == pytest.approx(rho_ref, rel=1e-4)
    assert atm.speed_of_sound(h) == pytest.approx(a_ref, rel=1e-4)


@pytest.mark.parametrize("h", sorted(USSA_1976_UPPER))
def test_standard_table_upper_layer(h: float) -> None:
    t_ref, p_ref, rho_ref = USSA_1976_UPPER[h]
    assert atm.temperature(h) == pytest.approx(t_ref, rel=1e-4)
    assert atm.pressure(h) == pytest.approx(p_ref, rel=1e-4)
    assert atm.density(h) == pytest.approx(rho_ref, rel=1e-4)


def test_pressure_continuous_and_monotonic() -> None:
    # Continuity across the layer boundaries (the laws are joined there) to 1e-9,
    # and strictly decreasing pressure over the whole range.
    for boundary in (atm.H_TROP, atm.H_STRAT):
        below, above = atm.pressure(np.array([boundary - 1e-6, boundary + 1e-6]))
        assert below == pytest.approx(above, rel=1e-9)
    h = np.linspace(atm.H_MIN, atm.H_MAX, 20001)
    assert np.all(np.diff(atm.pressure(h)) < 0.0)


def test_pressure_altitude_inverts_pressure() -> None:
    h = np.concatenate([np.linspace(atm.H_MIN, atm.H_MAX, 3001), [atm.H_TROP, atm.H_STRAT]])
    np.testing.assert_allclose(atm.pressure_altitude(atm.pressure(h)), h, rtol=0, atol=1e-7)


# ---------------------------------------------------------------- airspeeds


def test_reference_250_kcas_at_10000_ft() -> None:
    # docs/physics.md §1.2 reference: M 0.4523 (printed to 4 decimals, so +-5e-5) and
    # 288.7 KTAS (printed to 0.1 kt, so +-0.05 kt).
    h = 10000.0 * FT
    assert atm.cas_to_mach(250.0 * KT, h) == pytest.approx(0.4523, abs=5e-5)
    assert atm.cas_to_tas(250.0 * KT, h) / KT == pytest.approx(288.7, abs=0.05)


def test_reference_crossover_290_kcas_m077() -> None:
    # docs/physics.md §1.2 reference: 30,229 ft, +-5 ft.
    assert atm.crossover_altitude(290.0 * KT, 0.77) / FT == pytest.approx(30229.0, abs=5.0)


def test_crossover_gives_equal_tas_for_any_isa_dev() -> None:
    # At the crossover both schedules give the same TAS, whatever the deviation.
    cas, mach = np.array([250.0, 290.0, 320.0]) * KT, np.array([0.70, 0.77, 0.82])
    h = atm.crossover_altitude(cas, mach)
    for dev in (-25.0, 0.0, 20.0):
        np.testing.assert_allclose(
            atm.cas_to_tas(cas, h, isa_dev=dev), atm.mach_to_tas(mach, h, isa_dev=dev), rtol=1e-12
        )


def test_sea_level_standard_cas_equals_tas() -> None:
    # By definition of CAS: at p0 and T0, CAS = TAS (closed form, to rounding).
    cas = np.linspace(0.0, 300.0, 31)
    np.testing.assert_allclose(atm.cas_to_tas(cas, 0.0), cas, rtol=1e-12, atol=1e-12)


def test_isa_deviation_plus_15() -> None:
    # Pressure-altitude convention: pressure and the CAS-Mach relation do not
    # depend on ISA deviation; density scales with T_std/T; the TAS of a CAS
    # or a Mach scales with sqrt(T/T_std) (closed forms, rtol 1e-12).
    h = np.array([0.0, 3048.0, 9000.0, 12000.0, 16000.0])
    t_std = atm.temperature(h)
    ratio = (t_std + 15.0) / t_std
    np.testing.assert_allclose(atm.temperature(h, isa_dev=15.0), t_std + 15.0, rtol=1e-15)
    np.testing.assert_allclose(atm.pressure(h, isa_dev=15.0), atm.pressure(h), rtol=1e-15)
    np.testing.assert_allclose(atm.density(h, isa_dev=15.0), atm.density(h) / ratio, rtol=1e-12)
    assert np.all(atm.density(h, isa_dev=15.0) < atm.density(h))
    cas = 110.0
    np.testing.assert_allclose(
        atm.cas_to_mach(cas, h, isa_dev=15.0), atm.cas_to_mach(cas, h), rtol=1e-15
    )
    tas_hot, tas_std = atm.cas_to_tas(cas, h, isa_dev=15.0), atm.cas_to_tas(cas, h)
    assert np.all(tas_hot > tas_std)
    np.testing.assert_allclose(tas_hot / tas_std, np.sqrt(ratio), rtol=1e-12)
    np.testing.assert_allclose(
        atm.mach_to_tas(0.78, h, isa_dev=15.0) / atm.mach_to_tas(0.78, h),
        np.sqrt(ratio),
        rtol=1e-12,
    )


altitudes = st.floats(0.0, 45000.0 * FT)
deviations = st.floats(-30.0, 30.0)
machs = st.floats(0.1, 0.9)


@settings(max_examples=300, deadline=None)
@given(h=altitudes, dev=deviations, mach=machs)
def test_round_trip_cas_mach(h: float, dev: float, mach: float) -> None:
    # Exact inverse relations: round trips to rtol 1e-10.
    cas = atm.mach_to_cas(mach, h, isa_dev=dev)
    assert atm.cas_to_mach(cas, h, isa_dev=dev) == pytest.approx(mach, rel=1e-10)
    assert atm.mach_to_cas(atm.cas_to_mach(cas, h, isa_dev=dev), h) == pytest.approx(cas, rel=1e-10)


@settings(max_examples=300, deadline=None)
@given(h=altitudes, dev=deviations, mach=machs)
def test_round_trip_tas_cas(h: float, dev: float, mach: float) -> None:
    tas = atm.mach_to_tas(mach, h, isa_dev=dev)
    cas = atm.tas_to_cas(tas, h, isa_dev=dev)
    assert atm.cas_to_tas(cas, h, isa_dev=dev) == pytest.approx(tas, rel=1e-10)
    assert atm.tas_to_mach(tas, h, isa_dev=dev) == pytest.approx(mach, rel=1e-10)


# ---------------------------------------------------------------- dV/dh and energy share

# (pressure altitude [m], Mach at that level): both sides of the tropopause and
# of 20 km, away from the boundaries by more than the difference step.
SCHEDULE_POINTS = [(1500.0, 0.40), (6000.0, 0.60), (10500.0, 0.78), (13000.0, 0.80),
                   (18000.0, 0.75), (24000.0, 0.70)]  # fmt: skip
STEP = 0.5  # central-difference step [m]; truncation error ~ (STEP/8 km)^2 ~ 4e-9


@pytest.mark.parametrize("dev", [-20.0, 0.0, 15.0])
@pytest.mark.parametrize(("h", "mach"), SCHEDULE_POINTS)
def test_dtas_dh_constant_cas_matches_numerical_derivative(h: float, mach: float, dev: float):
    cas = atm.mach_to_cas(mach, h)
    numeric = (
        atm.cas_to_tas(cas, h + STEP, isa_dev=dev) - atm.cas_to_tas(cas, h - STEP, isa_dev=dev)
    ) / (2.0 * STEP)
    closed = atm.dtas_dh_constant_cas(cas, h, isa_dev=dev)
    assert closed == pytest.approx(numeric, rel=1e-6)
    assert closed > 0.0  # TAS rises in a constant-CAS climb


@pytest.mark.parametrize("dev", [-20.0, 0.0, 15.0])
@pytest.mark.parametrize(("h", "mach"), SCHEDULE_POINTS)
def test_dtas_dh_constant_mach_matches_numerical_derivative(h: float, mach: float, dev: float):
    numeric = (
        atm.mach_to_tas(mach, h + STEP, isa_dev=dev) - atm.mach_to_tas(mach, h - STEP, isa_dev=dev)
    ) / (2.0 * STEP)
    closed = atm.dtas_dh_constant_mach(mach, h, isa_dev=dev)
    assert closed == pytest.approx(numeric, rel=1e-6, abs=1e-12)  # exactly 0 at 11-20 km


@pytest.mark.parametrize("dev", [-20.0, 0.0, 15.0])
@pytest.mark.parametrize(("h", "mach"), SCHEDULE_POINTS + [(0.0, 0.15), (3000.0, 0.95)])
def test_cas_partials_match_numerical_derivatives(h: float, mach: float, dev: float):
    """The closed-form dV_c/dV and dV_c/dh_p (the CAS rate of an acceleration) against
    central differences of the public tas_to_cas (truncation ~ (1e-5)^2 in V and
    (STEP / 8 km)^2 in h, far below the 1e-7 asserted)."""
    tas = float(atm.mach_to_tas(mach, h, isa_dev=dev))
    d_v, d_h = atm.cas_partials_unchecked(np.array([tas]), np.array([h]), np.array([dev]))
    dv = 1e-5 * tas
    num_v = (atm.tas_to_cas(tas + dv, h, isa_dev=dev)
             - atm.tas_to_cas(tas - dv, h, isa_dev=dev)) / (2.0 * dv)
    num_h = (atm.tas_to_cas(tas, h + STEP, isa_dev=dev)
             - atm.tas_to_cas(tas, h - STEP, isa_dev=dev)) / (2.0 * STEP)
    assert d_v[0] == pytest.approx(num_v, rel=1e-7)
    assert d_h[0] == pytest.approx(num_h, rel=1e-7)
    assert d_v[0] > 0.0 and d_h[0] < 0.0  # CAS rises with TAS, falls with height at one TAS


def _bada_esf(mach: float, h: float, dev: float, schedule: str) -> float:
    """Energy-share factor as printed in the BADA 3 User Manual (EUROCONTROL), section 3.2.

    f = [1 + kR beta/(2 g0) M^2 (T - dT)/T + (cas term)]^-1 with beta = -0.0065 K/m
    below the tropopause and 0 above, the cas term
    (1 + (k-1)/2 M^2)^(-1/(k-1)) [(1 + (k-1)/2 M^2)^(k/(k-1)) - 1] for constant CAS.
    """
    k, r = 1.4, 287.05287
    beta = -0.0065 if h < 11000.0 else 0.0
    t = atm.temperature(h, isa_dev=dev)
    total = 1.0 + k * r * beta / (2.0 * G0) * mach**2 * (t - dev) / t
    if schedule == "cas":
        x = 1.0 + 0.5 * (k - 1.0) * mach**2
        total += x ** (-1.0 / (k - 1.0)) * (x ** (k / (k - 1.0)) - 1.0)
    return 1.0 / total


@pytest.mark.parametrize("dev", [-20.0, 0.0, 15.0])
@pytest.mark.parametrize(("h", "mach"), SCHEDULE_POINTS[:5])
def test_energy_share_factor_matches_bada(h: float, mach: float, dev: float) -> None:
    cas = atm.mach_to_cas(mach, h)
    by_cas = atm.energy_share_factor(h, cas=cas, isa_dev=dev)
    by_mach = atm.energy_share_factor(h, mach=mach, isa_dev=dev)
    assert by_cas == pytest.approx(_bada_esf(mach, h, dev, "cas"), rel=1e-12)
    assert by_mach == pytest.approx(_bada_esf(mach, h, dev, "mach"), rel=1e-12)
    # With the pressure-altitude basis: 1/(1 + V/g0 dV/dh_p) from the dV/dh functions.
    v = atm.mach_to_tas(mach, h, isa_dev=dev)
    dv = atm.dtas_dh_constant_cas(cas, h, isa_dev=dev)
    assert atm.energy_share_factor(h, cas=cas, isa_dev=dev, basis="pressure") == pytest.approx(
        1.0 / (1.0 + v / G0 * dv), rel=1e-14
    )


def test_pressure_altitude_rate_ratio_from_hydrostatics() -> None:
    # A geopotential height change dH in air at T changes p by -rho g0 dH;
    # the pressure altitude of the new pressure moves by (T_std/T) dH.
    h, dev, dh = np.array([2000.0, 9000.0, 15000.0, 25000.0]), 25.0, 0.5
    rho, p = atm.density(h, isa_dev=dev), atm.pressure(h)
    dp = rho * G0 * dh
    numeric = (atm.pressure_altitude(p - dp) - atm.pressure_altitude(p + dp)) / (2.0 * dh)
    np.testing.assert_allclose(atm.pressure_altitude_rate_ratio(h, isa_dev=dev), numeric, rtol=1e-7)


# ---------------------------------------------------------------- input and output types

PUBLIC = {
    "temperature": (atm.temperature, (8000.0,), {"isa_dev": 5.0}),
    "pressure": (atm.pressure, (8000.0,), {"isa_dev": 5.0}),
    "density": (atm.density, (8000.0,), {"isa_dev": 5.0}),
    "speed_of_sound": (atm.speed_of_sound, (8000.0,), {"isa_dev": 5.0}),
    "pressure_altitude": (atm.pressure_altitude, (40000.0,), {}),
    "pressure_altitude_rate_ratio": (atm.pressure_altitude_rate_ratio, (8000.0,), {"isa_dev": 5.0}),
    "cas_to_mach": (atm.cas_to_mach, (140.0, 8000.0), {"isa_dev": 5.0}),
    "mach_to_cas": (atm.mach_to_cas, (0.6, 8000.0), {"isa_dev": 5.0}),
    "cas_to_tas": (atm.cas_to_tas, (140.0, 8000.0), {"isa_dev": 5.0}),
    "tas_to_cas": (atm.tas_to_cas, (200.0, 8000.0), {"isa_dev": 5.0}),
    "mach_to_tas": (atm.mach_to_tas, (0.6, 8000.0), {"isa_dev": 5.0}),
    "tas_to_mach": (atm.tas_to_mach, (200.0, 8000.0), {"isa_dev": 5.0}),
    "crossover_altitude": (atm.crossover_altitude, (150.0, 0.78), {}),
    "dtas_dh_constant_cas": (atm.dtas_dh_constant_cas, (140.0, 8000.0), {"isa_dev": 5.0}),
    "dtas_dh_constant_mach": (atm.dtas_dh_constant_mach, (0.6, 8000.0), {"isa_dev": 5.0}),
    "energy_share_factor": (atm.energy_share_factor, (8000.0,), {"cas": 140.0, "isa_dev": 5.0}),
}


@pytest.mark.parametrize("name", sorted(PUBLIC))
def test_scalar_array_series(name: str) -> None:
    func, args, kwargs = PUBLIC[name]
    scalar = func(*args, **kwargs)
    assert type(scalar) is np.float64 and math.isfinite(scalar)
    # Every argument as an array: elementwise equal to the scalar result.
    scale = np.array([0.98, 1.0, 1.01])
    arrays = func(*(a * scale for a in args), **{k: v * scale for k, v in kwargs.items()})
    assert type(arrays) is np.ndarray and arrays.shape == (3,)
    assert arrays[1] == scalar
    # The first argument as a Series with its own index, the others scalar.
    index = pd.Index(["x", "y", "z"], name="case")
    series = func(pd.Series(args[0] * scale, index=index), *args[1:], **kwargs)
    assert isinstance(series, pd.Series) and series.index.equals(index)
    assert series["y"] == scalar
    # Broadcasting: (3, 1) against (2,) gives (3, 2).
    first = (args[0] * scale)[:, None]
    rest = [np.array([a, a]) for a in args[1:]]
    kw = {k: np.array([v, v]) for k, v in kwargs.items()}
    if not rest and not kw:
        return
    assert func(first, *rest, **kw).shape == (3, 2)


def test_series_indexes_must_agree() -> None:
    a = pd.Series([1000.0, 2000.0], index=[0, 1])
    b = pd.Series([0.0, 5.0], index=[1, 2])
    with pytest.raises(PerfboxError, match="index"):
        atm.density(a, isa_dev=b)


def test_isa_table() -> None:
    h = np.arange(0.0, 45001.0, 5000.0) * FT
    table = atm.isa_table(h, isa_dev=10.0)
    assert list(table.columns) == [
        "altitude_ft", "altitude_m", "temperature_K", "pressure_Pa", "density_kgpm3",
        "speed_of_sound_mps",
    ]  # fmt: skip
    np.testing.assert_allclose(table["altitude_ft"], np.arange(0.0, 45001.0, 5000.0), rtol=1e-12)
    np.testing.assert_allclose(table["density_kgpm3"], atm.density(h, isa_dev=10.0), rtol=1e-15)
    np.testing.assert_allclose(table["speed_of_sound_mps"], atm.speed_of_sound(h, isa_dev=10.0))
    assert table["temperature_K"].iloc[0] == pytest.approx(298.15)


# ---------------------------------------------------------------- errors

ERRORS = [
    (lambda: atm.density(33000.0), "pressure altitude h is 33000 m"),
    (lambda: atm.temperature(-1500.0), "[-1000, 32000] m"),
    (lambda: atm.pressure(np.array([0.0, np.nan])), "pressure altitude h is nan"),
    (lambda: atm.temperature(0.0, isa_dev=-300.0), "temperature T"),
    (lambda: atm.density(0.0, isa_dev=np.inf), "temperature deviation isa_dev is inf"),
    (lambda: atm.cas_to_mach(-10.0, 0.0), "calibrated airspeed cas is -10 m/s"),
    (lambda: atm.cas_to_mach(np.array([100.0, 300.0]), 12000.0), "Mach number for cas = 300"),
    (lambda: atm.mach_to_cas(1.0, 5000.0), "Mach number mach is 1"),
    (lambda: atm.mach_to_tas(-0.1, 5000.0), "[0, 1)"),
    (lambda: atm.tas_to_cas(-1.0, 5000.0), "true airspeed tas is -1 m/s"),
    (lambda: atm.tas_to_mach(400.0, 11000.0), "Mach number for tas = 400"),
    (lambda: atm.crossover_altitude(250.0 * KT, 0.3), "crossover altitude for cas = 128.611"),
    (lambda: atm.crossover_altitude(0.0, 0.7), "calibrated airspeed cas is 0"),
    (lambda: atm.pressure_altitude(200000.0), "static pressure p is 200000 Pa"),
    (lambda: atm.dtas_dh_constant_mach(1.2, 5000.0), "Mach number mach is 1.2"),
]


@pytest.mark.parametrize(("call", "message"), ERRORS)
def test_envelope_errors(call, message: str) -> None:
    with pytest.raises(EnvelopeError) as info:
        call()
    assert message in str(info.value)
    assert isinstance(info.value, ValueError)


def test_error_names_first_offending_value() -> None:
    h = np.array([1000.0, 40000.0, 50000.0])
    with pytest.raises(EnvelopeError, match=r"is 40000 m .*2 of 3 values .*flat index 1"):
        atm.density(h)


def test_energy_share_factor_arguments() -> None:
    with pytest.raises(PerfboxError, match="exactly one"):
        atm.energy_share_factor(5000.0, cas=150.0, mach=0.5)
    with pytest.raises(PerfboxError, match="exactly one"):
        atm.energy_share_factor(5000.0)
    with pytest.raises(PerfboxError, match="basis"):
        atm.energy_share_factor(5000.0, mach=0.5, basis="geometric-ish")
    # Constant Mach in the isothermal layer: all the excess power goes into climbing.
    assert atm.energy_share_factor(15000.0, mach=0.8) == 1.0


# ---------------------------------------------------------------- command line


def _run_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    parser = argparse.ArgumentParser(prog="perfbox")
    command.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    status = args.func(args)
    return status, capsys.readouterr().out


def test_cli_table_and_crossover(capsys: pytest.CaptureFixture[str]) -> None:
    status, out = _run_cli(["atmosphere", "--cas", "290", "--mach", "0.77"], capsys)
    assert status == 0
    assert "30,229 ft" in out  # docs/physics.md §1.2 reference crossover
    lines = out.splitlines()
    assert lines[2].split()[:2] == ["altitude_ft", "altitude_m"]
    assert len(lines) == 3 + 10 + 1  # title, note, header, 0..45,000 ft by 5,000, crossover row
    assert any(line.rstrip().endswith("crossover") for line in lines)


def test_cli_csv_matches_library(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["atmosphere", "--isa-dev", "15", "--cas", "250", "--top-ft", "10000",
            "--step-ft", "2500", "--format", "csv"]  # fmt: skip
    status, out = _run_cli(argv, capsys)
    assert status == 0
    table = pd.read_csv(io.StringIO(out))
    np.testing.assert_allclose(table["altitude_ft"], [0, 2500, 5000, 7500, 10000])
    h = table["altitude_ft"].to_numpy() * FT
    expected = atm.cas_to_tas(250.0 * KT, h, isa_dev=15.0) / KT
    np.testing.assert_allclose(table["tas_kt"], expected, rtol=1e-7)  # printed to 8 digits
    np.testing.assert_allclose(table["temperature_K"], atm.temperature(h, isa_dev=15.0), rtol=1e-7)


def test_cli_rejects_bad_levels(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(PerfboxError, match="step-ft"):
        _run_cli(["atmosphere", "--step-ft", "0"], capsys)
    with pytest.raises(EnvelopeError, match="pressure altitude"):
        _run_cli(["atmosphere", "--top-ft", "120000"], capsys)
