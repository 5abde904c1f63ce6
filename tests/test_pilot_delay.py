"""Pilot response delay on arrival (perfbox.flight.delay).

References from outside the code under test: the closed form of a held speed (a
level hold of τ at ground speed GS covers GS·τ) and scipy's solve_ivp of the same
trim equations (perfbox.flight.verify, LSODA at rtol 1e-8, its own error below
1e-7 relative: test_verify.py). Each tolerance is given beside its number.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox import atmosphere as atm
from perfbox.errors import EnvelopeError
from perfbox.flight.delay import DELAY_COLUMNS, delay_figures, fly_delayed_arrival
from perfbox.flight.legs import Legs
from perfbox.flight.prepare import flight_model, step_options
from perfbox.flight.profile import FlightProfile, FlightResult
from perfbox.flight.state import Scenarios
from perfbox.flight.verify import reference_accel, reference_cruise
from perfbox.trim import twist as strat
from perfbox.units import FT, KT, NMI

PROFILE = FlightProfile(total_distance_km=700.0, destination_elevation_ft=0.0)
FIGURES = [c for c in DELAY_COLUMNS if c not in ("delay_status", "delay_error")]
ENV = {"isa_dev_K": 10.0, "wind_tail_kt": -20.0, "wind_gradient_kt_per_ft": 0.001}
REFERENCE_RTOL = 1e-8


@pytest.fixture(scope="module")
def ac() -> Any:
    return perfbox.load_aircraft("crj700")


@pytest.fixture(scope="module")
def plan(ac: Any) -> FlightResult:
    r = perfbox.fly(ac, PROFILE, mass_kg=30000.0)
    assert r.ok, r.summary["error"]
    return r


def _segment(history: pd.DataFrame, label: str) -> tuple[pd.Series, pd.Series]:
    """The first row of a history's run of ``label`` and the row after its last."""
    rows = np.flatnonzero(history["segment"].to_numpy() == label)
    return history.iloc[rows[0]], history.iloc[min(rows[-1] + 1, len(history) - 1)]


def test_zero_delay_reproduces_the_plan(ac: Any, plan: FlightResult) -> None:
    # τ = 0: every figure is exactly zero (the delayed and the undelayed forward flights
    # are one computation), and the forward flight ends where the backward plan does:
    # the same laws at the same steps, forwards and backwards, differ by the second-order
    # quadratures' error terms (measured 2e-6 relative in time, distance and fuel;
    # tolerance 1e-4, well inside the 0.1 % each keeps of solve_ivp, test_descent.py)
    d = fly_delayed_arrival(ac, plan, 0.0)
    assert d.summary["delay_status"] == "ok", d.summary["delay_error"]
    for name in FIGURES:
        value = d.summary[name]
        assert np.isnan(value) or value == 0.0, (name, value)
    assert np.isnan(d.summary["delay_overshoot_tod_nm"])  # FL350: no deceleration at the TOD
    h = plan.history
    start, _ = _segment(h, "decel_10k")
    end = h.iloc[-1]
    ref = d.reference.iloc[-1]
    assert d.reference["t_s"].iloc[0] == start.t_s
    for col, planned in (("t_s", end.t_s), ("distance_km", end.distance_km),
                         ("mass_kg", end.mass_kg)):
        flown = ref[col] - d.reference[col].iloc[0]
        stretch = planned - start[col]
        assert abs(flown / stretch - 1.0) < 1e-4, (col, flown, stretch)
    # the configuration the forward flight ends in is the plan's landing one
    assert ref.flap_deg == 45.0 and bool(ref.gear_down)
    # a batch with pilot_delay_s = 0 leaves every column of today's summary bit for bit
    frame = pd.DataFrame({"mass_kg": [30000.0, 29000.0], "total_distance_km": 700.0,
                          "destination_elevation_ft": 0.0})
    base = perfbox.fly_batch(ac, frame)
    zero = perfbox.fly_batch(ac, frame.assign(pilot_delay_s=0.0))
    pd.testing.assert_frame_equal(zero[base.columns], base, check_exact=True)
    assert (zero["delay_time_s"] == 0.0).all() and (zero["delay_status"] == "ok").all()
    assert not set(DELAY_COLUMNS) & set(base.columns)


def _one_deceleration(ac: Any, tau: float) -> tuple[dict[str, Any], Any, dict[str, float]]:
    """A level idle deceleration from 290 to 250 KCAS at 10,000 ft (ISA+10, a tailwind of
    −10 kt there) flown with its start ``tau`` late, against the same undelayed."""
    model = flight_model(ac)
    h0, m0 = 10000.0 * FT, 28770.0
    legs = Legs.empty(1)
    leg = legs.values["decel_10k"]
    mach0 = float(atm.cas_to_mach(290.0 * KT, h0, isa_dev=ENV["isa_dev_K"]))
    for key, value in (("t0", 0.0), ("x0", 0.0), ("m0", m0), ("h0", h0), ("cas0", 290.0 * KT),
                       ("mach0", mach0), ("h1", h0), ("cas1", 250.0 * KT), ("t1", 1.0),
                       ("gamma0", 0.0)):
        leg[key][0] = value
    scen = Scenarios(isa_dev=np.array([ENV["isa_dev_K"]]), cg_pct_mac=np.array([25.0]),
                     wind_tail_kt=np.array([ENV["wind_tail_kt"]]),
                     wind_gradient_kt_per_ft=np.array([ENV["wind_gradient_kt_per_ft"]]),
                     wind_cross_kt=np.zeros(1), strategy=np.array([strat.FIXED_CODE]),
                     cost_index_kg_min=np.zeros(1))
    steps = replace(step_options("trapezoidal", 1000.0, 2.0, 25.0, 300.0),
                    altitude_nodes=model.nodes.altitude_nodes)
    out, flight = delay_figures(model.nodes, scen, np.zeros(1, np.intp), legs,
                                np.array([tau]), steps, None)
    tail_kt = ENV["wind_tail_kt"] + ENV["wind_gradient_kt_per_ft"] * 10000.0
    tas = float(atm.cas_to_tas(290.0 * KT, h0, isa_dev=ENV["isa_dev_K"]))
    return out, flight, {"gs": tas + tail_kt * KT, "mach": mach0, "tail_kt": tail_kt,
                         "m0": m0}


@pytest.mark.parametrize("tau", [3.0, 20.0])
def test_level_deceleration_held_ends_gs_tau_further(ac: Any, tau: float) -> None:
    # closed form: held τ at V, the deceleration starts GS·τ further along (GS = V + W,
    # level, the wind constant at one altitude) and then runs as the undelayed one, but
    # lighter by the hold's fuel Δm. The deceleration's distance D changes with the mass
    # by less than D·Δm/m (d ln D / d ln m ≈ 0.6 here: the inertia grows with m, the
    # induced drag that slows the aircraft with m² but is a small part of it), hence
    # the tolerance D·Δm/m
    out, flight, ref = _one_deceleration(ac, tau)
    assert out["delay_status"][0] == "ok", out["delay_error"][0]
    overshoot = out["delay_overshoot_10k_nm"][0] * NMI
    burnt = out["delay_fuel_kg"][0]
    decel = flight.x[1] - 0.0  # the undelayed deceleration's distance [m]
    assert abs(overshoot - ref["gs"] * tau) <= decel * burnt / ref["m0"], (
        overshoot, ref["gs"] * tau)
    assert 0.0 < burnt < 1.0 * tau  # the hold's fuel: under 1 kg/s at 10,000 ft
    # the time change is the hold's, the deceleration's own changing by Δm/m at most
    t_decel = flight.t[1]
    assert abs(out["delay_time_s"][0] - tau) <= t_decel * burnt / ref["m0"]


def test_delayed_deceleration_against_solve_ivp(ac: Any) -> None:
    # reference: solve_ivp of the hold (level at constant Mach over GS·τ, thrust the
    # unknown) then of the idle deceleration from the mass the hold leaves, less the
    # deceleration from the undelayed mass; time and fuel changes within 0.1 %
    tau = 20.0
    out, _, ref = _one_deceleration(ac, tau)
    common = {"isa_dev_K": ENV["isa_dev_K"], "wind_tail_kt": ENV["wind_tail_kt"],
              "wind_gradient_kt_per_ft": ENV["wind_gradient_kt_per_ft"],
              "rtol": REFERENCE_RTOL}
    hold = reference_cruise(ac, altitude_ft=10000.0, mach=ref["mach"], mass_kg=ref["m0"],
                            distance_km=ref["gs"] * tau / 1000.0,
                            isa_dev_K=ENV["isa_dev_K"], wind_tail_kt=ref["tail_kt"],
                            rtol=REFERENCE_RTOL)
    late = reference_accel(ac, altitude_ft=10000.0, cas_start_kt=290.0, cas_end_kt=250.0,
                           vs_fpm=0.0, rating="IDLE", mass_kg=ref["m0"] - hold.fuel_kg,
                           **common)
    on_time = reference_accel(ac, altitude_ft=10000.0, cas_start_kt=290.0, cas_end_kt=250.0,
                              vs_fpm=0.0, rating="IDLE", mass_kg=ref["m0"], **common)
    d_time = hold.time_s + late.time_s - on_time.time_s
    d_fuel = hold.fuel_kg + late.fuel_kg - on_time.fuel_kg
    d_dist = hold.distance_km + late.distance_km - on_time.distance_km
    assert abs(hold.time_s / tau - 1.0) < 1e-6  # the reference hold lasts τ
    assert abs(out["delay_time_s"][0] / d_time - 1.0) < 1e-3, (out["delay_time_s"], d_time)
    assert abs(out["delay_fuel_kg"][0] / d_fuel - 1.0) < 1e-3, (out["delay_fuel_kg"], d_fuel)
    assert abs(out["delay_distance_km"][0] / d_dist - 1.0) < 1e-3, (
        out["delay_distance_km"], d_dist)


def test_longer_delay_larger_overshoot_and_batch_equals_single(ac: Any,
                                                               plan: FlightResult) -> None:
    taus = [0.0, 2.0, 5.0, 10.0]
    frame = pd.DataFrame({"mass_kg": 30000.0, "total_distance_km": 700.0,
                          "destination_elevation_ft": 0.0, "pilot_delay_s": taus})
    batch = perfbox.fly_batch(ac, frame)
    assert (batch["delay_status"] == "ok").all(), batch["delay_error"].tolist()
    for name in ("delay_overshoot_10k_nm", "delay_overshoot_approach_nm", "delay_excess_10k_kt",
                 "delay_time_s", "delay_distance_km", "delay_fuel_kg"):
        values = batch[name].to_numpy()
        assert np.all(np.diff(values) > 0.0), (name, values)
    # the 10,000 ft deceleration's overshoot: GS·τ to the tolerance of the closed form
    # above (the hold's fuel over the mass, times the deceleration's distance: < 1e-3)
    start, end = _segment(plan.history, "decel_10k")
    gs = start.gs_kt * KT
    for tau, value in zip(taus[1:], batch["delay_overshoot_10k_nm"].iloc[1:], strict=True):
        assert abs(value * NMI / (gs * tau) - 1.0) < 1e-3, (tau, value)
    # batch equals single: the same figures from the single flight's history, to the
    # batch's own agreement with single flights (1e-9 relative; the plans agree to it)
    one = fly_delayed_arrival(ac, plan, 5.0).summary
    row = batch.iloc[2]
    for name in FIGURES:
        if np.isnan(one[name]):
            assert np.isnan(row[name]), name
            continue
        assert row[name] == pytest.approx(one[name], rel=1e-7, abs=1e-9), name
    # the delayed history: each deceleration begins with a hold of τ at the speed the
    # plan decelerates from, and the flaps come out after the plan has them
    hist = fly_delayed_arrival(ac, plan, 5.0).history
    holds = hist[hist["segment"] == "delay_hold"]
    first = holds[holds["altitude_ft"] == 10000.0]
    assert first["t_s"].iloc[-1] - first["t_s"].iloc[0] == pytest.approx(5.0, abs=1e-9)
    assert np.allclose(first["cas_kt"], 290.0)
    planned_flap1 = float(plan.history.loc[plan.history["flap_deg"] >= 1.0, "cas_kt"].max())
    delayed_flap1 = float(hist.loc[hist["flap_deg"] >= 1.0, "cas_kt"].max())
    assert delayed_flap1 < planned_flap1 - 1.0


def test_bad_delay_is_refused(ac: Any, plan: FlightResult) -> None:
    for bad in (-1.0, float("nan"), float("inf"), 121.0):
        with pytest.raises(EnvelopeError, match="pilot_delay_s"):
            fly_delayed_arrival(ac, plan, bad)
        with pytest.raises(EnvelopeError, match="pilot_delay_s"):
            perfbox.fly(ac, PROFILE, mass_kg=30000.0, pilot_delay_s=bad)
    with pytest.raises(EnvelopeError, match="pilot_delay_s"):
        fly_delayed_arrival(ac, plan, "soon")
    climb_only = perfbox.fly(ac, FlightProfile(total_distance_km=700.0), mass_kg=30000.0)
    with pytest.raises(EnvelopeError, match="deceleration"):
        fly_delayed_arrival(ac, climb_only, 5.0)
    with pytest.raises(EnvelopeError, match="linear Wind"):
        fly_delayed_arrival(ac, plan, 5.0, wind="strong")


def test_failed_scenario_leaves_the_others(ac: Any) -> None:
    # a bad delay fails its scenario, naming it; a delay the final is too short for (the
    # landing flaps due after the threshold) fails the delayed arrival, saying so; the
    # other scenarios' figures are those of a batch without them
    profile = {"mass_kg": 30000.0, "total_distance_km": 700.0, "destination_elevation_ft": 0.0,
               "approach_alt_agl_ft": 800.0}
    frame = pd.DataFrame([{**profile, "pilot_delay_s": t} for t in (5.0, -3.0, 100.0, 10.0)])
    out = perfbox.fly_batch(ac, frame)
    assert out["status"].tolist() == ["ok", "failed", "ok", "ok"]
    assert "pilot_delay_s = -3 s" in out.loc[1, "error"]
    assert out.loc[2, "delay_status"] == "failed"
    assert "after the threshold" in out.loc[2, "delay_error"]
    assert np.isnan(out.loc[2, "delay_time_s"])
    alone = perfbox.fly_batch(ac, frame.iloc[[0, 3]])
    for name in FIGURES:
        a, b = out.loc[[0, 3], name].to_numpy(), alone[name].to_numpy()
        assert np.allclose(a, b, rtol=1e-7, atol=1e-9, equal_nan=True), name


ROUTE = """ident,lat,lon,alt_constraint,speed_kt,elevation_ft
CYUL,N45°27.80,W73°45.90,,,
SLK,N44°23.07,W74°12.27,,,
RKA,N42°27.48,W75°14.35,,,
LVZ,N41°16.37,W75°41.37,,,
{fix}
KDCA,N38°51.13,W77°02.26,,,15
"""


def test_delay_makes_a_speed_limit_unmet(ac: Any, tmp_path: Any) -> None:
    # a 250 kt limit 0.5 km past where the plan reaches 250 kt below 10,000 ft: the plan
    # meets it; a delay whose overshoot is longer (GS·τ > 0.5 km) misses it, named; a
    # shorter one does not
    from perfbox.flight.route import Route

    def route(fix: str) -> Route:
        path = tmp_path / "arrival.csv"
        path.write_text(ROUTE.format(fix=fix).replace("\n\n", "\n"), encoding="utf-8")
        return Route.from_csv(path)

    base = route("")
    plan = perfbox.fly(ac, FlightProfile(), mass_kg=30000.0, route=base)
    assert plan.ok, plan.summary["error"]
    _, end = _segment(plan.history, "decel_10k")
    lat, lon = base.position_at(np.array([end.distance_km + 0.5]))
    limited = route(f"TESTB,{float(lat[0])!r},{float(lon[0])!r},,250,")
    plan = perfbox.fly(ac, FlightProfile(), mass_kg=30000.0, route=limited)
    assert plan.ok, plan.summary["error"]
    late = fly_delayed_arrival(ac, plan, 10.0, route=limited).summary
    assert late["delay_status"] == "constraint"
    assert "TESTB" in late["delay_error"] and "CAS" in late["delay_error"]
    assert late["delay_overshoot_10k_nm"] * NMI > 500.0
    soon = fly_delayed_arrival(ac, plan, 0.5, route=limited).summary
    assert soon["delay_status"] == "ok", soon["delay_error"]
    # the same from a batch along the route
    batch = perfbox.fly_batch(ac, pd.DataFrame({"mass_kg": [30000.0, 30000.0],
                                                "pilot_delay_s": [10.0, 0.5]}),
                              route=limited)
    assert batch["delay_status"].tolist() == ["constraint", "ok"]
    assert batch.loc[0, "delay_time_s"] == pytest.approx(late["delay_time_s"], rel=1e-7)


def test_study_samples_the_delay(ac: Any, tmp_path: Any) -> None:
    # a study field like any other: drawn from its distribution, flown, and its figures
    # stored with the runs, equal to fly_batch's on the same scenarios
    import shutil

    from perfbox.flight.profile import fly_batch
    from perfbox.studies.flights import flight_frame, flight_options
    from perfbox.studies.run import expand_runs, load_study, run_study, sample_scenarios

    root = __import__("pathlib").Path(__file__).resolve().parents[1] / "studies"
    shutil.copytree(root / "routes", tmp_path / "routes")
    text = (root / "cyul_kdca_arrival.toml").read_text(encoding="utf-8")
    text = text.replace('strategies = ["fixed", "min_fuel", "max_distance"]',
                        'strategies = ["fixed", "max_distance"]')
    text = text.replace("[scenario]\n", '[scenario]\npilot_delay_s = {distribution = '
                        '"uniform", low = 1, high = 8}\n')
    path = tmp_path / "delayed.toml"
    path.write_text(text, encoding="utf-8")
    result = run_study(path, out=tmp_path / "out", max_scenarios=2, aircraft=ac)
    res = result.results
    assert (res["status"] == "ok").all(), res["error"].tolist()
    assert res["pilot_delay_s"].between(1.0, 8.0).all()
    assert (res["delay_status"] == "ok").all(), res["delay_error"].tolist()
    assert (res["delay_time_s"] > 0.0).all()
    study = load_study(path, aircraft=ac)
    runs = expand_runs(study, sample_scenarios(study).iloc[:2])
    direct = fly_batch(ac, flight_frame(runs), **flight_options(study))
    for name in FIGURES:
        np.testing.assert_allclose(res[name].to_numpy(float), direct[name].to_numpy(float),
                                   rtol=1e-12, equal_nan=True)
    # the report's table: each strategy's mean ± std over its runs, as the results give it
    from perfbox.studies.report import format_mean_std

    table = result.delay
    assert list(table.index) == ["fixed", "max_distance"]
    for strategy in table.index:
        x = res.loc[res["strategy"] == strategy, "delay_time_s"].to_numpy(float)
        assert table.loc[strategy, "n"] == str(x.size)
        assert table.loc[strategy, "time [s]"] == format_mean_std(x.mean(), x.std(ddof=1))
        assert table.loc[strategy, "not flown delayed [%]"] == "0"
    assert "## Pilot response delay" in (tmp_path / "out" / "report.md").read_text("utf-8")


def test_max_distance_batch_equals_single(ac: Any) -> None:
    # the descent's strategy is the plan's (max_distance: the longest glide's twist in
    # the idle descents) in the batch and in the single flight alike (1e-7 relative:
    # the batch's own agreement with single flights)
    plan = perfbox.fly(ac, PROFILE, mass_kg=30000.0, strategy="max_distance")
    one = fly_delayed_arrival(ac, plan, 5.0, strategy="max_distance").summary
    fixed = fly_delayed_arrival(ac, plan, 5.0).summary
    batch = perfbox.fly_batch(ac, pd.DataFrame({"mass_kg": [30000.0], "total_distance_km": 700.0,
                                                "destination_elevation_ft": 0.0,
                                                "pilot_delay_s": 5.0}),
                              strategy="max_distance").iloc[0]
    for name in FIGURES:
        if not np.isnan(one[name]):
            assert batch[name] == pytest.approx(one[name], rel=1e-7, abs=1e-9), name
    assert fixed["delay_distance_km"] != one["delay_distance_km"]
    with pytest.raises(EnvelopeError, match="strategy"):
        fly_delayed_arrival(ac, plan, 5.0, strategy="fastest")
