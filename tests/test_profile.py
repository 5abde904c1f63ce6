"""The standard climb–cruise profile: fly() and fly_batch()."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox import atmosphere as atm
from perfbox.errors import EnvelopeError
from perfbox.flight.emissions import HISTORY_COLUMNS
from perfbox.flight.profile import SUMMARY_COLUMNS, FlightProfile, Wind
from perfbox.flight.sequence import COLUMNS
from perfbox.units import FT, KT


@pytest.fixture(scope="module")
def ac():
    return perfbox.load_aircraft("crj700")


@pytest.fixture(scope="module")
def standard(ac):
    profile = FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=37000.0,
                            cruise_distance_km=300.0)
    return perfbox.fly(ac, profile, mass_kg=30000.0)


def test_history_columns_and_bookkeeping(standard) -> None:
    h, s = standard.history, standard.summary
    assert list(h.columns) == [*COLUMNS, "segment", *HISTORY_COLUMNS]
    assert set(SUMMARY_COLUMNS) <= set(s.index)
    assert s["status"] == "ok"
    # fuel burned equals initial minus final mass, row by row and in the summary
    np.testing.assert_allclose(h["mass_kg"] + h["fuel_kg"], 30000.0, rtol=1e-12)
    assert s["fuel_kg"] == pytest.approx(30000.0 - s["final_mass_kg"], rel=1e-12)
    assert s["fuel_kg"] == pytest.approx(s["climb_fuel_kg"] + s["cruise_fuel_kg"], rel=1e-12)
    assert np.all(np.diff(h["t_s"]) > 0) and np.all(np.diff(h["distance_km"]) > 0)
    assert h["t_s"].iloc[-1] == pytest.approx(s["time_s"], rel=1e-12)
    assert s["cruise_distance_km"] == pytest.approx(300.0, abs=1e-6)


def test_segment_boundaries(standard) -> None:
    h, s = standard.history, standard.summary
    order = list(dict.fromkeys(h["segment"]))
    assert order == ["climb_cas1", "accel", "climb_cas2", "climb_mach", "cruise"]
    first = h.groupby("segment", sort=False).first()
    assert first.loc["accel", "altitude_ft"] == pytest.approx(10000.0, abs=1e-6)
    assert first.loc["accel", "cas_kt"] == pytest.approx(250.0, abs=1e-6)
    # the constant-CAS climb starts at the climb CAS and ends at the crossover
    assert first.loc["climb_cas2", "cas_kt"] == pytest.approx(290.0, abs=1e-6)
    crossover = atm.crossover_altitude(290 * KT, 0.77) / FT
    assert s["crossover_alt_ft"] == pytest.approx(crossover, abs=1e-6)
    assert first.loc["climb_mach", "altitude_ft"] == pytest.approx(crossover, abs=1e-6)
    assert first.loc["climb_mach", "mach"] == pytest.approx(0.77, abs=1e-9)
    assert first.loc["cruise", "altitude_ft"] == pytest.approx(37000.0, abs=1e-6)
    assert np.min(np.abs(h["altitude_ft"] - 11000.0 / FT)) < 1e-6  # tropopause node
    assert s["toc_alt_ft"] == pytest.approx(37000.0, abs=1e-6)
    assert s["toc_distance_km"] == pytest.approx(first.loc["cruise", "distance_km"], rel=1e-12)
    # continuity: the accel ends at 290 kt and the mass is continuous across segments
    last_accel = h[h["segment"] == "accel"].iloc[-1]
    assert last_accel["cas_kt"] < 290.0
    steps = np.diff(h["mass_kg"])
    assert np.all(steps < 0) and np.max(-steps) < 150.0


def test_total_distance_is_met_exactly(ac) -> None:
    profile = FlightProfile(cas2_kt=300.0, mach=0.76, cruise_alt_ft=33000.0,
                            total_distance_km=900.0)
    r = perfbox.fly(ac, profile, mass_kg=31000.0, integrator="trapezoidal")
    assert r.summary["status"] == "ok"
    assert r.summary["distance_km"] == pytest.approx(900.0, abs=1e-9)
    assert r.history["distance_km"].iloc[-1] == pytest.approx(900.0, abs=1e-9)
    assert r.summary["cruise_distance_km"] == pytest.approx(
        900.0 - r.summary["climb_distance_km"], abs=1e-9)


def test_low_cruise_level_accelerates_level(ac) -> None:
    profile = FlightProfile(cas2_kt=260.0, mach=0.78, cruise_alt_ft=30000.0,
                            cruise_distance_km=100.0)
    r = perfbox.fly(ac, profile, mass_kg=29000.0)
    assert r.summary["status"] == "ok"
    assert "accel_level" in set(r.history["segment"])
    cruise = r.history[r.history["segment"] == "cruise"]
    np.testing.assert_allclose(cruise["mach"], 0.78, atol=1e-9)
    np.testing.assert_allclose(cruise["altitude_ft"], 30000.0, atol=1e-6)


def test_step_climb(ac) -> None:
    profile = FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=33000.0,
                            total_distance_km=1200.0, step_climbs=((700.0, 37000.0),))
    r = perfbox.fly(ac, profile, mass_kg=30000.0)
    assert r.summary["status"] == "ok"
    step = r.history[r.history["segment"] == "step_climb"]
    assert step["distance_km"].iloc[0] == pytest.approx(700.0, abs=1e-6)
    assert r.history["altitude_ft"].iloc[-1] == pytest.approx(37000.0, abs=1e-6)
    assert r.summary["distance_km"] == pytest.approx(1200.0, abs=1e-9)


def test_ceiling_status_not_error(ac) -> None:
    # at 34 t the residual rate of climb is reached below the certified ceiling
    profile = FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=41000.0,
                            cruise_distance_km=100.0)
    r = perfbox.fly(ac, profile, mass_kg=34000.0)
    assert r.summary["status"] == "ceiling"
    assert r.summary["toc_alt_ft"] < 41000.0
    numbers = r.summary.drop(["status", "error"]).astype(float)
    assert np.all(np.isfinite(numbers))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(mach=0.9), "mach"),
        (dict(cas2_kt=350.0), "cas2_kt"),
        (dict(cruise_alt_ft=8000.0), "cruise_alt_ft"),
    ],
)
def test_impossible_profiles(ac, kwargs, field) -> None:
    with pytest.raises(EnvelopeError, match=field):
        perfbox.fly(ac, FlightProfile(**kwargs), mass_kg=30000.0)


def test_profile_validates_itself() -> None:
    with pytest.raises(EnvelopeError, match="cruise_alt_ft"):
        FlightProfile(cruise_alt_ft=5000.0)
    with pytest.raises(EnvelopeError, match="total_distance_km"):
        FlightProfile(total_distance_km=-1.0)


def test_fly_batch_equals_fly(ac) -> None:
    rows = pd.DataFrame({
        "cas2_kt": [270.0, 300.0, 320.0, 290.0],
        "mach": [0.74, 0.78, 0.72, 0.77],
        "cruise_alt_ft": [31000.0, 35000.0, 33000.0, 34000.0],
        "mass_kg": [28000.0, 31000.0, 33000.0, 26000.0],
        "isa_dev_K": [0.0, 10.0, -5.0, 0.0],
        "cg_pct_mac": [25.0, 15.0, 30.0, 25.0],
        "cruise_distance_km": [0.0, 150.0, 60.0, 0.0],
        "wind_tail_kt": [0.0, 0.0, 20.0, -10.0],
        "wind_gradient_kt_per_ft": [0.0, 0.001, 0.0, 0.0],
    }, index=["a", "b", "c", "d"])
    summary, histories = perfbox.fly_batch(ac, rows, histories=True)
    assert list(summary.index) == ["a", "b", "c", "d"]
    for key, row in rows.iterrows():
        profile = FlightProfile(cas2_kt=row.cas2_kt, mach=row.mach, cruise_alt_ft=row.cruise_alt_ft,
                                cruise_distance_km=row.cruise_distance_km)
        one = perfbox.fly(ac, profile, mass_kg=row.mass_kg, isa_dev_K=row.isa_dev_K,
                          cg_pct_mac=row.cg_pct_mac,
                          wind=Wind(tail_kt=row.wind_tail_kt,
                                    gradient_kt_per_ft=row.wind_gradient_kt_per_ft))
        for col in ("climb_time_s", "climb_distance_km", "climb_fuel_kg", "time_s", "fuel_kg",
                    "distance_km", "toc_alt_ft"):
            assert summary.loc[key, col] == pytest.approx(one.summary[col], rel=1e-10, abs=1e-9)
        # nodes trimmed at Picard-converged states (1e-3 kg): equal to that tolerance
        pd.testing.assert_frame_equal(histories.loc[key].reset_index(drop=True), one.history,
                                      rtol=1e-6)


def test_fly_batch_histories_one_frame(ac) -> None:
    """The long history frame: the scenarios in the batch's order (a scenario failed before
    its first node keeps its label among the index levels, with no rows), each one's nodes
    numbered from 0, and each scenario's rows those of its own frame."""
    rows = pd.DataFrame({"mass_kg": [30000.0, 60000.0, 28000.0, 31000.0],
                         "cas2_kt": [290.0, 290.0, 270.0, 300.0]}, index=["z", "y", "b", "a"])
    summary, histories = perfbox.fly_batch(ac, rows, histories=True)
    assert list(summary["status"]) == ["ok", "failed", "ok", "ok"]
    assert histories.index.names == ["scenario", "node"]
    assert list(histories.index.levels[0]) == ["z", "y", "b", "a"]
    assert list(histories.index.get_level_values("scenario").unique()) == ["z", "b", "a"]
    assert "y" not in histories.index.get_level_values("scenario")
    for key in ("z", "b", "a"):
        one = histories.loc[key]
        assert list(one.index) == list(range(len(one)))
        assert one["t_s"].is_monotonic_increasing and one["t_s"].iloc[0] == 0.0
        assert one["fuel_kg"].iloc[-1] == pytest.approx(summary.loc[key, "fuel_kg"], rel=1e-12)
    assert histories["segment"].iloc[0] == "climb_cas1"


def test_fly_batch_keeps_good_rows_when_one_is_bad(ac) -> None:
    rows = pd.DataFrame({"mass_kg": [30000.0, 60000.0, 30000.0],
                         "cas2_kt": [290.0, 290.0, 400.0]})
    summary = perfbox.fly_batch(ac, rows)
    assert list(summary["status"]) == ["ok", "failed", "failed"]
    assert "mass_kg" in summary.loc[1, "error"] and "cas2_kt" in summary.loc[2, "error"]
    assert summary.loc[0, "climb_time_s"] > 0


def test_headwind_lengthens_ground_distance_time(ac) -> None:
    profile = FlightProfile(cruise_alt_ft=33000.0, total_distance_km=600.0)
    calm = perfbox.fly(ac, profile, mass_kg=30000.0)
    head = perfbox.fly(ac, profile, mass_kg=30000.0, wind=Wind(tail_kt=-40.0))
    assert head.summary["time_s"] > calm.summary["time_s"]
    assert head.summary["fuel_kg"] > calm.summary["fuel_kg"]


def test_a_flights_summary_frame_has_a_dtype_per_column(ac) -> None:
    r = perfbox.fly(ac, FlightProfile(cruise_distance_km=50.0), mass_kg=30000.0)
    frame = r.summary_frame
    batch = perfbox.fly_batch(ac, pd.DataFrame({"mass_kg": [30000.0],
                                                "cruise_distance_km": [50.0]}))
    assert list(frame.columns) == list(batch.columns)
    numeric = [c for c in frame.columns if c not in ("status", "error")]
    assert all(frame[c].dtype == np.float64 for c in numeric)
    pd.testing.assert_frame_equal(frame, batch.reset_index(drop=True), check_dtype=False)
