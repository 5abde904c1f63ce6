"""Tests of perfbox.studies.sampling and perfbox.studies (study files, sampling, runs, resume).

The runs use a small closed-form flight function (``FakeFlight``) in place of
``perfbox.fly_batch``: its time, distance and fuel are explicit formulas of the
inputs with fixed factors per strategy, so every difference a study reports has a
known value. One end-to-end test uses the real engine through the CLI.
"""

from __future__ import annotations

import base64
import copy
import itertools
import textwrap
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from perfbox.aircraft.envelope import OperatingEnvelope
from perfbox.errors import StudyError, TrimError
from perfbox.resources import data_dir
from perfbox.studies.run import FLIGHT_OUTPUTS, expand_runs, load_study, run_study, sample_scenarios
from perfbox.studies.sampling import FLIGHT_FIELDS
from perfbox.units import KT, LB

# Strategy factors of the fake flight: climb time, climb distance per time, fuel.
TIME = {"fixed": 1.0, "min_time": 0.98, "max_distance": 1.0, "min_fuel": 1.0, "min_cost": 0.99}
DIST = {"fixed": 1.0, "min_time": 0.99, "max_distance": 1.02, "min_fuel": 1.0, "min_cost": 1.0}
FUEL = {"fixed": 1.0, "min_time": 0.985, "max_distance": 1.01, "min_fuel": 0.97,
        "min_cost": 0.98}
HOT_K = 25.0  # ISA deviation at which the fake reports status "failed"
RAISING_CG = 33.0  # CG at which the fake raises (a whole chunk call fails)

HISTORY_COLUMNS = ("t_s, distance_km, altitude_ft, cas_kt, tas_kt, mach, gs_kt, mass_kg, "
                   "fuel_kg, alpha_deg, dstab_deg, gamma_deg, thrust_N, n1_pct, "
                   "fuel_flow_kgps, roc_fpm, twist_deg, segment").split(", ")


class FakeFlight:
    """A deterministic stand-in for ``perfbox.fly_batch`` (architecture.md §6)."""

    def __init__(self, *, interrupt_after: int | None = None) -> None:
        self.calls = 0
        self.interrupt_after = interrupt_after
        self.options: list[dict] = []

    def __call__(self, aircraft, scenarios, *, integrator="euler", climb_step_ft=1000.0,
                 accel_step_s=2.0, cruise_step_nmi=25.0, histories=False):
        if self.interrupt_after is not None and self.calls >= self.interrupt_after:
            raise KeyboardInterrupt
        self.calls += 1
        self.options.append({"integrator": integrator, "climb_step_ft": climb_step_ft,
                             "accel_step_s": accel_step_s, "cruise_step_nmi": cruise_step_nmi,
                             "columns": list(scenarios.columns)})
        n = len(scenarios)

        def get(name, default):
            return (scenarios[name].to_numpy(float) if name in scenarios
                    else np.full(n, default))

        if (get("cg_pct_mac", 25.0) == RAISING_CG).any():
            raise TrimError("fake trim did not converge at cg_pct_mac = 33")
        strategy = scenarios["strategy"].to_numpy(str)
        f_t, f_d, f_f = (np.array([table[s] for s in strategy]) for table in (TIME, DIST, FUEL))
        mass = scenarios["mass_kg"].to_numpy(float)
        cas = get("cas2_kt", 290.0)
        roc_fpm = 2500.0 * (30000.0 / mass) * (290.0 / cas)
        climb_t = (get("cruise_alt_ft", 35000.0) - get("start_alt_ft", 5000.0)) / roc_fpm * 60
        climb_t = climb_t * f_t
        climb_d = climb_t * cas * KT / 1000.0 * f_d
        climb_f = climb_t * 0.6 * f_f
        total = get("total_distance_km", np.nan)
        cruise_d = np.where(np.isnan(total), get("cruise_distance_km", 0.0), total - climb_d)
        cruise_t = cruise_d * 1000.0 / (get("mach", 0.77) * 295.0)
        cruise_f = cruise_t * 0.35 * mass / 30000.0 * f_f
        hot = get("isa_dev_K", 0.0) >= HOT_K
        out = pd.DataFrame({
            "climb_time_s": climb_t, "climb_distance_km": climb_d, "climb_fuel_kg": climb_f,
            "cruise_time_s": cruise_t, "cruise_distance_km": cruise_d,
            "cruise_fuel_kg": cruise_f, "time_s": climb_t + cruise_t,
            "distance_km": climb_d + cruise_d, "fuel_kg": climb_f + cruise_f,
            "crossover_alt_ft": np.full(n, 30000.0),
            "toc_alt_ft": get("cruise_alt_ft", 35000.0), "toc_distance_km": climb_d,
            "final_mass_kg": mass - climb_f - cruise_f}, index=scenarios.index)
        out.loc[hot, :] = np.nan
        out["status"] = np.where(hot, "failed", "ok")
        out["error"] = np.where(hot, "fake: too hot for the engine tables", "")
        if not histories:
            return out
        nodes = np.linspace(0.0, 1.0, 6)
        hist = {}
        for idx, row in out.iterrows():
            frame = pd.DataFrame({name: nodes for name in HISTORY_COLUMNS})
            frame["distance_km"] = nodes * row["climb_distance_km"]
            frame["altitude_ft"] = 5000.0 + nodes * 30000.0
            frame["twist_deg"] = -2.67 + 5.0 * nodes * (scenarios.at[idx, "strategy"] != "fixed")
            frame["segment"] = "climb_cas"
            hist[idx] = frame
        # one long frame indexed by (scenario, node), as fly_batch returns
        return out, pd.concat(hist, names=["scenario", "node"])


ENVELOPE = OperatingEnvelope(mass_min_kg=19051.0, mass_max_kg=34019.0, cg_min_pct_mac=10.0,
                             cg_max_pct_mac=35.0, vmo_kt=335.0, mmo=0.85, altitude_min_ft=0.0,
                             altitude_max_ft=41000.0, isa_dev_min_K=-30.0, isa_dev_max_K=30.0,
                             source="the fake envelope")
AIRCRAFT = SimpleNamespace(name="fake", envelope=ENVELOPE)


def small_study(**study_keys) -> dict:
    """14 climb scenarios (2 grid altitudes × 7 draws), 5 chunks of 3 scenarios."""
    raw = {
        "study": {"name": "small", "kind": "climb", "seed": 3, "n_scenarios": 7,
                  "strategies": ["fixed", "min_time", "max_distance"], "reference": "fixed"},
        "run": {"chunk_size": 3},
        "report": {"dpi": 30},
        "scenario": {
            "start_alt_ft": 5000,
            "cas2_kt": {"distribution": "uniform", "low": 260, "high": 320},
            "cruise_alt_ft": [31000, 35000],
            "mach": 0.77,
            "mass_kg": {"distribution": "uniform", "low": 28000, "high": 33000},
        },
    }
    raw["study"].update(study_keys)
    return raw


def run(raw, **kwargs):
    kwargs.setdefault("fly_batch", FakeFlight())
    return run_study(raw, aircraft=AIRCRAFT, **kwargs)


# ------------------------------------------------------------------------ study files

def test_shipped_studies_load_with_their_sizes():
    folder = data_dir("studies")
    sizes = {"winglet_climb_50": (50, 3, "climb"), "cruise_grid": (4 * 6 * 3, 2, "cruise"),
             "climb_cruise_900km": (20, 5, "climb_cruise"),
             "cyul_kdca_cost": (30, 3, "climb_cruise")}
    for name, (n, n_strategies, kind) in sizes.items():
        study = load_study(folder / f"{name}.toml", aircraft=AIRCRAFT)
        assert (study.total_scenarios, len(study.strategies), study.kind.value) == (
            n, n_strategies, kind)
        assert study.reference == "fixed" and study.name == name


def test_winglet_climb_50_draws_inside_the_ranges_of_its_file():
    study = load_study(data_dir("studies") / "winglet_climb_50.toml", aircraft=AIRCRAFT)
    frame = sample_scenarios(study)
    for column, low, high in (("cas2_kt", 260, 320), ("cruise_alt_ft", 30000, 35000),
                              ("mach", 0.72, 0.78), ("mass_kg", 28000, 33000)):
        assert frame[column].between(low, high).all()
        assert frame[column].nunique() == 50  # drawn per scenario
    assert (frame["start_alt_ft"] == 5000).all() and (frame["cruise_distance_km"] == 0).all()


def test_cruise_grid_is_the_full_cartesian_product_once():
    study = load_study(data_dir("studies") / "cruise_grid.toml", aircraft=AIRCRAFT)
    frame = sample_scenarios(study)
    expected = set(itertools.product([50000.0, 60000.0, 70000.0],
                                     [30000.0 + 1000.0 * k for k in range(6)],
                                     [0.72, 0.74, 0.76, 0.78]))
    got = list(zip(frame["mass_lb"], frame["cruise_alt_ft"], frame["mach"], strict=True))
    assert len(got) == len(expected) == 72 and set(got) == expected
    np.testing.assert_allclose(frame["mass_kg"], frame["mass_lb"] * 0.45359237, rtol=1e-15)


def test_same_seed_same_scenarios_other_seed_others():
    a = sample_scenarios(load_study(small_study(), aircraft=AIRCRAFT))
    b = sample_scenarios(load_study(small_study(), aircraft=AIRCRAFT))
    c = sample_scenarios(load_study(small_study(seed=4), aircraft=AIRCRAFT))
    pd.testing.assert_frame_equal(a, b)
    assert not np.allclose(a["mass_kg"], c["mass_kg"])


def test_field_order_in_the_file_does_not_change_the_draws():
    raw = small_study()
    reordered = copy.deepcopy(raw)
    reordered["scenario"] = dict(reversed(list(raw["scenario"].items())))
    a = sample_scenarios(load_study(raw, aircraft=AIRCRAFT))
    b = sample_scenarios(load_study(reordered, aircraft=AIRCRAFT))
    pd.testing.assert_frame_equal(a[sorted(a.columns)], b[sorted(b.columns)])


def _draws(spec, n=4000, seed=11):
    raw = small_study(n_scenarios=n, seed=seed)
    raw["scenario"] = {"mass_kg": 30000, "cruise_alt_ft": 35000, "isa_dev_K": spec}
    return sample_scenarios(load_study(raw, aircraft=AIRCRAFT))["isa_dev_K"].to_numpy()


def test_distributions_match_scipy():
    # Kolmogorov-Smirnov against scipy.stats; p > 1e-3 (fixed seed, so not flaky).
    x = _draws({"distribution": "uniform", "low": -10, "high": 20})
    assert x.min() >= -10 and x.max() < 20
    assert stats.kstest(x, stats.uniform(loc=-10, scale=30).cdf).pvalue > 1e-3
    x = _draws({"distribution": "normal", "mean": 2, "std": 6, "low": -5, "high": 12})
    assert x.min() >= -5 and x.max() <= 12
    reference = stats.truncnorm((-5 - 2) / 6, (12 - 2) / 6, loc=2, scale=6)
    assert stats.kstest(x, reference.cdf).pvalue > 1e-3
    x = _draws({"distribution": "normal", "mean": 0, "std": 4})
    assert stats.kstest(x, stats.norm(0, 4).cdf).pvalue > 1e-3
    # choice: chi-square of the counts against n p.
    x = _draws({"distribution": "choice", "values": [-10, 0, 15], "p": [0.2, 0.5, 0.3]})
    counts = np.array([(x == v).sum() for v in (-10, 0, 15)])
    assert counts.sum() == x.size
    assert stats.chisquare(counts, x.size * np.array([0.2, 0.5, 0.3])).pvalue > 1e-3


def test_max_scenarios_is_a_prefix_of_the_full_study():
    study = load_study(small_study(), aircraft=AIRCRAFT)
    pd.testing.assert_frame_equal(sample_scenarios(study, max_scenarios=5),
                                  sample_scenarios(study).iloc[:5])


def test_runs_are_scenarios_times_strategies():
    study = load_study(small_study(), aircraft=AIRCRAFT)
    runs = expand_runs(study, sample_scenarios(study))
    assert len(runs) == 14 * 3
    assert list(runs["strategy"][:3]) == ["fixed", "min_time", "max_distance"]
    assert (runs.groupby("scenario_id")["mass_kg"].nunique() == 1).all()


def _set(path, value):
    def mutate(raw):
        node = raw
        for key in path[:-1]:
            node = node.setdefault(key, {})
        node[path[-1]] = value
    return mutate


MALFORMED = [
    # (mutation, key the message must name, text the message must contain)
    (_set(("extra",), {}), "extra", "unknown key"),
    (_set(("study", "colour"), "blue"), "study.colour", "unknown key"),
    (_set(("scenario", "altitude_ft"), 3), "scenario.altitude_ft", "unknown key"),
    (_set(("run", "step"), 3), "run.step", "unknown key"),
    (_set(("study", "seed"), "42"), "study.seed", "'42'"),
    (_set(("study", "n_scenarios"), 2.5), "study.n_scenarios", "2.5"),
    (_set(("study", "kind"), "descent"), "study.kind", "'descent'"),
    (_set(("study", "strategies"), ["fixed", "fastest"]), "study.strategies[1]", "'fastest'"),
    (_set(("study", "strategies"), ["fixed", "fixed"]), "study.strategies[1]", "twice"),
    (_set(("study", "strategies"), ["fixed"]), "study.strategies", "at least one"),
    (_set(("study", "reference"), "min_fuel"), "study.reference", "'min_fuel'"),
    (_set(("scenario", "mass_kg", "high"), 36000), "scenario.mass_kg.high", "34019"),
    (_set(("scenario", "mass_kg"), 15000), "scenario.mass_kg", "19051"),
    (_set(("scenario", "cas2_kt", "distribution"), "gauss"),
     "scenario.cas2_kt.distribution", "'gauss'"),
    (_set(("scenario", "cas2_kt"), {"distribution": "uniform", "low": 260}),
     "scenario.cas2_kt.high", "missing"),
    (_set(("scenario", "cas2_kt", "low"), 330), "scenario.cas2_kt.high", "greater than"),
    (_set(("scenario", "cas2_kt", "mean"), 300), "scenario.cas2_kt.mean", "unknown key"),
    (_set(("scenario", "cas2_kt"), {"distribution": "uniform", "low": 260, "high": 340}),
     "scenario.cas2_kt.high", "335"),
    (_set(("scenario", "cas2_kt"), {"low": 260, "high": 300}), "scenario.cas2_kt",
     "'distribution'"),
    (_set(("scenario", "isa_dev_K"), {"distribution": "normal", "mean": 0, "std": -2}),
     "scenario.isa_dev_K.std", "-2"),
    (_set(("scenario", "isa_dev_K"), {"distribution": "normal", "mean": 0, "std": 20}),
     "scenario.isa_dev_K", "drawn value"),
    (_set(("scenario", "isa_dev_K"), 35), "scenario.isa_dev_K", "[-30, 30]"),
    (_set(("scenario", "cg_pct_mac"), {"distribution": "choice", "values": [20, 50]}),
     "scenario.cg_pct_mac.values[1]", "50"),
    (_set(("scenario", "cg_pct_mac"), {"distribution": "choice", "values": [20, 30],
                                       "p": [0.5, 0.6]}), "scenario.cg_pct_mac.p", "sum"),
    (_set(("scenario", "cruise_alt_ft"), {"start": 35000, "stop": 30000, "step": 1000}),
     "scenario.cruise_alt_ft.stop", "below start"),
    (_set(("scenario", "cruise_alt_ft"), {"start": 30000, "stop": 35000, "step": -1000}),
     "scenario.cruise_alt_ft.step", "-1000"),
    (_set(("scenario", "cruise_alt_ft"), [31000, 31000]), "scenario.cruise_alt_ft[1]",
     "repeats"),
    (_set(("scenario", "cruise_alt_ft"), [31000, 45000]), "scenario.cruise_alt_ft[1]",
     "41000"),
    (_set(("scenario", "mach"), 0), "scenario.mach", "(0, 0.85]"),
    (_set(("scenario", "mach"), True), "scenario.mach", "bool"),
    (_set(("scenario", "mach"), float("nan")), "scenario.mach", "finite"),
    (_set(("scenario", "mach"), "fast"), "scenario.mach", "'fast'"),
    (_set(("scenario", "cruise_distance_km"), 100), "scenario.cruise_distance_km", "'climb'"),
    (_set(("scenario", "mass_lb"), 60000), "scenario.mass_kg", "exactly one"),
    (_set(("run", "climb_step_ft"), -1000), "run.climb_step_ft", "-1000"),
    (_set(("run", "chunk_size"), 0), "run.chunk_size", "minimum 1"),
    (_set(("run", "integrator"), "rk4"), "run.integrator", "'rk4'"),
]


@pytest.mark.parametrize(("mutate", "key", "text"), MALFORMED,
                         ids=[f"{case[1]}-{i}" for i, case in enumerate(MALFORMED)])
def test_malformed_study_names_the_key(mutate, key, text):
    raw = small_study()
    mutate(raw)
    with pytest.raises(StudyError) as info:
        load_study(raw, aircraft=AIRCRAFT)
    message = str(info.value)
    assert message.startswith(f"{key}:") and text in message


def test_envelope_limits_come_from_the_aircraft():
    light = SimpleNamespace(name="light", envelope=replace(ENVELOPE, mass_max_kg=30000.0))
    with pytest.raises(StudyError, match=r"scenario\.mass_kg\.high: mass_kg = 33000 kg is "
                                         r"outside \[19051, 30000\] kg"):
        load_study(small_study(), aircraft=light)
    raw = small_study()
    raw["scenario"]["mass_kg"] = 74000 * LB  # in range once converted: given in kg
    load_study(raw, aircraft=AIRCRAFT)


def test_malformed_toml_and_missing_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[study\nname = 1\n")
    with pytest.raises(StudyError, match="bad.toml"):
        load_study(path, aircraft=AIRCRAFT)
    with pytest.raises(StudyError, match="not found"):
        load_study(tmp_path / "absent.toml", aircraft=AIRCRAFT)


# ------------------------------------------------------------------------------ runs

def test_run_writes_every_file_and_the_html_embeds_its_figures(tmp_path):
    result = run(small_study(), out=tmp_path)
    for name in ("results.csv", "summary.csv", "report.md", "report.html", "study.json",
                 *(f"{figure}.png" for figure in result.figures)):
        assert (tmp_path / name).stat().st_size > 0, name
    assert set(result.figures) == {"example_flight", "trajectories", "delta_pct_bars",
                                   "delta_distributions", "delta_boxes", "delta_inputs"}
    page = (tmp_path / "report.html").read_text()
    assert page.count("data:image/png;base64,") == len(result.figures)
    assert 'src="http' not in page and "<link" not in page  # self-contained
    first = page.split("data:image/png;base64,")[1].split('"')[0]
    assert base64.b64decode(first)[:8] == b"\x89PNG\r\n\x1a\n"
    markdown = (tmp_path / "report.md").read_text()
    for figure in result.figures:
        assert f"({figure}.png)" in markdown
    assert "Δt [s]" in markdown and "min_time (n=14)" in markdown
    assert not list(tmp_path.rglob("*.tmp"))
    results = pd.read_csv(tmp_path / "results.csv")
    assert len(results) == 14 * 3
    assert set(FLIGHT_OUTPUTS) <= set(results.columns)
    assert results.groupby("scenario_id")["strategy"].apply(list).map(tuple).nunique() == 1


def test_fly_batch_gets_the_contract_columns_and_the_run_options():
    fake = FakeFlight()
    raw = small_study()
    raw["run"].update({"integrator": "euler", "climb_step_ft": 500, "cruise_step_nmi": 10})
    run(raw, fly_batch=fake)
    for call in fake.options:
        assert (call["integrator"], call["climb_step_ft"], call["cruise_step_nmi"],
                call["accel_step_s"]) == ("euler", 500.0, 10.0, 2.0)
        assert set(call["columns"]) <= {*FLIGHT_FIELDS, "strategy"}
    assert fake.calls == 5  # five chunks, which also give the example histories


def test_same_seed_gives_an_identical_results_csv(tmp_path):
    run(small_study(), out=tmp_path / "a")
    run(small_study(), out=tmp_path / "b")
    run(small_study(seed=5), out=tmp_path / "c")
    a, b, c = ((tmp_path / d / "results.csv").read_bytes() for d in "abc")
    assert a == b and a != c


def test_differences_equal_the_closed_form_of_the_fake():
    results = run(small_study()).results
    for strategy in ("min_time", "max_distance"):
        part = results[results["strategy"] == strategy]
        t, d, f = TIME[strategy], TIME[strategy] * DIST[strategy], TIME[strategy] * FUEL[strategy]
        np.testing.assert_allclose(part["delta_time_pct"], 100 * (t - 1), atol=1e-9)
        np.testing.assert_allclose(part["delta_distance_pct"], 100 * (d - 1), atol=1e-9)
        np.testing.assert_allclose(part["delta_fuel_pct"], 100 * (f - 1), atol=1e-9)
        ref = results[results["strategy"] == "fixed"].set_index("scenario_id")
        np.testing.assert_allclose(
            part["delta_time_s"], (t - 1) * ref.loc[part["scenario_id"], "climb_time_s"],
            rtol=1e-12)


def test_summary_equals_pandas_on_results_csv(tmp_path):
    result = run(small_study(), out=tmp_path)
    results = pd.read_csv(tmp_path / "results.csv")
    summary = pd.read_csv(tmp_path / "summary.csv")
    assert list(summary["quantity"][:6]) == ["Δt [s]", "Δt [%]", "Δd [km]", "Δd [%]",
                                             "Δfuel [kg]", "Δfuel [%]"]
    assert set(summary["strategy"]) == {"min_time", "max_distance"}
    for row in summary.itertuples():
        x = results.loc[results["strategy"] == row.strategy, row.column].dropna()
        assert row.n == len(x) == 14
        np.testing.assert_allclose(
            [row.mean, row.std, row.min, row.max, row.p2_5, row.p97_5],
            [x.mean(), x.std(), x.min(), x.max(), x.quantile(0.025), x.quantile(0.975)],
            rtol=1e-12, atol=1e-12)
    cell = result.summary_table().loc["Δt [s]", "min_time (n=14)"]
    mean, std = (float(v) for v in cell.split(" ± "))
    row = summary[(summary["strategy"] == "min_time") & (summary["quantity"] == "Δt [s]")]
    assert mean == pytest.approx(row["mean"].item(), abs=abs(row["std"].item()))
    assert std == pytest.approx(row["std"].item(), rel=0.1)


def test_failing_scenarios_are_reported_and_the_others_complete(tmp_path):
    raw = small_study(n_scenarios=3)
    raw["scenario"].pop("cruise_alt_ft")
    raw["scenario"]["isa_dev_K"] = [0, HOT_K]
    raw["scenario"]["cg_pct_mac"] = [25, RAISING_CG]
    result = run(raw, out=tmp_path)  # 2 × 2 grid × 3 draws = 12 scenarios
    results = result.results
    good = (results["isa_dev_K"] == 0) & (results["cg_pct_mac"] == 25)
    assert (results.loc[good, "status"] == "ok").all() and good.sum() == 3 * 3
    assert (results.loc[~good, "status"] == "failed").all()
    assert len(result.failures) == 9 * 3
    raised = result.failures.merge(results, on=["scenario_id", "strategy", "status", "error"])
    assert raised.loc[raised["cg_pct_mac"] == RAISING_CG, "error"].str.startswith(
        "TrimError: fake trim").all()
    assert (raised.loc[(raised["cg_pct_mac"] == 25), "error"]
            == "fake: too hot for the engine tables").all()
    assert (result.summary["n"] == 3).all()
    assert results.loc[good, "climb_time_s"].notna().all()
    markdown = (tmp_path / "report.md").read_text()
    assert "TrimError: fake trim" in markdown and "too hot" in markdown


def test_a_raising_run_is_isolated_by_halving_the_chunk():
    raw = small_study(n_scenarios=10)
    raw["run"]["chunk_size"] = 10
    raw["scenario"].pop("cruise_alt_ft")
    raw["scenario"]["cg_pct_mac"] = {"distribution": "choice", "values": [25, RAISING_CG],
                                     "p": [0.95, 0.05]}
    fake = FakeFlight()
    result = run(raw, fly_batch=fake)
    raising = result.results["cg_pct_mac"] == RAISING_CG
    assert raising.sum() == 3  # scenario 5 (seed 3) × three strategies
    assert (result.results.loc[~raising, "status"] == "ok").all()
    assert result.results.loc[raising, "error"].str.startswith("TrimError").all()
    # halving: every level splits only the parts that hold the raising runs; a
    # one-by-one retry would take 1 + 30 calls (plus the histories call)
    assert fake.calls <= 1 + 2 * 2 * int(np.ceil(np.log2(30))) + 1


def test_an_interrupted_run_resumes_to_the_same_results(tmp_path):
    run(small_study(), out=tmp_path / "whole")
    with pytest.raises(KeyboardInterrupt):
        run(small_study(), out=tmp_path / "cut", fly_batch=FakeFlight(interrupt_after=2))
    assert len(list((tmp_path / "cut" / "chunks").glob("scenarios_*"))) == 2
    assert not (tmp_path / "cut" / "results.csv").exists()
    resumed = FakeFlight()
    run(small_study(), out=tmp_path / "cut", fly_batch=resumed)
    assert resumed.calls == 3 + 1  # the three missing chunks and the histories
    for name in ("results.csv", "summary.csv"):
        assert ((tmp_path / "cut" / name).read_bytes()
                == (tmp_path / "whole" / name).read_bytes())
    again = FakeFlight()
    run(small_study(), out=tmp_path / "cut", fly_batch=again)
    assert again.calls == 0  # everything, histories included, read back


def test_a_resumed_complete_study_reads_its_figures_back_instead_of_drawing(tmp_path,
                                                                            monkeypatch):
    """The second run of a complete directory draws no figure; the PNGs and reports are
    byte-identical; a forced run (new inputs) draws them all again."""
    from perfbox.plots import figures as plot_figures

    drawn = []
    real = plot_figures.figure_to_png

    def counting(fig, **kw):
        drawn.append(fig)
        return real(fig, **kw)

    monkeypatch.setattr(plot_figures, "figure_to_png", counting)
    first = run(small_study(), out=tmp_path)
    n_figures = len(first.figures)
    assert len(drawn) == n_figures > 0
    before = {p.name: p.read_bytes() for p in tmp_path.glob("*.png")}
    html = (tmp_path / "report.html").read_bytes()
    again = run(small_study(), out=tmp_path)
    assert len(drawn) == n_figures  # nothing drawn again
    assert "made []" in repr(again.figures)  # nor made
    assert {p.name: p.read_bytes() for p in tmp_path.glob("*.png")} == before
    assert (tmp_path / "report.html").read_bytes() == html
    (tmp_path / "delta_boxes.png").write_bytes(b"not a png")  # a damaged file is redrawn
    run(small_study(), out=tmp_path)
    assert len(drawn) == n_figures + 1
    assert (tmp_path / "delta_boxes.png").read_bytes() == before["delta_boxes.png"]
    run(small_study(seed=9), out=tmp_path, force=True)
    assert len(drawn) == 2 * n_figures + 1


def test_a_study_flown_here_keeps_its_chunks_histories_for_the_figures():
    """Flown in this process, the chunks' own flights give the example histories: the
    example scenarios are not flown a second time (one fly_batch call per chunk)."""
    fly = FakeFlight()
    result = run(small_study(), fly_batch=fly)
    assert fly.calls == -(-result.n_scenarios // 3)  # chunks of 3 scenarios
    ok = result.results.groupby("scenario_id")["status"].agg(lambda s: (s == "ok").all())
    assert result.histories["scenario_id"].nunique() == min(int(ok.sum()), 30)
    assert set(result.histories["strategy"]) == set(result.study.strategies)


def test_a_study_on_the_pool_has_its_workers_send_the_example_histories_back():
    """On two workers the chunks' own flights give the example histories too: this
    process flies nothing (its flight function is never called), and the histories
    are those a run in this process keeps."""
    fly = FakeFlight()
    result = run(small_study(), fly_batch=fly, workers=2)
    assert fly.calls == 0
    here = run(small_study(), fly_batch=FakeFlight())
    pd.testing.assert_frame_equal(result.histories, here.histories)
    assert result.histories.attrs["example"] == here.histories.attrs["example"]


def test_a_study_of_one_chunk_flies_in_this_process_whatever_the_workers():
    """With every scenario in one chunk a pool would only start workers: the chunk is flown
    here (the flight function sees this process's id) with the same results."""
    import os

    class Here(FakeFlight):
        pids: list = []

        def __call__(self, aircraft, scenarios, **options):
            self.pids.append(os.getpid())
            return super().__call__(aircraft, scenarios, **options)

    one_chunk = small_study()
    one_chunk["run"]["chunk_size"] = 100
    here = Here()
    pooled = run(one_chunk, workers=2, fly_batch=here)
    assert here.pids and set(here.pids) == {os.getpid()}
    pd.testing.assert_frame_equal(pooled.results, run(one_chunk, workers=1).results)


def test_a_changed_study_is_refused_unless_forced(tmp_path):
    run(small_study(), out=tmp_path)
    with pytest.raises(StudyError, match="different study definition"):
        run(small_study(seed=9), out=tmp_path)
    fake = FakeFlight()
    run(small_study(seed=9), out=tmp_path, force=True, fly_batch=fake)
    assert fake.calls == 5  # every chunk again (the example histories among them)
    run(small_study(seed=9), out=tmp_path / "x")
    assert ((tmp_path / "results.csv").read_bytes()
            == (tmp_path / "x" / "results.csv").read_bytes())
    # The description and report options change no flight: no refusal.
    run(small_study(seed=9, description="another text"), out=tmp_path)


def test_max_scenarios_runs_the_first_scenarios_and_reuses_chunks(tmp_path):
    full = run(small_study(), out=tmp_path).results
    fake = FakeFlight()
    part = run(small_study(), out=tmp_path, max_scenarios=4, fly_batch=fake).results
    assert fake.calls == 0  # chunk 3-6 sliced from the stored full chunk
    assert sorted(part["scenario_id"].unique()) == [0, 1, 2, 3]
    pd.testing.assert_frame_equal(part, full[full["scenario_id"] < 4].reset_index(drop=True))


def test_progress_is_reported_per_chunk():
    calls = []
    run(small_study(), progress=lambda done, total: calls.append((done, total)))
    assert calls == [(0, 42), (9, 42), (18, 42), (27, 42), (36, 42), (42, 42)]


def test_cruise_study_compares_fuel_per_distance(tmp_path):
    raw = {"study": {"kind": "cruise", "strategies": ["fixed", "min_fuel"]},
           "report": {"dpi": 30},
           "scenario": {"cruise_distance_km": 100, "mass_lb": [50000, 70000],
                        "cruise_alt_ft": {"start": 30000, "stop": 35000, "step": 2500},
                        "mach": [0.72, 0.78]}}
    result = run(raw, out=tmp_path)
    fuel = result.results[result.results["strategy"] == "min_fuel"]
    np.testing.assert_allclose(fuel["delta_fuel_rate_pct"], 100 * (FUEL["min_fuel"] - 1),
                               atol=1e-9)
    np.testing.assert_allclose(fuel["cruise_fuel_kg_per_km"],
                               fuel["cruise_fuel_kg"] / fuel["cruise_distance_km"])
    assert "cruise_fuel_map" in result.figures
    axes = result.figures["cruise_fuel_map"].axes
    assert len(axes) == 2 and all(len(ax.lines) == 2 for ax in axes)  # 2 masses, 2 Machs
    assert "Δ(fuel/d) [%]" in set(result.summary["quantity"])


def test_climb_cruise_study_compares_totals_and_cost():
    raw = {"study": {"kind": "climb_cruise", "seed": 1, "n_scenarios": 4,
                     "strategies": ["fixed", "min_fuel", "min_cost"]},
           "report": {"dpi": 30},
           "scenario": {"total_distance_km": 900, "cost_index_kg_min": 10,
                        "mass_kg": {"distribution": "uniform", "low": 26000, "high": 33000}}}
    result = run(raw)
    results = result.results
    np.testing.assert_allclose(results["distance_km"], 900.0, rtol=1e-12)
    cost = results["fuel_kg"] + 10.0 * results["time_s"] / 60.0
    ref = cost[results["strategy"] == "fixed"].to_numpy()
    mine = results["strategy"] == "min_cost"
    np.testing.assert_allclose(results.loc[mine, "delta_cost_kg"], cost[mine].to_numpy() - ref,
                               rtol=1e-12)
    assert "delta_fuel_time" in result.figures


# ------------------------------------------------------------------------------- CLI

def test_cli_reports_a_bad_study_file(tmp_path, capsys):
    from perfbox.cli import main

    path = tmp_path / "bad.toml"
    path.write_text('[study]\nkind = "climb"\nstrategies = ["fixed", "warp"]\n'
                    '[scenario]\nmass_kg = 30000\n')
    assert main(["study", "run", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "study.strategies[1]" in capsys.readouterr().err


def test_cli_runs_a_tiny_study_with_the_real_engine(tmp_path, capsys):
    pytest.importorskip("perfbox.flight.profile")
    from perfbox.cli import main

    path = tmp_path / "tiny.toml"
    path.write_text(textwrap.dedent("""\
        [study]
        kind = "climb"
        seed = 1
        n_scenarios = 3
        strategies = ["fixed", "min_time", "max_distance"]
        [report]
        dpi = 40
        [scenario]
        start_alt_ft = 5000
        cruise_distance_km = 0
        cruise_alt_ft = 33000
        mach = 0.77
        cas2_kt = {distribution = "uniform", low = 270, high = 310}
        mass_kg = {distribution = "uniform", low = 28000, high = 32000}
        """))
    out = tmp_path / "out"
    assert main(["study", "check", str(path)]) == 0
    assert main(["study", "run", str(path), "--out", str(out), "--scenarios", "2",
                 "--quiet"]) == 0
    assert len(pd.read_csv(out / "results.csv")) == 2 * 3
    capsys.readouterr()
    assert main(["study", "run", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Δt [s]" in printed and "min_time" in printed
    for name in ("results.csv", "summary.csv", "report.md", "report.html",
                 "example_flight.png", "delta_pct_bars.png", "delta_distributions.png"):
        assert (out / name).stat().st_size > 0, name
    results = pd.read_csv(out / "results.csv")
    assert len(results) == 9 and (results["status"] == "ok").all()
    np.testing.assert_allclose(results["toc_alt_ft"], 33000.0, atol=1.0)
    # min_time maximises the rate of climb at every step: never slower than the
    # fixed twist beyond 0.1 % (the candidate twists include the reference one).
    assert (results.loc[results["strategy"] == "min_time", "delta_time_pct"] < 0.1).all()
    assert "data:image/png;base64," in (out / "report.html").read_text()


# ------------------------------------------------------------------ flight-plan studies

def route_study(tmp_path, **run_keys) -> dict:
    """A climb-cruise study along the shipped CYUL-KDCA route."""
    raw = small_study(kind="climb_cruise", n_scenarios=2)
    raw["run"].update({"route": "cyul_kdca", **run_keys})
    return raw


def test_a_route_study_flies_the_route_in_its_wind(tmp_path):
    pytest.importorskip("perfbox.flight.profile")
    from perfbox.flight.profile import fly_batch
    from perfbox.flight.route import builtin_route

    wind = tmp_path / "wind.csv"
    wind.write_text("altitude_ft,direction_deg,speed_kt\n0,250,10\n40000,280,80\n")
    raw = route_study(tmp_path, wind_file=str(wind))
    calls = []

    def spy(aircraft, scenarios, **options):
        calls.append(options)
        return fly_batch(aircraft, scenarios, **options)

    result = run_study(raw, fly_batch=spy)
    length = builtin_route("cyul_kdca").length_km
    assert (result.results["status"] == "ok").all()
    np.testing.assert_allclose(result.results["distance_km"], length, rtol=1e-12)
    assert all(c["route"].length_km == length and c["wind"].needs_course for c in calls)


def test_a_route_study_hashes_the_files_by_content(tmp_path):
    route = data_dir("studies") / "routes" / "cyul_kdca.csv"
    copy_path = tmp_path / "plan.csv"
    copy_path.write_text(route.read_text())
    by_name = load_study(route_study(tmp_path), aircraft=AIRCRAFT)
    by_path = load_study(route_study(tmp_path, route=str(copy_path)), aircraft=AIRCRAFT)
    assert by_name.content_hash == by_path.content_hash  # same waypoints, same flights
    copy_path.write_text(route.read_text().replace("N38°51.13", "N38°51.20"))
    moved = load_study(route_study(tmp_path, route=str(copy_path)), aircraft=AIRCRAFT)
    assert moved.content_hash != by_name.content_hash


@pytest.mark.parametrize(("case", "key"), [
    ("climb kind", "run.route"),
    ("total distance", "scenario.total_distance_km"),
    ("unknown route", "run.route"),
    ("vector wind, no route", "run.wind_file"),
])
def test_route_study_errors_name_the_key(tmp_path, case, key):
    raw = route_study(tmp_path)
    if case == "climb kind":
        raw["study"]["kind"] = "climb"
    elif case == "total distance":
        raw["scenario"]["total_distance_km"] = 500
    elif case == "unknown route":
        raw["run"]["route"] = "nowhere"
    else:
        wind = tmp_path / "vector.csv"
        wind.write_text("altitude_ft,direction_deg,speed_kt\n0,270,20\n40000,270,60\n")
        raw["run"].update(route="", wind_file=str(wind))
        raw["scenario"]["cruise_distance_km"] = 300
    with pytest.raises(StudyError, match=key.replace(".", r"\.")):
        load_study(raw, aircraft=AIRCRAFT)


def test_cli_help_lists_the_run_command(capsys):
    from perfbox.cli import main

    with pytest.raises(SystemExit):
        main(["study", "run", "--help"])
    assert "--scenarios" in capsys.readouterr().out


def test_progress_bar_draws_in_place():
    import io

    from perfbox.cli.study import ProgressBar

    stream = io.StringIO()
    bar = ProgressBar(stream, width=10)
    bar(0, 40)
    bar(20, 40)
    bar(40, 40)
    frames = stream.getvalue().split("\r")[1:]
    assert frames[1].startswith("[#####.....] 20/40 flights")
    assert frames[2].startswith("[##########] 40/40") and frames[2].endswith("\n")
