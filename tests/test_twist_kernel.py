"""The compiled twist search (perfbox.trim.twist_kernel) against the numpy search.

The numpy search of perfbox.trim.twist.optimise_twist is the reference: the compiled one
evaluates the same candidates in the same order and keeps the first of the smallest
objectives. The numpy search forms each candidate's residuals and their Newton correction;
the compiled one forms the correction once per point as the polynomial in the twist that it
is (perfbox.trim.twist_kernel._third_polynomial) and evaluates it per candidate. A
candidate's objective therefore differs between the two by rounding only, so the chosen
twists must agree to 1e-9 deg: far below the 0.01 deg the last stencil resolves, and above
any rounding of the vertex arithmetic (~1e-14 deg). A disagreement beyond it is a different
candidate chosen, or a correction that is not the polynomial.
"""

from __future__ import annotations

import numpy as np
import pytest

import perfbox
from perfbox.aircraft.configuration import Configuration
from perfbox.trim import kernel, twist_kernel
from perfbox.trim import twist as strat
from perfbox.trim.assembly import SpeedLaw, TrimCondition, TrimKind, assemble, solve_trim
from perfbox.units import FT, KT

TWIST_ATOL_DEG = 1e-9  # see the module docstring
pytestmark = pytest.mark.usefixtures("kernel_choice")

pytest.importorskip("numba")


@pytest.fixture(scope="module")
def ac():
    return perfbox.load_aircraft("crj700")


def _condition(n, seed, *, low=2000.0, high=37000.0, cas_kt=(220.0, 270.0)):
    rng = np.random.default_rng(seed)
    altitude = rng.uniform(low, high, n) * FT
    cas = rng.uniform(*cas_kt, n) * KT  # below M 0.9 (the engine tables) up high
    mass = rng.uniform(24000.0, 36000.0, n)
    return TrimCondition.at_speed(altitude, rng.uniform(-15.0, 20.0, n), mass,
                                  rng.uniform(10.0, 35.0, n), cas=cas), rng


def _both(ac, sol, kind, rng, n):
    codes = rng.integers(1, 5, n)  # min_time, max_distance, min_fuel, min_cost, mixed
    kw = dict(kind=kind, strategy=codes, cost_index_kg_min=rng.uniform(0.0, 60.0, n),
              ground_speed=sol.tas if hasattr(sol, "tas") else sol.inputs.tas)
    choose = np.arange(n)
    kernel.set_kernel("numpy")
    ref = strat.optimise_twist(ac, sol, choose, **kw)
    kernel.set_kernel("numba")
    assert twist_kernel.applies(ac, sol.take(choose))
    fast = strat.optimise_twist(ac, sol, choose, **kw)
    return ref, fast


@pytest.mark.parametrize("law, kind", [
    (SpeedLaw(TrimKind.RATED, on_mach=False), "climb"),            # γ unknown, MCL
    (SpeedLaw(TrimKind.ACCEL_VS, vs=np.full(300, 5.0)), "accel"),  # dV/dt unknown
    (SpeedLaw(TrimKind.RATED, rating="IDLE", on_mach=False), "descent"),
    (SpeedLaw(TrimKind.LEVEL), "level"),  # thrust unknown: each candidate's N1, fuel flow
])
def test_search_chooses_the_twist_of_the_numpy_search(ac, law, kind):
    c, rng = _condition(300, 1)
    sol = solve_trim(ac, assemble(ac, c, law))
    assert sol.converged.mean() > 0.9
    ref, fast = _both(ac, sol, kind, rng, 300)
    lo, hi = ac.aero.twist_range_deg
    assert np.all((fast >= lo) & (fast <= hi))
    assert np.ptp(ref) > 1.0  # the strategies pick different twists: a real test
    np.testing.assert_allclose(fast, ref, rtol=0.0, atol=TWIST_ATOL_DEG)


def test_points_that_cannot_climb_take_the_first_candidate(ac):
    # above the ceiling every candidate's rate of climb is negative: every objective but
    # max_distance's is inf, and both searches return the first grid point
    c, rng = _condition(60, 2, low=42000.0, high=44000.0, cas_kt=(190.0, 210.0))
    sol = solve_trim(ac, assemble(ac, c, SpeedLaw(TrimKind.RATED, on_mach=False)))
    assert np.mean(sol.gamma < 0.0) > 0.5
    ref, fast = _both(ac, sol, "climb", rng, 60)
    np.testing.assert_allclose(fast, ref, rtol=0.0, atol=TWIST_ATOL_DEG)


def test_strategy_codes_are_the_numpy_search_codes():
    assert (twist_kernel._MIN_TIME, twist_kernel._MAX_DISTANCE, twist_kernel._MIN_FUEL,
            twist_kernel._MIN_COST) == tuple(strat.CODES[s] for s in (
                strat.Strategy.MIN_TIME, strat.Strategy.MAX_DISTANCE, strat.Strategy.MIN_FUEL,
                strat.Strategy.MIN_COST))
    assert set(twist_kernel.KINDS) == {"climb", "accel", "level", "descent"}


def test_what_the_compiled_search_covers(ac):
    n = 4
    kernel.set_kernel("numba")
    clean = TrimCondition.at_speed(np.full(n, 9000.0), np.zeros(n), np.full(n, 30000.0),
                                   np.full(n, 25.0), cas=np.full(n, 140.0))
    level = solve_trim(ac, assemble(ac, clean, SpeedLaw(TrimKind.LEVEL)))
    assert twist_kernel.applies(ac, level)  # with the table engine model
    climb = solve_trim(ac, assemble(ac, clean, SpeedLaw(TrimKind.RATED, on_mach=False)))
    assert twist_kernel.applies(ac, climb)
    flaps = TrimCondition.at_speed(np.full(n, 3000.0), np.zeros(n), np.full(n, 30000.0),
                                   np.full(n, 25.0), cas=np.full(n, 90.0),
                                   config=Configuration(flap_deg=np.full(n, 20.0),
                                                        gear_down=np.zeros(n, dtype=bool),
                                                        speedbrake_deg=np.zeros(n)))
    configured = solve_trim(ac, assemble(ac, flaps, SpeedLaw(TrimKind.RATED, on_mach=False)))
    assert not twist_kernel.applies(ac, configured)
    kernel.set_kernel("numpy")
    assert not twist_kernel.applies(ac, climb)


@pytest.mark.parametrize("strategy", ["min_time", "max_distance", "min_fuel", "min_cost"])
def test_flights_are_those_of_the_numpy_search(ac, strategy):
    # climb, acceleration and cruise: every segment's search compiled
    rng = np.random.default_rng(3)
    n = 12
    frame = dict(cas2_kt=rng.uniform(260.0, 320.0, n), mach=rng.uniform(0.72, 0.78, n),
                 cruise_alt_ft=rng.choice([31000.0, 33000.0, 35000.0], n),
                 mass_kg=rng.uniform(27000.0, 33000.0, n), total_distance_km=600.0,
                 cost_index_kg_min=20.0)
    import pandas as pd

    scenarios = pd.DataFrame(frame)
    kernel.set_kernel("numpy")
    ref, ref_h = perfbox.fly_batch(ac, scenarios, strategy=strategy, histories=True)
    kernel.set_kernel("numba")
    fast, fast_h = perfbox.fly_batch(ac, scenarios, strategy=strategy, histories=True)
    assert (ref["status"] == "ok").all()
    np.testing.assert_allclose(fast_h["twist_deg"], ref_h["twist_deg"], rtol=0.0,
                               atol=TWIST_ATOL_DEG)
    for column in ("time_s", "fuel_kg", "distance_km"):
        np.testing.assert_allclose(fast[column], ref[column], rtol=1e-9, err_msg=column)


def test_one_compiled_signature_serves_every_segment_kind(ac):
    # climbs, accelerations, idle descents and cruise call the search with arrays of the
    # same types: a second signature would compile the whole search a second time
    kernel.set_kernel("numba")
    profile = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0,
                                    total_distance_km=600.0)
    perfbox.fly(ac, profile, mass_kg=30000.0, strategy="min_fuel")
    assert len(twist_kernel._search_points.signatures) == 1
