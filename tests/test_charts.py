"""Performance charts: SAR, MRC/LRC, optimum altitude, ceilings, climb table, payload–range.

References are outside the chart code: independent trims (``perfbox.trim_level``,
``trim_climb``) and flights (``perfbox.fly``) at the chart's points, fine grids
searched by brute force, and the airframe file's limits.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox.charts import climb, cruise, payload_range
from perfbox.errors import EnvelopeError
from perfbox.flight.profile import FlightProfile


@pytest.fixture(scope="module")
def ac():
    return perfbox.load_aircraft("crj700")


@pytest.fixture(scope="module")
def speeds(ac):
    return cruise.cruise_speeds(ac, altitude_ft=[31000.0, 35000.0, 37000.0],
                                mass_kg=[25000.0, 28000.0, 31000.0])


# ------------------------------------------------------------------ SAR
@pytest.mark.parametrize("strategy", ["fixed", "min_fuel"])
def test_sar_is_tas_over_fuel_flow_of_the_level_trim(ac, strategy) -> None:
    sar = cruise.sar_chart(ac, mach=np.linspace(0.70, 0.82, 7), altitude_ft=[33000.0, 37000.0],
                           mass_kg=[26000.0, 30000.0], strategies=strategy)
    ok = sar.dropna(subset=["sar_nm_per_kg"])
    assert len(ok) > 20
    r = perfbox.trim_level(ac, altitude_ft=ok["altitude_ft"].to_numpy(),
                           mach=ok["mach"].to_numpy(), mass_kg=ok["mass_kg"].to_numpy(),
                           twist_deg=ok["twist_deg"].to_numpy())
    expected = r.tas_kt / (r.fuel_flow_kgps * 3600.0)  # NM/h over kg/h
    np.testing.assert_allclose(ok["sar_nm_per_kg"], expected, rtol=1e-9)
    # not flyable: NaN and the limit named
    assert set(sar.loc[sar["sar_nm_per_kg"].isna(), "limit"]) <= {"MCR", "envelope", "trim"}


def test_the_min_fuel_twist_never_lowers_the_sar(ac) -> None:
    both = cruise.sar_chart(ac, mach=np.linspace(0.70, 0.80, 6), altitude_ft=[31000.0, 37000.0],
                            mass_kg=[26000.0, 32000.0])
    f = both[both.strategy == "fixed"]["sar_nm_per_kg"].to_numpy()
    m = both[both.strategy == "min_fuel"]["sar_nm_per_kg"].to_numpy()
    ok = np.isfinite(f) & np.isfinite(m)
    # the twist optimiser picks the best of candidates that include the reference twist's
    # neighbourhood: never more than 1e-6 below it
    assert np.all(m[ok] >= f[ok] * (1 - 1e-6))
    assert np.mean(m[ok] / f[ok]) > 1.0


# ------------------------------------------------------------ MRC / LRC
def test_mrc_is_the_sar_maximum_on_a_fine_mach_grid(ac, speeds) -> None:
    s = speeds[speeds.strategy == "fixed"].dropna(subset=["mrc_mach"])
    assert len(s) >= 6
    fine = np.arange(0.60, 0.85, 0.0005)
    sar = cruise.sar_chart(ac, mach=fine, altitude_ft=s["altitude_ft"].unique(),
                           mass_kg=s["mass_kg"].unique(), strategies="fixed")
    for _, row in s.iterrows():
        part = sar[(sar.altitude_ft == row.altitude_ft) & (sar.mass_kg == row.mass_kg)]
        best = part.loc[part["sar_nm_per_kg"].idxmax()]
        assert abs(best["mach"] - row.mrc_mach) <= 0.002
        # and no fine-grid point beats it (the search is finer than the grid)
        assert row.mrc_sar_nm_per_kg >= best["sar_nm_per_kg"] * (1 - 1e-9)


def test_lrc_sar_is_99_percent_of_mrc_and_faster(ac, speeds) -> None:
    s = speeds.dropna(subset=["lrc_mach"])
    assert len(s) >= 12
    np.testing.assert_allclose(s["lrc_sar_nm_per_kg"], 0.99 * s["mrc_sar_nm_per_kg"], rtol=1e-5)
    assert np.all(s["lrc_mach"] > s["mrc_mach"])
    # an independent trim at the LRC Mach gives the same SAR
    for strategy, part in s.groupby("strategy"):
        if strategy != "fixed":
            continue
        r = perfbox.trim_level(ac, altitude_ft=part["altitude_ft"].to_numpy(),
                               mach=part["lrc_mach"].to_numpy(),
                               mass_kg=part["mass_kg"].to_numpy())
        np.testing.assert_allclose(r.tas_kt / (3600 * r.fuel_flow_kgps),
                                   part["lrc_sar_nm_per_kg"], rtol=1e-9)


def test_lrc_of_the_example_is_near_the_published_cruise_mach(speeds) -> None:
    # docs/validation.md: the CRJ700's published typical cruise Mach 0.77-0.78; at its usual
    # levels (FL350-FL370) and mid masses (28-31 t) the model's LRC lies within 0.02 of it
    s = speeds[(speeds.strategy == "fixed") & speeds.altitude_ft.isin([35000.0, 37000.0])
               & speeds.mass_kg.isin([28000.0, 31000.0])]
    assert s["lrc_mach"].between(0.75, 0.80).all(), s


# ------------------------------------------------------------ altitudes
def test_optimum_altitude_has_the_largest_sar(ac) -> None:
    opt = cruise.optimum_altitude(ac, mass_kg=[28000.0, 30000.0, 32000.0], strategies="fixed")
    h = opt["optimum_alt_ft"].to_numpy()
    w = opt["mass_kg"].to_numpy()
    around = perfbox.trim_level(ac, altitude_ft=h[:, None] + np.array([-500.0, 0.0, 500.0]),
                                mach=0.77, mass_kg=w[:, None])
    sar = around.tas_kt / around.fuel_flow_kgps
    assert np.all(sar[:, 1] >= sar[:, 0]) and np.all(sar[:, 1] >= sar[:, 2])
    # heavier flies lower; the published CRJ700 cruise band FL350-FL410 holds at 28-32 t
    assert np.all(np.diff(h) < 0)
    assert np.all((h >= 35000.0) & (h <= 41000.0))


def test_step_climb_masses_equalise_the_sar_of_the_two_levels(ac) -> None:
    steps = cruise.step_climbs(ac).dropna(subset=["mass_kg"])
    assert len(steps) >= 2
    r = perfbox.trim_level(ac, altitude_ft=np.stack([steps.from_alt_ft, steps.to_alt_ft], 1),
                           mach=0.77, mass_kg=steps["mass_kg"].to_numpy()[:, None])
    sar = r.tas_kt / r.fuel_flow_kgps
    # linear interpolation on a 100 kg grid of a smooth difference: 2e-4
    np.testing.assert_allclose(sar[:, 1], sar[:, 0], rtol=2e-4)
    # lighter aircraft step higher
    assert np.all(np.diff(steps["mass_kg"].to_numpy()) < 0)


def test_ceilings_are_where_the_limits_bind(ac) -> None:
    c = cruise.ceilings(ac, mass_kg=[31000.0, 34000.0], strategies="fixed")
    h = c["thrust_ceiling_ft"].to_numpy()
    w = c["mass_kg"].to_numpy()
    below = perfbox.trim_level(ac, altitude_ft=h, mach=0.77, mass_kg=w)
    above = perfbox.trim_level(ac, altitude_ft=h + 100.0, mach=0.77, mass_kg=w)
    assert not np.any(below.n1_limit) and np.all(above.n1_limit)
    hc = c["climb_ceiling_ft"].to_numpy()
    rc = perfbox.trim_climb(ac, altitude_ft=np.stack([hc, hc + 100.0], 1), mach=0.77,
                            mass_kg=w[:, None])
    assert np.all(rc.roc_fpm[:, 0] >= 300.0) and np.all(rc.roc_fpm[:, 1] < 300.0)
    assert np.all(c["ceiling_ft"] <= 41000.0)


# ------------------------------------------------------------------ climb
def test_climb_table_time_to_fl350_equals_the_flown_climb(ac) -> None:
    table = climb.climb_table(ac, levels_ft=[20000.0, 35000.0, 37000.0],
                              mass_kg=[26000.0, 30000.0], isa_dev_K=[-10.0, 10.0])
    row = table[table.level_ft == 35000.0]
    for _, r in row.iterrows():
        flown = perfbox.fly(ac, FlightProfile(start_alt_ft=1500.0, cruise_alt_ft=35000.0),
                            mass_kg=r.mass_kg, isa_dev_K=r.isa_dev_K)
        s = flown.summary
        # the same nodes up to FL350, each climb's masses converged to the Picard
        # tolerance (1 g per node; the two may stop after different passes): 1e-6
        assert r.time_min * 60.0 == pytest.approx(s["climb_time_s"], rel=1e-6)
        assert r.distance_km == pytest.approx(s["climb_distance_km"], rel=1e-6)
        assert r.fuel_kg == pytest.approx(s["climb_fuel_kg"], rel=1e-6)
    # hotter and heavier climbs take longer
    t = table.set_index(["isa_dev_K", "mass_kg", "level_ft"])["time_min"]
    assert t[(10.0, 30000.0, 35000.0)] > t[(-10.0, 30000.0, 35000.0)]
    assert t[(10.0, 30000.0, 35000.0)] > t[(10.0, 26000.0, 35000.0)]


def test_climb_map_rates_integrate_to_the_climb_table(ac) -> None:
    # time from FL310 to FL330 at ISA: the integral of dh / RoC of the map (M 0.77 above
    # the crossover) at the flight's mass there, by the trapezoidal rule on 500 ft steps
    table = climb.climb_table(ac, levels_ft=[31000.0, 33000.0], mass_kg=[28000.0],
                              isa_dev_K=[0.0])
    t_tab = float(np.diff(table["time_min"].to_numpy())[0])
    mass = 28000.0 - float(table["fuel_kg"].mean())  # ~50 kg burned over the step
    h = np.arange(31000.0, 33001.0, 500.0)
    m = climb.climb_map(ac, altitude_ft=h, mass_kg=[mass], isa_dev_K=0.0)
    t_map = np.trapezoid(1.0 / m["roc_fpm"].to_numpy(), h)
    # 0.5 %: the mass varies by +-25 kg over the step (0.1 % of RoC), RoC by ~15 % (the
    # trapezoidal rule on 1/RoC at 500 ft against the flight's 1,000 ft nodes)
    assert t_map == pytest.approx(t_tab, rel=5e-3)
    assert m["gradient_pct"].gt(0).all()


# ---------------------------------------------------------- payload-range
@pytest.fixture(scope="module")
def corners(ac):
    return payload_range.payload_range(ac, strategies="fixed", points=0)[0]


def test_payload_range_corners_respect_every_limit_exactly(ac, corners) -> None:
    af = ac.airframe
    c = corners.set_index("corner")
    assert list(c.index) == ["A", "B", "C", "D"]
    assert c.loc["A", "payload_kg"] == af.mzfw_kg - af.oew_kg and c.loc["A", "range_km"] == 0
    assert c.loc["B", "zfw_kg"] == af.mzfw_kg and c.loc["B", "tow_kg"] == af.mass_max_kg
    assert c.loc["C", "tow_kg"] == af.mass_max_kg
    assert c.loc["C", "fuel_kg"] == af.fuel_capacity_kg
    assert c.loc["D", "fuel_kg"] == af.fuel_capacity_kg and c.loc["D", "payload_kg"] == 0.0
    for flag in ("mtow_ok", "mzfw_ok", "capacity_ok", "mlw_ok"):
        assert c[flag].all(), flag
    flown = c.loc[["B", "C", "D"]]
    assert (flown["landing_mass_kg"] <= af.mlw_kg).all()
    # the fuel plan uses the fuel on board (the solver's tolerance, 0.5 kg)
    plan = flown["trip_fuel_kg"] + flown["reserve_fuel_kg"]
    np.testing.assert_allclose(plan, flown["fuel_kg"], atol=0.5)
    assert c.loc["B", "range_km"] < c.loc["C", "range_km"] < c.loc["D", "range_km"]


def test_the_trip_fuel_is_that_of_the_flown_flight(ac, corners) -> None:
    b = corners.set_index("corner").loc["B"]
    flown = perfbox.fly(ac, replace(payload_range.PROFILE, total_distance_km=b.range_km),
                        mass_kg=b.tow_kg)
    assert flown.summary["fuel_kg"] == pytest.approx(b.trip_fuel_kg, rel=1e-9)
    # EASA contingency: 5 % of the trip fuel
    assert b.contingency_kg == pytest.approx(0.05 * b.trip_fuel_kg, rel=1e-12)


def test_a_longer_reserve_rule_shortens_every_range(ac, corners) -> None:
    rule = payload_range.ReserveRule(contingency_pct=10.0, alternate_distance_nm=300.0,
                                     final_reserve_min=45.0)
    longer = payload_range.payload_range(ac, rule=rule, strategies="fixed", points=0)[0]
    a = corners.set_index("corner").loc[["B", "C", "D"], "range_km"]
    b = longer.set_index("corner").loc[["B", "C", "D"], "range_km"]
    assert np.all(b < a)
    assert np.all(longer.set_index("corner").loc[["B", "C", "D"], "reserve_fuel_kg"]
                  > corners.set_index("corner").loc[["B", "C", "D"], "reserve_fuel_kg"])


def test_range_at_a_typical_payload_against_the_public_figure(ac) -> None:
    # 70 passengers at 100 kg with baggage; docs/validation.md: beyond the 1,133 NM
    # (1,304 statute miles) of the type's longest scheduled route, Atlanta-Aspen, and at
    # most 10 % beyond the longer of the design ranges of the 1995 wind-tunnel programme,
    # 1,270 NM (72 seats) and 1,530 NM (74 seats) (Wikipedia, "Bombardier CRJ700 series")
    r = payload_range.ranges(ac, tow_kg=[ac.airframe.mass_max_kg], payload_kg=[7000.0])
    nm = float(r["range_nm"].iloc[0])
    assert 1133.0 < nm < 1.1 * 1530.0


def test_bad_inputs_are_refused(ac) -> None:
    with pytest.raises(EnvelopeError, match="contingency_pct"):
        payload_range.ReserveRule(contingency_pct=-1.0)
    with pytest.raises(EnvelopeError, match="no fuel"):
        payload_range.ranges(ac, tow_kg=[25000.0], payload_kg=[6000.0])
    with pytest.raises(EnvelopeError, match="strategy"):
        cruise.sar_chart(ac, strategies="sideways")
    with pytest.raises(EnvelopeError, match="levels_ft"):
        climb.climb_table(ac, levels_ft=[1000.0])
    assert isinstance(cruise.sar_chart(ac, mach=[0.77], altitude_ft=[35000.0],
                                       mass_kg=[30000.0], strategies="fixed"), pd.DataFrame)


def test_the_command_writes_tables_and_figure(tmp_path) -> None:
    from perfbox.cli import main

    assert main(["charts", "sar", "--aircraft", "crj700", "--out", str(tmp_path),
                 "--strategies", "fixed"]) == 0
    sar = pd.read_csv(tmp_path / "sar.csv")
    assert len(sar) == 30 * 10 * 5 and set(sar["strategy"]) == {"fixed"}
    speeds = pd.read_csv(tmp_path / "cruise_speeds.csv")
    assert {"mrc_mach", "lrc_mach"} <= set(speeds.columns)
    assert (tmp_path / "sar.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
