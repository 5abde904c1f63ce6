"""Flights along a route: TOC position, waypoints, winds resolved against the track, cost."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from geographiclib.geodesic import Geodesic

import perfbox
from perfbox import atmosphere as atm
from perfbox.errors import EnvelopeError
from perfbox.flight.route import Route, builtin_route
from perfbox.flight.wind import Wind, WindTable, WindVector
from perfbox.units import FT, KT

PROFILE = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
M0 = 30000.0


@pytest.fixture(scope="module")
def ac():
    return perfbox.load_aircraft("crj700")


@pytest.fixture(scope="module")
def route() -> Route:
    return builtin_route("cyul_kdca")


@pytest.fixture(scope="module")
def equator() -> Route:
    # an eastbound route along the equator: the geodesic's course is 90° all along
    return Route(("A", "B", "C"), (0.0, 0.0, 0.0), (0.0, 3.0, 6.0))


@pytest.fixture(scope="module")
def flown(ac, route):
    return perfbox.fly(ac, PROFILE, mass_kg=M0, route=route, cost_index_kg_min=12.0)


def test_route_flight_ends_at_the_last_waypoint(flown, route) -> None:
    s = flown.summary
    assert s["status"] == "ok"
    assert s["distance_km"] == pytest.approx(route.length_km, rel=1e-12)
    wp = flown.waypoints
    assert list(wp["ident"]) == list(route.waypoints["ident"])
    # the last waypoint is passed at the end of the flight, the first at its start
    assert wp["t_s"].iloc[-1] == pytest.approx(s["time_s"], rel=1e-12)
    assert wp["fuel_kg"].iloc[-1] == pytest.approx(s["fuel_kg"], rel=1e-12)
    assert wp["t_s"].iloc[0] == 0.0 and wp["fuel_kg"].iloc[0] == 0.0
    assert np.all(np.diff(wp["t_s"]) > 0.0) and np.all(np.diff(wp["fuel_kg"]) > 0.0)
    assert np.allclose(wp["mass_kg"], M0 - wp["fuel_kg"], rtol=0, atol=1e-9)


def test_waypoint_times_follow_the_history(flown) -> None:
    # time, fuel and altitude at a waypoint lie on the history's piecewise-linear
    # course in ground distance (the integrators hold the rates over a step)
    h = flown.history
    wp = flown.waypoints
    for column, key in (("t_s", "t_s"), ("fuel_kg", "fuel_kg"), ("altitude_ft", "altitude_ft")):
        expected = np.interp(wp["distance_km"], h["distance_km"], h[key])
        assert np.allclose(wp[column], expected, rtol=1e-9, atol=1e-9), column


def test_cruise_has_a_node_on_every_waypoint(flown) -> None:
    h = flown.history
    wp = flown.waypoints
    cruise = h[h["segment"] == "cruise"]["distance_km"].to_numpy()
    passed = wp["distance_km"][wp["distance_km"] > cruise[0]].to_numpy()
    gaps = np.abs(cruise[None, :] - passed[:, None]).min(axis=1)
    assert np.all(gaps < 1e-6)


def test_toc_position_is_the_climb_distance_along_the_route(flown, route) -> None:
    # independent check with geographiclib's inverse problem: the TOC point lies on
    # its leg, and the distance flown along the route to it is the climb distance
    s = flown.summary
    g = Geodesic.WGS84
    wp = route.waypoints
    d = s["toc_distance_km"]
    leg = int(np.searchsorted(wp["distance_km"], d)) - 1
    a, b = wp.iloc[leg], wp.iloc[leg + 1]
    to_a = g.Inverse(a.lat_deg, a.lon_deg, s["toc_lat_deg"], s["toc_lon_deg"])["s12"] / 1000.0
    to_b = g.Inverse(s["toc_lat_deg"], s["toc_lon_deg"], b.lat_deg, b.lon_deg)["s12"] / 1000.0
    leg_km = g.Inverse(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg)["s12"] / 1000.0
    assert to_a + to_b == pytest.approx(leg_km, rel=1e-9)  # on the geodesic
    assert a.distance_km + to_a == pytest.approx(s["climb_distance_km"], rel=1e-9)


def _tas_kt(alt_ft: float, mach: float) -> float:
    return float(atm.mach_to_tas(mach, alt_ft * FT)) / KT


@pytest.mark.parametrize(("direction_deg", "tail_kt", "cross_kt"), [
    (270.0, 40.0, 0.0),   # from the west on an eastbound track: tailwind
    (90.0, -40.0, 0.0),   # from the east: headwind
    (0.0, 0.0, -40.0),    # from the north: crosswind from the left
])
def test_cruise_time_follows_the_ground_speed_formula(ac, equator, direction_deg, tail_kt,
                                                      cross_kt) -> None:
    wind = WindVector(altitude_ft=(0.0, 45000.0), direction_deg=(direction_deg,) * 2,
                      speed_kt=(40.0, 40.0))
    r = perfbox.fly(ac, PROFILE, mass_kg=M0, route=equator, wind=wind).summary
    assert r["status"] == "ok"
    v = _tas_kt(35000.0, 0.77)
    # GS = sqrt((V cos γ)² − W_c²) + W, level flight γ = 0 (fast-time simulator paper)
    gs_kt = np.sqrt(v**2 - cross_kt**2) + tail_kt
    expected = r["cruise_distance_km"] * 1000.0 / (gs_kt * KT)
    assert r["cruise_time_s"] == pytest.approx(expected, rel=1e-9)


def test_vector_wind_equals_its_components_on_a_straight_track(ac, equator) -> None:
    # resolved against a constant course, a vector wind is the table of its components
    alt = (0.0, 20000.0, 40000.0)
    speed = (10.0, 50.0, 90.0)
    vector = WindVector(altitude_ft=alt, direction_deg=(300.0,) * 3, speed_kt=speed)
    chi = np.radians(300.0 - 90.0)
    table = WindTable(altitude_ft=alt, tail_kt=tuple(-s * np.cos(chi) for s in speed),
                      cross_kt=tuple(s * np.sin(chi) for s in speed))
    a = perfbox.fly(ac, PROFILE, mass_kg=M0, route=equator, wind=vector).summary
    b = perfbox.fly(ac, PROFILE, mass_kg=M0, route=equator, wind=table).summary
    # to the Picard tolerances: the vector wind's sweeps depend on the course, so they
    # iterate without the Newton step on the masses and the predicted stop (measured:
    # 3e-8 relative in the climb time)
    for key in ("climb_time_s", "climb_distance_km", "fuel_kg", "time_s"):
        assert a[key] == pytest.approx(b[key], rel=2e-7), key


def test_increasing_tailwind_lowers_the_climb_gradient(ac) -> None:
    # the wind-gradient term m (dW/dh) ḣ cos γ takes energy from the climb: a
    # tailwind growing with height reduces γ (and a decreasing one raises it)
    gammas = [perfbox.trim_climb(ac, altitude_ft=20000.0, cas_kt=290.0, mass_kg=M0,
                                 wind_gradient_kt_per_ft=g).gamma_deg
              for g in (0.002, 0.0, -0.002)]
    assert gammas[0] < gammas[1] < gammas[2]
    table = WindTable(altitude_ft=(0.0, 40000.0), tail_kt=(0.0, 80.0))
    calm = perfbox.fly(ac, PROFILE, mass_kg=M0)
    windy = perfbox.fly(ac, PROFILE, mass_kg=M0, wind=table)
    h0, h1 = calm.history, windy.history
    c0 = h0[h0["segment"] == "climb_cas2"]
    c1 = h1[h1["segment"] == "climb_cas2"]
    inside = c0[(c0["altitude_ft"] > c1["altitude_ft"].min())
                & (c0["altitude_ft"] < c1["altitude_ft"].max())]
    gamma_windy = np.interp(inside["altitude_ft"], c1["altitude_ft"], c1["gamma_deg"])
    assert len(inside) > 10
    assert np.all(gamma_windy < inside["gamma_deg"].to_numpy())


def test_cost_is_fuel_plus_cost_index_times_time(ac, flown) -> None:
    s = flown.summary
    assert s["cost_kg"] == pytest.approx(s["fuel_kg"] + 12.0 * s["time_s"] / 60.0, rel=1e-12)
    # a cost index given per hour is the same flight
    per_hour = perfbox.fly(ac, PROFILE, mass_kg=M0, route=flown_route(), cost_index_kg_h=720.0)
    assert per_hour.summary["cost_kg"] == pytest.approx(s["cost_kg"], rel=1e-12)
    assert per_hour.summary["cost_index_kg_min"] == pytest.approx(12.0, rel=1e-12)


def flown_route() -> Route:
    return builtin_route("cyul_kdca")


def test_min_cost_against_fixed_and_min_fuel(ac) -> None:
    profile = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0,
                                    total_distance_km=700.0)
    frame = pd.DataFrame({"strategy": ["fixed", "min_cost", "min_fuel", "min_cost"],
                          "cost_index_kg_min": [25.0, 25.0, 25.0, 0.0]})
    for f in ("cas2_kt", "mach", "cruise_alt_ft", "total_distance_km"):
        frame[f] = getattr(profile, f)
    frame["mass_kg"] = M0
    out = perfbox.fly_batch(ac, frame)
    assert (out["status"] == "ok").all()
    fixed, cost, fuel, cost0 = (out.iloc[k] for k in range(4))
    # the cost-minimising twist lowers the cost below the reference twist's
    assert cost["cost_kg"] < fixed["cost_kg"]
    # with CI = 0 the cost is the fuel: min_cost flies exactly the min_fuel flight
    assert cost0["fuel_kg"] == pytest.approx(fuel["fuel_kg"], rel=1e-12)
    assert cost0["time_s"] == pytest.approx(fuel["time_s"], rel=1e-12)
    # at CI > 0 it trades fuel for time
    assert cost["time_s"] <= fuel["time_s"]


def test_fly_batch_along_a_route_equals_fly(ac, route) -> None:
    wind = WindVector(altitude_ft=(0.0, 20000.0, 40000.0), direction_deg=(250.0, 270.0, 290.0),
                      speed_kt=(15.0, 45.0, 85.0))
    frame = pd.DataFrame({"mass_kg": [26000.0, 32000.0], "isa_dev_K": [0.0, 10.0],
                          "cruise_alt_ft": [33000.0, 37000.0], "cost_index_kg_min": [5.0, 30.0]})
    out, table = perfbox.fly_batch(ac, frame, route=route, wind=wind, waypoints=True)
    assert list(table.columns[:2]) == ["scenario", "ident"] and len(table) == 2 * 8
    for k, row in frame.iterrows():
        profile = perfbox.FlightProfile(cruise_alt_ft=row.cruise_alt_ft)
        one = perfbox.fly(ac, profile, mass_kg=row.mass_kg, isa_dev_K=row.isa_dev_K,
                          cost_index_kg_min=row.cost_index_kg_min, route=route, wind=wind)
        for key in ("time_s", "fuel_kg", "cost_kg", "toc_distance_km", "toc_lat_deg"):
            assert out.loc[k, key] == pytest.approx(one.summary[key], rel=1e-10), key
        mine = table[table["scenario"] == k].drop(columns="scenario").reset_index(drop=True)
        assert list(mine["ident"]) == list(one.waypoints["ident"])
        for key in ("t_s", "fuel_kg", "altitude_ft", "cost_kg"):
            assert np.allclose(mine[key], one.waypoints[key], rtol=1e-10, atol=1e-9), key


def test_route_and_wind_errors(ac, route) -> None:
    vector = WindVector(altitude_ft=(0.0, 40000.0), direction_deg=(270.0, 270.0),
                        speed_kt=(20.0, 60.0))
    with pytest.raises(EnvelopeError, match="route"):
        perfbox.fly(ac, PROFILE, mass_kg=M0, wind=vector)
    with pytest.raises(EnvelopeError, match="total_distance_km"):
        perfbox.fly(ac, perfbox.FlightProfile(total_distance_km=500.0), mass_kg=M0, route=route)
    with pytest.raises(EnvelopeError, match="cost index"):
        perfbox.fly(ac, PROFILE, mass_kg=M0, cost_index_kg_min=1.0, cost_index_kg_h=60.0)
    frame = pd.DataFrame({"mass_kg": [M0], "wind_tail_kt": [10.0]})
    with pytest.raises(EnvelopeError, match="wind once"):
        perfbox.fly_batch(ac, frame, wind=Wind(tail_kt=5.0))
    with pytest.raises(EnvelopeError, match="needs a route"):
        perfbox.fly_batch(ac, frame, waypoints=True)


def test_linear_wind_model_equals_the_wind_columns(ac) -> None:
    frame = pd.DataFrame({"mass_kg": [M0], "cruise_distance_km": [300.0]})
    wind = Wind(tail_kt=-20.0, gradient_kt_per_ft=0.001, cross_kt=15.0)
    a = perfbox.fly_batch(ac, frame, wind=wind)
    b = perfbox.fly_batch(ac, frame.assign(wind_tail_kt=-20.0, wind_gradient_kt_per_ft=0.001,
                                           wind_cross_kt=15.0))
    assert a.loc[0, "time_s"] == b.loc[0, "time_s"]
    assert a.loc[0, "fuel_kg"] == b.loc[0, "fuel_kg"]


def test_a_wind_stronger_than_the_airspeed_fails_that_scenario_only(ac, equator) -> None:
    # a 400 kt wind from the north at every level: no ground track can be held
    # eastbound; the failure names the cause and leaves the other scenario alone
    gale = WindVector(altitude_ft=(0.0, 45000.0), direction_deg=(0.0, 0.0),
                      speed_kt=(400.0, 400.0))
    out = perfbox.fly_batch(ac, pd.DataFrame({"mass_kg": [M0]}), route=equator, wind=gale)
    assert out.loc[0, "status"] == "failed"
    assert "ground speed not positive" in out.loc[0, "error"]
    assert "crosswind" in out.loc[0, "error"]
    calm = perfbox.fly_batch(ac, pd.DataFrame({"mass_kg": [M0, M0],
                                               "wind_cross_kt": [0.0, 0.0],
                                               "wind_tail_kt": [0.0, -600.0]}))
    assert list(calm["status"]) == ["ok", "failed"]
    assert np.isfinite(calm.loc[0, "fuel_kg"])
