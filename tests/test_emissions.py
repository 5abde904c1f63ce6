"""Emissions: the fuel-proportional species, BFFM2 for NOx/CO/HC, and the flight columns.

No published worked example of BFFM2 with a full set of intermediate numbers
was at hand, so the method is checked against its defining properties (at the
sea-level reference it returns the databank indices at the installation-
corrected fuel flows) and against an independent scalar hand calculation
written out below with :mod:`math` (ISA from its closed form, the saturation
pressure from the Magnus formula instead of the Goff–Gratch form of the code).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox.aircraft.emissions import (
    EI_CO2_KG_PER_KG,
    EmissionsData,
    bffm2,
    emission_indices,
    flown_indices,
    load_emissions,
    reference_indices,
    saturation_vapour_pressure_Pa,
    specific_humidity,
)
from perfbox.errors import EnvelopeError, TableError
from perfbox.flight.emissions import HISTORY_COLUMNS, SUMMARY_COLUMNS
from perfbox.flight.profile import FlightProfile
from perfbox.studies.report import compare, metrics_for

# ICAO Aircraft Engine Emissions Databank, UID 6GE096 (GE CF34-8C1), 7/30/85/100 %
FF = (0.0703, 0.1702, 0.479, 0.608)
NOX = (4.03, 9.85, 12.0, 13.82)
CO = (19.73, 4.67, 0.57, 0.59)
HC = (0.13, 0.07, 0.03, 0.02)
R = (1.010, 1.013, 1.020, 1.100)  # DuBois & Paynter (2006) installation factors


@pytest.fixture(scope="module")
def ac():
    return perfbox.load_aircraft("crj700")


@pytest.fixture(scope="module")
def data(ac):
    return ac.emissions


def test_the_shipped_section_holds_the_databank_points(data) -> None:
    assert "6GE096" in data.source
    assert data.fuel_flow_kgps == FF and data.ei_nox_g_per_kg == NOX
    assert data.ei_co_g_per_kg == CO and data.ei_hc_g_per_kg == HC
    assert data.installation_factors == R
    # SO2 = 2 x sulphur by mass (64.066 / 32.065): 600 ppm -> 1.199 g/kg
    assert data.ei_so2_kg_per_kg == pytest.approx(2 * 600e-6, rel=2e-3)


def test_reference_curves_pass_through_the_corrected_databank_points(data) -> None:
    wff = np.array(FF) * np.array(R)
    rei = reference_indices(data, wff)
    np.testing.assert_allclose(rei["nox"], NOX, rtol=1e-12)
    # CO and HC: the 7-30 % line and the level of the 85/100 % mean, the larger
    np.testing.assert_allclose(rei["co"][:2], CO[:2], rtol=1e-12)
    np.testing.assert_allclose(rei["hc"][:2], HC[:2], rtol=1e-12)
    assert rei["co"][3] == pytest.approx(0.5 * (CO[2] + CO[3]), rel=1e-12)
    # the HC line (0.13 -> 0.07) is so shallow that it still lies above the level at 100 %
    assert np.all(rei["hc"] >= 0.5 * (HC[2] + HC[3]) * (1 - 1e-12))
    # log-log linear between points: the geometric mean of the fuel flows gives the
    # geometric mean of the indices
    mid = math.sqrt(wff[1] * wff[2])
    assert reference_indices(data, mid)["nox"] == pytest.approx(math.sqrt(NOX[1] * NOX[2]),
                                                               rel=1e-12)


def test_at_the_sea_level_reference_bffm2_returns_the_databank_indices(data) -> None:
    # at theta = delta = 1, M = 0 and omega = 0.0063 every correction is 1
    p, t = 101325.0, 288.15
    es = float(saturation_vapour_pressure_Pa(t))
    pv = 0.0063 * p / (0.62198 + 0.0063)
    phi = pv / es
    assert float(specific_humidity(p, t, phi)) == pytest.approx(0.0063, rel=1e-12)
    ei = bffm2(data, fuel_flow_kgps=np.array(FF) * np.array(R), altitude_ft=0.0, mach=0.0,
               relative_humidity=phi)
    np.testing.assert_allclose(ei["nox"], NOX, rtol=1e-9)
    np.testing.assert_allclose(ei["co"][:2], CO[:2], rtol=1e-9)


def test_goff_gratch_saturation_pressure_against_tables() -> None:
    # 101.325 kPa at 100 C by construction; 2.3389 kPa at 20 C and 0.6112 kPa at 0 C
    # (Smithsonian Meteorological Tables, over water), 0.3 %
    assert float(saturation_vapour_pressure_Pa(373.15)) == pytest.approx(101325.0, rel=2e-4)
    assert float(saturation_vapour_pressure_Pa(293.15)) == pytest.approx(2338.9, rel=3e-3)
    assert float(saturation_vapour_pressure_Pa(273.15)) == pytest.approx(611.2, rel=3e-3)


def _hand(ff: float, h_ft: float, mach: float, isa: float, phi: float) -> dict[str, float]:
    """BFFM2 written out by hand, scalars only."""
    h = h_ft * 0.3048
    t_std = 288.15 - 0.0065 * h if h <= 11000 else 216.65
    p = (101325.0 * (1 - 0.0065 * h / 288.15) ** 5.255876 if h <= 11000 else
         22632.04 * math.exp(-9.80665 * (h - 11000) / (287.05287 * 216.65)))
    t = t_std + isa
    theta, delta = t / 288.15, p / 101325.0
    wff = ff / delta * theta ** 3.8 * math.exp(0.2 * mach ** 2)
    x = [math.log10(f * r) for f, r in zip(FF, R, strict=True)]
    lw = math.log10(wff)
    k = 0 if lw < x[1] else 1 if lw < x[2] else 2
    ynox = [math.log10(v) for v in NOX]
    rei_nox = 10 ** (ynox[k] + (ynox[k + 1] - ynox[k]) / (x[k + 1] - x[k]) * (lw - x[k]))

    def bilinear(ei: tuple[float, ...]) -> float:
        y0, y1 = math.log10(ei[0]), math.log10(ei[1])
        line = y0 + (y1 - y0) / (x[1] - x[0]) * (lw - x[0])
        return 10 ** max(line, math.log10(0.5 * (ei[2] + ei[3])))

    t_c = t - 273.15
    es = 610.94 * math.exp(17.625 * t_c / (t_c + 243.04))  # Magnus (Alduchov & Eskridge)
    omega = 0.62198 * phi * es / (p - phi * es)
    corr = theta ** 3.3 / delta ** 1.02
    return {"nox": rei_nox * math.sqrt(1 / corr) * math.exp(-19.0 * (omega - 0.0063)),
            "co": bilinear(CO) * corr, "hc": bilinear(HC) * corr}


@pytest.mark.parametrize(("ff", "h_ft", "mach", "isa"), [
    (0.30, 35000.0, 0.78, 0.0), (0.25, 39000.0, 0.74, 10.0), (0.55, 5000.0, 0.40, -5.0),
    (0.12, 20000.0, 0.60, 15.0), (0.08, 1500.0, 0.25, 0.0)])
def test_bffm2_against_a_hand_calculation(data, ff, h_ft, mach, isa) -> None:
    # 5e-4: the Magnus and Goff-Gratch saturation pressures agree to 0.2 % over
    # -40..+40 C, which moves exp(H) = exp(-19 (omega - 0.0063)) by at most
    # 19 x 0.002 x omega < 3.5e-4 (omega < 0.009 here); CO and HC do not depend on it
    # (1e-5: the hand ISA's rounded exponent 5.255876 moves p by ~1e-6)
    ei = bffm2(data, fuel_flow_kgps=ff, altitude_ft=h_ft, mach=mach, isa_dev_K=isa,
               relative_humidity=0.6)
    hand = _hand(ff, h_ft, mach, isa, 0.6)
    for s in ("nox", "co", "hc"):
        assert float(ei[s]) == pytest.approx(hand[s], rel=5e-4 if s == "nox" else 1e-5), s


def test_bffm2_broadcasts_and_refuses_bad_input(data) -> None:
    ei = bffm2(data, fuel_flow_kgps=np.full((3, 1), 0.3), altitude_ft=[30000.0, 35000.0],
               mach=0.78)
    assert ei["nox"].shape == (3, 2)
    with pytest.raises(EnvelopeError, match="fuel_flow_kgps"):
        bffm2(data, fuel_flow_kgps=-0.1, altitude_ft=0.0, mach=0.0)
    with pytest.raises(EnvelopeError, match="relative_humidity"):
        bffm2(data, fuel_flow_kgps=0.1, altitude_ft=0.0, mach=0.0, relative_humidity=1.5)
    with pytest.raises(TableError, match="fuel_flow_kgps"):
        EmissionsData(source="x", fuel_flow_kgps=(0.3, 0.2, 0.4, 0.5), ei_nox_g_per_kg=NOX,
                      ei_co_g_per_kg=CO, ei_hc_g_per_kg=HC)


@pytest.mark.parametrize("with_data", [True, False])
def test_the_flown_nodes_indices_are_those_of_the_checked_function(data, with_data) -> None:
    # the flight's path (no argument checks) against the public function, bit for bit,
    # over the envelope, with the nodes a flight cannot burn at (NaN, zero fuel flow)
    rng = np.random.default_rng(7)
    n = 400
    wf = rng.uniform(0.05, 0.7, n)
    wf[::37], wf[5::41] = np.nan, 0.0
    h_ft, mach = rng.uniform(-1000.0, 41000.0, n), rng.uniform(0.2, 0.85, n)
    isa = rng.uniform(-20.0, 20.0, n)
    source = data if with_data else None
    checked = emission_indices(source, fuel_flow_kgps=wf, altitude_ft=h_ft, mach=mach,
                               isa_dev_K=isa, relative_humidity=0.6)
    flown = flown_indices(source, wf, h_ft, mach, isa, 0.6)
    assert set(flown) == set(checked)
    for species, values in checked.items():
        np.testing.assert_array_equal(flown[species], values, err_msg=species)
    assert np.isnan(flown["nox"][::37]).all() and np.isfinite(flown["co2"]).all()


def test_a_bad_emissions_section_is_refused(tmp_path) -> None:
    (tmp_path / "engine.toml").write_text('[emissions]\nsource = "x"\nfuel_flow = [1.0]\n')
    with pytest.raises(TableError, match="unknown key"):
        load_emissions(tmp_path)
    (tmp_path / "engine.toml").write_text("[engine]\nname = 'x'\n")
    assert load_emissions(tmp_path) is None


@pytest.fixture(scope="module")
def flight(ac):
    return perfbox.fly(ac, FlightProfile(cruise_distance_km=600.0), mass_kg=31000.0)


def test_flight_totals_co2_is_316_times_fuel(flight) -> None:
    s, h = flight.summary, flight.history
    assert set(SUMMARY_COLUMNS) <= set(s.index) and set(HISTORY_COLUMNS) <= set(h.columns)
    assert s["co2_kg"] == pytest.approx(EI_CO2_KG_PER_KG * s["fuel_kg"], rel=1e-12)
    assert EI_CO2_KG_PER_KG == 3.16  # ICAO Carbon Emissions Calculator / CORSIA
    np.testing.assert_allclose(h["co2_kg"], 3.16 * h["fuel_kg"], rtol=1e-12)
    np.testing.assert_allclose(h["h2o_kg"], 1.23 * h["fuel_kg"], rtol=1e-12)


def test_flight_nox_is_the_integral_of_ei_over_the_fuel(flight, ac, data) -> None:
    s, h = flight.summary, flight.history
    assert h["nox_kg"].iloc[-1] == pytest.approx(s["nox_kg"], rel=1e-12)
    assert np.all(np.diff(h["nox_kg"]) >= 0)
    # the history's EI column is BFFM2 at each node's state (fuel flow per engine)
    ei = bffm2(data, fuel_flow_kgps=h["fuel_flow_kgps"].to_numpy() / 2,
               altitude_ft=h["altitude_ft"].to_numpy(), mach=h["mach"].to_numpy())
    # (1e-5: in an acceleration at a vertical speed a node's trim may lie up to 5 cm below
    # or above its recorded altitude, the Picard iteration's predicted stop, which moves
    # BFFM2's EI by about 1e-4 per metre; elsewhere they agree to the ft rounding, 1e-8)
    np.testing.assert_allclose(h["ei_nox_g_per_kg"], ei["nox"], rtol=1e-5)
    steady = h["segment"].to_numpy() != "accel"
    np.testing.assert_allclose(h["ei_nox_g_per_kg"][steady], ei["nox"][steady], rtol=1e-8)
    # an independent quadrature in time of EI x W_f over the history rows (0.5 %:
    # the rows skip each segment's end node, where the rates jump)
    rate = 1e-3 * h["ei_nox_g_per_kg"] * h["fuel_flow_kgps"]
    total = np.trapezoid(rate, h["t_s"])
    assert total == pytest.approx(s["nox_kg"], rel=5e-3)
    # the mean cruise-climb EI NOx of a CF34-class engine: 8-16 g/kg
    assert 8.0 < s["nox_kg"] / s["fuel_kg"] * 1e3 < 16.0


def test_fly_batch_totals_match_fly_and_studies_difference_them(ac, flight) -> None:
    frame = pd.DataFrame({"mass_kg": [31000.0, 31000.0], "cruise_distance_km": [600.0] * 2,
                          "strategy": ["fixed", "min_fuel"]})
    out = perfbox.fly_batch(ac, frame)
    for c in SUMMARY_COLUMNS:
        assert out.loc[0, c] == pytest.approx(flight.summary[c], rel=1e-12)
    flown = out.assign(scenario_id=[0, 0], strategy=frame["strategy"])
    res = compare(flown, metrics=metrics_for("climb_cruise", ["fixed", "min_fuel"]),
                  reference="fixed")
    assert res.loc[1, "delta_co2_kg"] == pytest.approx(
        3.16 * (out.loc[1, "fuel_kg"] - out.loc[0, "fuel_kg"]), rel=1e-9)
    assert res.loc[0, "delta_nox_kg"] == 0.0


def test_a_study_stores_and_differences_the_emission_totals(tmp_path) -> None:
    from pathlib import Path

    study = Path(__file__).resolve().parent.parent / "studies" / "climb_cruise_900km.toml"
    res = perfbox.run_study(study, max_scenarios=1, out=tmp_path / "s").results
    fixed = res[res["strategy"] == "fixed"].iloc[0]
    best = res[res["strategy"] == "min_fuel"].iloc[0]
    assert best["delta_co2_kg"] == pytest.approx(best["co2_kg"] - fixed["co2_kg"], rel=1e-12)
    assert best["delta_co2_pct"] == pytest.approx(best["delta_fuel_pct"], rel=1e-9)
    assert np.isfinite(best["delta_nox_kg"])
    # a resumed run reads the stored chunk back with its emission columns
    again = perfbox.run_study(study, max_scenarios=1, out=tmp_path / "s").results
    np.testing.assert_allclose(again["nox_kg"], res["nox_kg"], rtol=1e-12)
