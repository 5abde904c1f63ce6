"""The winglet's twist actuator: rate and travel limits on every strategy's twist schedule.

The actuator law is checked against its closed form (a ramp at full rate towards a step
command); the flights check that no history step turns the twist faster than the
limit, that the limits change nothing where they cannot bind, and that a binding limit
costs the strategy what it should (measured margins on stated scenarios).
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox.errors import EnvelopeError
from perfbox.flight import actuator
from perfbox.resources import data_dir
from perfbox.studies.run import run_study
from perfbox.tables.loading import read_toml

PROFILE = perfbox.FlightProfile(cas2_kt=320.0, mach=0.78, cruise_alt_ft=35000.0)
MASS_KG = 30000.0


@pytest.fixture(scope="module")
def ac():
    return perfbox.load_aircraft("crj700")


@pytest.fixture(scope="module")
def free_min_time(ac):
    return perfbox.fly(ac, PROFILE, mass_kg=MASS_KG, strategy="min_time")


# ------------------------------------------------------------------ the actuator law
def test_a_step_command_is_followed_by_a_ramp_at_full_rate():
    """Command 0 deg, then 10 deg from t = 0: ξ(t) = min(10, r t) at r = 0.5 deg/s (closed
    form of a rate-limited servo), exactly at every node."""
    t = np.linspace(0.0, 40.0, 81)[None, :]
    command = np.full_like(t, 10.0)
    twist, held = actuator.follow(command, t, np.array([80]), np.array([0.0]),
                                  np.array([0.5]), np.array([-np.inf]), np.array([np.inf]))
    np.testing.assert_allclose(twist[0], np.minimum(10.0, 0.5 * t[0]), rtol=0, atol=1e-12)
    assert held[0].tolist() == (0.5 * t[0] < 10.0 - 1e-9).tolist()


def test_travel_stops_clip_and_a_free_start_takes_the_command():
    t = np.array([[0.0, 1.0, 2.0, 3.0], [0.0, -1.0, -2.0, -3.0]])  # row 2 swept back in time
    command = np.array([[4.0, 8.0, -9.0, 1.0], [4.0, 8.0, -9.0, 1.0]])
    twist, held = actuator.follow(command, t, np.array([3, 3]), np.array([np.nan, np.nan]),
                                  np.array([np.inf, 2.0]), np.array([-5.0, -5.0]),
                                  np.array([6.0, 6.0]))
    # unlimited rate: the command clipped to [-5, 6]
    np.testing.assert_array_equal(twist[0], [4.0, 6.0, -5.0, 1.0])
    assert held[0].tolist() == [False, True, True, False]
    # 2 deg/s over steps of 1 s (backwards in time counts the same): 4, 6, 4, 2
    np.testing.assert_array_equal(twist[1], [4.0, 6.0, 4.0, 2.0])


def test_nodes_after_a_row_end_are_left_as_commanded():
    t = np.array([[0.0, 10.0, 20.0]])
    command = np.array([[0.0, 10.0, 10.0]])
    twist, _ = actuator.follow(command, t, np.array([1]), np.array([0.0]), np.array([0.1]),
                               np.array([-np.inf]), np.array([np.inf]))
    np.testing.assert_array_equal(twist[0], [0.0, 1.0, 10.0])


# ------------------------------------------------------------------ flights
def _rates(history: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    dt = np.diff(history["t_s"].to_numpy())
    dtwist = np.abs(np.diff(history["twist_deg"].to_numpy()))
    return dt, dtwist


@pytest.mark.parametrize("strategy", ["min_time", "max_distance"])
@pytest.mark.parametrize("rate", [1.0, 0.05])
def test_no_history_step_turns_the_twist_faster_than_the_limit(ac, strategy, rate):
    """|Δξ| ≤ r Δt on every step; the slack is the Picard tolerance on the twist
    (TWIST_TOLERANCE_DEG = 1e-7 deg, twice: the two ends of a step)."""
    r = perfbox.fly(ac, PROFILE, mass_kg=MASS_KG, strategy=strategy,
                    twist_rate_deg_per_s=rate)
    assert r.summary["status"] == "ok"
    dt, dtwist = _rates(r.history)
    assert np.all(dtwist <= rate * dt + 2e-7)
    # the limit binds somewhere on these climbs (measured: on 32-71 nodes of 71)
    assert r.history["twist_limited"].any()


def test_an_unbinding_limit_and_the_fixed_strategy_change_nothing(ac, free_min_time):
    """A rate no schedule reaches (measured largest rate of the free min_time climb:
    0.74 deg/s) flies the free schedule; so does `fixed` under any limit. The limited
    flight iterates its twist to TWIST_TOLERANCE_DEG too, one Picard pass more, so it
    agrees to the Picard tolerances (measured: 3e-9 relative in time), not bit for bit;
    and a segment's first node continues its predecessor's twist where the free schedule
    jumps (measured: 0.1 deg at two of 72 nodes)."""
    fast = perfbox.fly(ac, PROFILE, mass_kg=MASS_KG, strategy="min_time",
                       twist_rate_deg_per_s=100.0)
    for name in ("time_s", "distance_km", "fuel_kg"):
        assert fast.summary[name] == pytest.approx(free_min_time.summary[name], rel=1e-8)
    h, free = fast.history, free_min_time.history
    segment = h["segment"].to_numpy()
    boundary = np.r_[False, segment[1:] != segment[:-1]]
    boundary[-1] = True  # the last node: the end of a segment of zero extent, here
    diff = np.abs(h["twist_deg"].to_numpy() - free["twist_deg"].to_numpy())
    assert np.all(diff[~boundary] <= 1e-6)
    assert np.all(diff[boundary] <= 0.1 + 1e-9)
    assert fast.summary["twist_limited_time_s"] == 0.0
    fixed = perfbox.fly(ac, PROFILE, mass_kg=MASS_KG)
    slow_fixed = perfbox.fly(ac, PROFILE, mass_kg=MASS_KG, twist_rate_deg_per_s=0.01,
                             twist_travel_deg=(-10.0, 10.0))
    for name in ("time_s", "distance_km", "fuel_kg"):
        assert slow_fixed.summary[name] == fixed.summary[name]
    assert not slow_fixed.history["twist_limited"].any()


def test_a_slow_actuator_costs_min_time_climb_time(ac, free_min_time):
    """At 0.01 deg/s the min_time schedule cannot be followed: the climb takes longer than
    the free min_time one (measured +15.3 s of 1,222.5 s), and the twist sits on the limit
    for most of it (measured: the whole climb)."""
    slow = perfbox.fly(ac, PROFILE, mass_kg=MASS_KG, strategy="min_time",
                       twist_rate_deg_per_s=0.01)
    assert slow.summary["time_s"] > free_min_time.summary["time_s"] + 5.0
    held = slow.summary["twist_limited_time_s"]
    assert 0.5 * slow.summary["time_s"] < held <= slow.summary["time_s"] + 1e-9


@pytest.mark.parametrize("rate", [0.1, 0.02])
def test_the_time_on_a_limit_is_that_of_the_history_steps_held_at_both_ends(ac, rate):
    r = perfbox.fly(ac, PROFILE, mass_kg=MASS_KG, strategy="min_time",
                    twist_rate_deg_per_s=rate)
    h = r.history
    dt = np.diff(h["t_s"].to_numpy())
    held = h["twist_limited"].to_numpy()
    expected = dt[held[1:] & held[:-1]].sum()
    assert r.summary["twist_limited_time_s"] == pytest.approx(expected, rel=1e-12, abs=1e-9)
    assert r.summary["twist_limited_time_s"] > 0.0


def test_travel_stops_bound_every_node(ac, free_min_time):
    """The free min_time schedule of this climb spans -0.6 ... 8.9 deg (measured); stops at
    -0.5 and 4 deg hold it inside and flag the nodes where it wanted to go beyond."""
    lo, hi = -0.5, 4.0
    r = perfbox.fly(ac, PROFILE, mass_kg=MASS_KG, strategy="min_time",
                    twist_travel_deg=(lo, hi))
    twist = r.history["twist_deg"].to_numpy()
    assert twist.min() >= lo - 1e-12 and twist.max() <= hi + 1e-12
    wanted = free_min_time.history["twist_deg"].to_numpy()
    assert (wanted > hi).any()
    assert r.history["twist_limited"].sum() >= (wanted > hi + 1e-6).sum() - 2


def test_a_batch_with_mixed_limits_equals_its_single_flights(ac):
    rates = [np.inf, 0.2, 0.02]
    frame = pd.DataFrame({"cas2_kt": 320.0, "mach": 0.78, "cruise_alt_ft": 35000.0,
                          "mass_kg": MASS_KG, "strategy": "min_time",
                          "twist_rate_deg_per_s": rates})
    summary = perfbox.fly_batch(ac, frame)
    for i, rate in enumerate(rates):
        # the unlimited row flies with the batch's limit machinery (see above): 1e-8
        single = perfbox.fly(ac, PROFILE, mass_kg=MASS_KG, strategy="min_time",
                             twist_rate_deg_per_s=rate if i else 1e9)
        for name in ("time_s", "distance_km", "fuel_kg", "twist_limited_time_s"):
            assert summary.loc[i, name] == pytest.approx(single.summary[name], rel=1e-12,
                                                         abs=1e-12)


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"twist_rate_deg_per_s": 0.0}, "twist_rate_deg_per_s = 0 must be positive"),
    ({"twist_rate_deg_per_s": -1.0}, "twist_rate_deg_per_s = -1 must be positive"),
    ({"twist_travel_deg": (5.0, -2.0)}, "twist_min_deg = 5 must not be NaN nor above"),
    ({"twist_travel_deg": (1.0,)}, "twist_travel_deg must be (lowest, highest)"),
])
def test_bad_actuator_limits_are_named(ac, kwargs, words):
    with pytest.raises(EnvelopeError, match=words.replace("(", r"\(").replace(")", r"\)")):
        perfbox.fly(ac, PROFILE, mass_kg=MASS_KG, strategy="min_time", **kwargs)


def test_a_batch_row_with_a_bad_rate_fails_alone(ac):
    frame = pd.DataFrame({"cas2_kt": 320.0, "mach": 0.78, "cruise_alt_ft": 35000.0,
                          "mass_kg": MASS_KG, "strategy": "min_time",
                          "twist_rate_deg_per_s": [0.5, -3.0, np.nan]})
    summary = perfbox.fly_batch(ac, frame)
    assert summary["status"].tolist() == ["ok", "failed", "ok"]
    assert "twist_rate_deg_per_s = -3" in summary.loc[1, "error"]


def test_a_study_with_a_sampled_rate_reports_the_time_on_the_limit(tmp_path):
    """The sampled rate reaches the flights; results.csv keeps the time on a limit, and the
    report's twist actuation table is built from the same numbers."""
    raw = read_toml(data_dir("studies") / "winglet_climb_50.toml")
    raw["study"]["n_scenarios"] = 3
    raw["scenario"]["twist_rate_deg_per_s"] = {"distribution": "uniform", "low": 0.02,
                                               "high": 0.5}
    result = run_study(raw, out=tmp_path / "run")
    results = result.results
    assert results["twist_rate_deg_per_s"].between(0.02, 0.5).all()
    fixed = results[results["strategy"] == "fixed"]
    assert (fixed["twist_limited_time_s"] == 0.0).all()
    for strategy in ("min_time", "max_distance"):
        rows = results[results["strategy"] == strategy]
        assert result.twist_limit.loc[strategy, "n"] == "3"
        assert float(result.twist_limit.loc[strategy, "largest [s]"]) == pytest.approx(
            rows["twist_limited_time_s"].max(), rel=1e-3)
    assert "## Twist actuation" in (tmp_path / "run" / "report.md").read_text()


def test_a_ceiling_under_a_slow_actuator_is_located_with_the_twist_it_can_reach(ac):
    """The ceiling is where the rate of climb, at the twist the actuator reaches there, is the
    residual 300 ft/min (measured: 300.07 ft/min; the located node's twist is followed from
    the previous node's over the step's Euler time, the re-swept segment's over its
    integrated time). The slow twist cannot reach the free climb's choice: the ceiling is
    lower (measured 37,315 ft against 37,542 ft), and no warning leaks from the optimiser's
    infinite objectives near the ceiling."""
    profile = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=41000.0,
                                    cruise_distance_km=100.0)
    free = perfbox.fly(ac, profile, mass_kg=34000.0, strategy="min_time")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        slow = perfbox.fly(ac, profile, mass_kg=34000.0, strategy="min_time",
                           twist_rate_deg_per_s=0.002)
    assert slow.summary["status"] == "ceiling"
    assert slow.history["roc_fpm"].iloc[-1] == pytest.approx(300.0, abs=0.5)
    assert slow.summary["toc_alt_ft"] < free.summary["toc_alt_ft"] - 100.0
    dt, dtwist = _rates(slow.history)
    assert np.all(dtwist <= 0.002 * dt + 2e-7)
