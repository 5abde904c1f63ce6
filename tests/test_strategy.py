"""Winglet twist strategies: each does what it says against fixed, and finds the optimum."""

from __future__ import annotations

import numpy as np
import pytest

import perfbox
from perfbox.errors import PerfboxError
from perfbox.flight.model import TrimModel
from perfbox.flight.profile import FlightProfile
from perfbox.flight.state import NodeConditions, Scenarios, wind_at
from perfbox.trim import twist as strategy
from perfbox.trim.assembly import SpeedLaw, TrimCondition, TrimKind
from perfbox.units import FT, HOUR, KT


@pytest.fixture(scope="module")
def ac():
    return perfbox.load_aircraft("crj700")


@pytest.fixture(scope="module")
def flights(ac):
    profile = FlightProfile(cas2_kt=300.0, mach=0.77, cruise_alt_ft=35000.0,
                            cruise_distance_km=400.0)
    return {s: perfbox.fly(ac, profile, mass_kg=31000.0, strategy=s)
            for s in ("fixed", "min_time", "max_distance", "min_fuel", "min_cost")}


def test_strategies_beat_fixed(flights) -> None:
    fixed = flights["fixed"].summary
    assert flights["min_time"].summary["climb_time_s"] <= fixed["climb_time_s"]
    assert flights["max_distance"].summary["climb_distance_km"] >= fixed["climb_distance_km"]
    assert flights["min_fuel"].summary["cruise_fuel_kg"] <= fixed["cruise_fuel_kg"]
    cost = {s: f.summary["fuel_kg"] for s, f in flights.items()}  # cost index 0: fuel
    assert cost["min_cost"] <= cost["fixed"]
    for f in flights.values():
        assert f.summary["status"] == "ok"


def test_twist_schedule_in_history(flights) -> None:
    np.testing.assert_allclose(flights["fixed"].history["twist_deg"], -2.67)
    twist = flights["min_time"].history["twist_deg"]
    assert np.all((twist >= -20.0) & (twist <= 20.0))
    assert np.ptp(twist) > 0.5  # the optimum moves along the climb


def one_node(ac, code: str, *, alt_ft: float, mass: float, kind: TrimKind, **speed):
    """Trim one node through the flight engine's trim model, the strategy choosing the twist."""
    sc = Scenarios(isa_dev=np.zeros(1), cg_pct_mac=np.full(1, 25.0), wind_tail_kt=np.zeros(1),
                   wind_gradient_kt_per_ft=np.zeros(1), wind_cross_kt=np.zeros(1),
                   strategy=strategy.strategy_codes(code), cost_index_kg_min=np.full(1, 20.0))
    idx = np.zeros(1, dtype=np.intp)
    h = np.array([alt_ft * FT])
    c = TrimCondition.at_speed(h, np.zeros(1), np.array([mass]), np.full(1, 25.0), **speed)
    nodes = NodeConditions(scenario=idx, condition=c, distance=np.zeros(1),
                           wind=wind_at(sc, idx, h, np.zeros(1)))
    law = SpeedLaw(kind, on_mach=False) if kind is TrimKind.RATED else SpeedLaw(kind)
    return TrimModel(ac).trim_nodes(nodes, law, scenarios=sc, twist_deg=None, choose_twist=True,
                                    warm_start=None)


@pytest.mark.parametrize("code", ["min_time", "max_distance", "min_fuel", "min_cost"])
def test_climb_step_optimum_matches_brute_force(ac, code) -> None:
    alt, cas, mass = 24000.0, 290.0, 30000.0
    node = one_node(ac, code, alt_ft=alt, mass=mass, kind=TrimKind.RATED,
                    cas=np.array([cas * KT]))
    # brute force: exact trims on a 0.01 deg grid of twists
    twist = np.linspace(-20.0, 20.0, 4001)
    r = perfbox.trim_climb(ac, altitude_ft=alt, cas_kt=cas, mass_kg=mass, twist_deg=twist)
    assert np.all(r.converged)
    roc = r.roc_fpm
    gs = r.tas_kt * np.cos(np.radians(r.gamma_deg))
    wf = r.fuel_flow_kgps
    cost = {"min_time": 1 / roc, "max_distance": -gs / roc, "min_fuel": wf / roc,
            "min_cost": (wf + 20.0 / 60.0) / roc}[code]
    best = twist[np.argmin(cost)]
    assert node.twist_deg[0] == pytest.approx(best, abs=0.1)


def test_cruise_step_optimum_matches_brute_force(ac) -> None:
    alt, mach, mass = 35000.0, 0.78, 29000.0
    node = one_node(ac, "min_fuel", alt_ft=alt, mass=mass, kind=TrimKind.LEVEL,
                    mach=np.array([mach]))
    twist = np.linspace(-20.0, 20.0, 4001)
    r = perfbox.trim_level(ac, altitude_ft=alt, mach=mach, mass_kg=mass, twist_deg=twist)
    best = twist[np.argmin(r.fuel_flow_kgps)]
    assert node.twist_deg[0] == pytest.approx(best, abs=0.1)
    ref = perfbox.trim_level(ac, altitude_ft=alt, mach=mach, mass_kg=mass)
    assert node.fuel_flow[0] <= ref.fuel_flow_kgps
    assert (ref.fuel_flow_kgps - node.fuel_flow[0]) * HOUR < 0.02 * ref.fuel_flow_kgps * HOUR


def test_min_time_strictly_shorter_than_fixed(flights) -> None:
    """CRJ700, 31 t, ISA, 290/0.77 climb to FL350 (the ``flights`` fixture): measured 0.1 %."""
    fixed = flights["fixed"].summary["climb_time_s"]
    assert flights["min_time"].summary["climb_time_s"] < fixed * (1 - 5e-4)


def test_a_segment_converged_in_one_pass_flies_its_strategys_twist(ac) -> None:
    # a climb-only flight ends on a one-node cruise segment whose first pass (at the
    # reference twist) has converged; its strategy still chooses there (the pass in
    # which the strategies choose runs for every scenario with one): the twist of the
    # same search at that node's condition, not the reference twist
    profile = FlightProfile(cas2_kt=300.0, mach=0.77, cruise_alt_ft=35000.0)
    r = perfbox.fly(ac, profile, mass_kg=31000.0, strategy="min_fuel")
    end = r.history[r.history["segment"] == "cruise"]
    assert len(end) == 1
    node = one_node(ac, "min_fuel", alt_ft=float(end["altitude_ft"].iloc[0]),
                    mass=float(end["mass_kg"].iloc[0]), kind=TrimKind.LEVEL,
                    mach=np.array([0.77]))
    reference = strategy.reference_twist_deg(ac)
    assert abs(node.twist_deg[0] - reference) > 1.0  # the choice is not the reference
    assert float(end["twist_deg"].iloc[0]) == pytest.approx(node.twist_deg[0], abs=0.1)


def test_twists_broadcast_through_the_trim(ac) -> None:
    twist = np.array([-10.0, -2.67, 5.0])[:, None]
    alt = np.array([26000.0, 30000.0, 34000.0, 38000.0])
    r = perfbox.trim_climb(ac, altitude_ft=alt, mach=0.72, mass_kg=30000.0, twist_deg=twist)
    assert r.gamma_deg.shape == (3, 4)
    ref = perfbox.trim_climb(ac, altitude_ft=alt, mach=0.72, mass_kg=30000.0)
    np.testing.assert_allclose(r.gamma_deg[1], ref.gamma_deg, atol=1e-12)  # ξ_ref is the baseline
    assert np.max(np.abs(r.gamma_deg[0] - ref.gamma_deg)) > 1e-6


def test_unknown_strategy(ac) -> None:
    with pytest.raises(PerfboxError, match="min_speed"):
        perfbox.fly(ac, FlightProfile(), mass_kg=30000.0, strategy="min_speed")
