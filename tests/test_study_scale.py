"""Tests of large-study machinery: scenarios drawn by index range, the forecast-wind error
profile, statistics from per-column arrays, the figure subset, streamed results.

References are outside the code under test: the sequential ``numpy`` generator and
``scipy.stats.qmc`` engines called directly, closed-form moments of a bivariate
normal, ``numpy.linalg.lstsq`` and pandas on ``results.csv``. Tolerances are stated
beside each check.
"""

from __future__ import annotations

import copy
import math
import os
import warnings

import numpy as np
import pandas as pd
import pytest
from scipy.stats import qmc
from test_studies import AIRCRAFT, FakeFlight, small_study

from perfbox.errors import StudyError
from perfbox.studies import columns as result_columns
from perfbox.studies import statistics
from perfbox.studies.report import metrics_for, summarize
from perfbox.studies.run import load_study, run_study, sample_scenarios
from perfbox.studies.sampling import ScenarioSampler
from perfbox.studies.spec import WindError
from perfbox.studies.uncertainty import LatinHypercube


def _study(method: str, **extra) -> dict:
    raw = small_study(n_scenarios=40)  # 2 grid altitudes × 40 draws
    raw["scenario"]["isa_dev_K"] = {"distribution": "normal", "mean": 0, "std": 5,
                                    "low": -15, "high": 15}
    raw["scenario"]["cg_pct_mac"] = {"distribution": "choice", "values": [20, 25, 30],
                                     "p": [0.2, 0.5, 0.3]}
    raw["sampling"] = {"method": method, **extra}
    return raw


CASES = {
    "random": {}, "random_correlated": {"correlated": ["cas2_kt", "mass_kg"],
                                        "correlation": [[1.0, 0.6], [0.6, 1.0]]},
    "lhs": {}, "sobol": {}, "halton": {},
}


@pytest.mark.parametrize("case", [*CASES, "saltelli", "wind_error"])
def test_any_range_of_scenarios_equals_the_rows_of_the_whole_table(case):
    """Blocks cut anywhere (1, 7, 13, ... rows) give exactly the whole table's rows."""
    method = {"saltelli": "sobol", "wind_error": "lhs",
              "random_correlated": "random"}.get(case, case)
    raw = _study(method, **CASES.get(case, {}))
    if case == "saltelli":
        raw["scenario"]["cruise_alt_ft"] = 33000
        raw["sampling"]["sobol_indices"] = True
    if case == "wind_error":
        raw["wind_error"] = {"altitude_ft": [5000, 35000], "std_kt": [4, 8],
                             "correlation_length_ft": 20000}
    study = load_study(raw, aircraft=AIRCRAFT)
    whole = sample_scenarios(study)
    sampler = ScenarioSampler(study)
    cuts = [0, 1, 8, 21, 34, 35, study.total_scenarios]
    pieces = [sampler.block(a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True)]
    pd.testing.assert_frame_equal(pd.concat(pieces), whole)
    alone = ScenarioSampler(study).block(21, 34)  # a fresh sampler, nothing drawn before
    pd.testing.assert_frame_equal(alone, whole.iloc[21:34])


def test_plain_draws_are_one_sequential_call_per_field_in_alphabetical_order():
    """The definition of the plain sampler: PCG64(seed), one vectorised call per random
    field, fields in alphabetical order (cas2_kt, cg_pct_mac, isa_dev_K, mass_kg)."""
    study = load_study(_study("random"), aircraft=AIRCRAFT)
    n = study.total_scenarios
    rng = np.random.Generator(np.random.PCG64(study.seed))
    cas = rng.uniform(260, 320, n)
    cg = rng.choice(np.array([20.0, 25.0, 30.0]), size=n, p=[0.2, 0.5, 0.3])
    rng.uniform(0, 1, n)  # isa_dev_K: a truncated normal by inversion, one draw each
    mass = rng.uniform(28000, 33000, n)
    frame = ScenarioSampler(study).block(50, 80)
    assert np.array_equal(frame["cas2_kt"], cas[50:80])
    assert np.array_equal(frame["cg_pct_mac"], cg[50:80])
    assert np.array_equal(frame["mass_kg"], mass[50:80])


@pytest.mark.parametrize("engine", ["sobol", "halton"])
def test_qmc_blocks_are_scipys_sequence(engine):
    """The uniform fields of a Sobol/Halton study are scipy's scrambled sequence of
    dimension d seeded with PCG64(seed), mapped linearly (to 1e-12 of the range)."""
    raw = small_study(n_scenarios=64)
    raw["scenario"]["cruise_alt_ft"] = 33000
    raw["sampling"] = {"method": engine}
    study = load_study(raw, aircraft=AIRCRAFT)
    cls = {"sobol": qmc.Sobol, "halton": qmc.Halton}[engine]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        u = cls(2, scramble=True, rng=np.random.Generator(np.random.PCG64(study.seed))).random(64)
    frame = ScenarioSampler(study).block(40, 64)
    assert (frame["cas2_kt"].to_numpy() - 260) / 60 == pytest.approx(u[40:, 0], abs=1e-12)
    assert (frame["mass_kg"].to_numpy() - 28000) / 5000 == pytest.approx(u[40:, 1], abs=1e-12)


@pytest.mark.parametrize(("n", "d", "seed"), [(1, 1, 0), (7, 3, 15), (1000, 10, 15),
                                          (4099, 2, 99)])
def test_latin_hypercube_rows_are_scipys_design_bit_for_bit(n, d, seed):
    """LatinHypercube (the strata kept, the uniforms drawn again by rows) gives exactly
    scipy.stats.qmc.LatinHypercube(d, rng=Generator(PCG64(seed))).random(n), whole and
    in blocks of 333 rows, with its ranks in 4 bytes."""
    expected = qmc.LatinHypercube(d, rng=np.random.Generator(np.random.PCG64(seed))).random(n)
    design = LatinHypercube(n, d, seed)
    assert design.ranks.dtype == np.int32
    assert np.array_equal(design.rows(0, n), expected)
    blocks = [design.rows(a, min(a + 333, n)) for a in range(0, n, 333)]
    assert np.array_equal(np.vstack(blocks), expected)
    assert np.array_equal(design.rows(n // 2, n // 2 + 1), expected[n // 2:n // 2 + 1])


def test_lhs_blocks_are_scipys_latin_hypercube_and_released_drawn_again():
    """The uniform fields of an LHS study are scipy's Latin hypercube of dimension d
    seeded with PCG64(seed), mapped linearly (to 1e-12 of the range); a sampler that
    released its design draws the same rows again."""
    raw = small_study(n_scenarios=64)
    raw["scenario"]["cruise_alt_ft"] = 33000
    raw["sampling"] = {"method": "lhs"}
    study = load_study(raw, aircraft=AIRCRAFT)
    u = qmc.LatinHypercube(2, rng=np.random.Generator(np.random.PCG64(study.seed))).random(64)
    sampler = ScenarioSampler(study)
    frame = sampler.block(40, 64)
    assert (frame["cas2_kt"].to_numpy() - 260) / 60 == pytest.approx(u[40:, 0], abs=1e-12)
    assert (frame["mass_kg"].to_numpy() - 28000) / 5000 == pytest.approx(u[40:, 1], abs=1e-12)
    sampler.release()
    pd.testing.assert_frame_equal(sampler.block(40, 64), frame)


@pytest.mark.parametrize(("n", "fill", "dtype"), [(3, np.nan, float), (200_000, np.nan, float),
                                                  (200_000, 2.5, float),
                                                  (2_000_000, False, bool)])
def test_column_arrays_equal_numpy_full_and_are_writable(n, fill, dtype):
    """column_array equals numpy.full (below and above MAPPED_BYTES: 1 MiB) and can be
    written; a large one lives in its own memory map (its base is not a numpy array)."""
    array = result_columns.column_array(n, fill, dtype)
    expected = np.full(n, fill, dtype=dtype)
    assert array.dtype == expected.dtype
    assert np.array_equal(array, expected, equal_nan=dtype is float)
    array[n // 2] = 1
    expected[n // 2] = 1
    assert np.array_equal(array, expected, equal_nan=dtype is float)
    large = n * np.dtype(dtype).itemsize >= result_columns.MAPPED_BYTES
    assert (array.base is not None) == large


# ------------------------------------------------------------------------ wind error

WIND_ERROR = {"altitude_ft": [5000, 35000], "std_kt": [4, 8], "correlation_length_ft": 20000}


def _wind_study(n: int, method: str = "random") -> dict:
    raw = small_study(n_scenarios=n)
    raw["scenario"].update(cruise_alt_ft=35000, wind_tail_kt=30,
                           wind_gradient_kt_per_ft=0.001)
    raw["sampling"] = {"method": method}
    raw["wind_error"] = dict(WIND_ERROR)
    return raw


@pytest.mark.parametrize("method", ["random", "lhs"])
def test_wind_error_sample_moments_match_the_closed_form(method):
    """2^15 scenarios. e(h) is zero-mean normal with Var e(h) = (1−w)²σ₁² + w²σ₂² +
    2w(1−w)ρσ₁σ₂, w = (h − h₁)/(h₂ − h₁), ρ = exp(−(h₂ − h₁)/L) = exp(−1.5); each sample
    mean within 5 standard errors of 0, each variance within 5 of its standard errors
    (sqrt(2/n) σ², normal), the correlation within 5 (1 − ρ²)/sqrt(n)."""
    n = 2 ** 15
    study = load_study(_wind_study(n, method), aircraft=AIRCRAFT)
    frame = sample_scenarios(study)
    error = study.wind_error
    assert error == WindError((5000.0, 35000.0), (4.0, 8.0), 20000.0)
    rho = math.exp(-1.5)
    assert error.correlation == pytest.approx(rho, rel=1e-15)
    for h in (5000.0, 12000.0, 20000.0, 35000.0, 41000.0):
        e = (frame["wind_tail_kt"] + frame["wind_gradient_kt_per_ft"] * h) - (30 + 0.001 * h)
        w = (h - 5000) / 30000
        variance = (1 - w) ** 2 * 16 + w ** 2 * 64 + 2 * w * (1 - w) * rho * 32
        assert error.variance(h) == pytest.approx(variance, rel=1e-12)
        assert abs(e.mean()) < 5 * math.sqrt(variance / n)
        assert abs(e.var(ddof=1) - variance) < 5 * math.sqrt(2 / n) * variance
    low, high = frame["wind_error_low_kt"], frame["wind_error_high_kt"]
    assert abs(np.corrcoef(low, high)[0, 1] - rho) < 5 * (1 - rho ** 2) / math.sqrt(n)
    # the effective wind passes through forecast + error at the two levels (round-off)
    at = {h: frame["wind_tail_kt"] + frame["wind_gradient_kt_per_ft"] * h for h in (5e3, 35e3)}
    assert np.allclose(at[5e3], 30 + 5.0 + low, atol=1e-9)
    assert np.allclose(at[35e3], 30 + 35.0 + high, atol=1e-9)


def test_wind_error_is_an_input_of_the_sensitivity_and_changes_the_hash():
    raw = _wind_study(12)
    raw["report"]["uncertainty"] = True
    result = run_study(raw, aircraft=AIRCRAFT, fly_batch=FakeFlight())
    assert {"wind_error_low_kt", "wind_error_high_kt"} <= set(result.analysis.inputs)
    other = copy.deepcopy(raw)
    other["wind_error"]["correlation_length_ft"] = 10000
    assert (load_study(raw, aircraft=AIRCRAFT).content_hash
            != load_study(other, aircraft=AIRCRAFT).content_hash)


@pytest.mark.parametrize(("change", "key"), [
    ({"altitude_ft": [35000, 5000]}, "wind_error.altitude_ft"),
    ({"altitude_ft": [5000]}, "wind_error.altitude_ft"),
    ({"std_kt": -1}, "wind_error.std_kt"),
    ({"std_kt": [1, 2, 3]}, "wind_error.std_kt"),
    ({"correlation_length_ft": 0}, "wind_error.correlation_length_ft"),
    ({"scale": 2}, "wind_error.scale"),
])
def test_a_bad_wind_error_is_refused_naming_the_key(change, key):
    raw = _wind_study(4)
    raw["wind_error"].update(change)
    with pytest.raises(StudyError, match=key.replace(".", r"\.")):
        load_study(raw, aircraft=AIRCRAFT)


def test_wind_error_with_a_wind_file_is_refused():
    raw = _wind_study(4)
    raw["run"]["wind_file"] = "westerlies"
    with pytest.raises(StudyError, match="wind_error"):
        load_study(raw, aircraft=AIRCRAFT)


# ------------------------------------------------------------- statistics by columns

def test_blockwise_regression_equals_lstsq_on_more_rows_than_a_block():
    """150,000 rows (3 blocks), a constant column and NaN rows: the SRC equal those of
    numpy.linalg.lstsq on the standardised inputs to 1e-10."""
    rng = np.random.default_rng(4)
    n = 150_000
    x = np.column_stack([rng.normal(30500, 1500, n), rng.random(n), np.full(n, 7.0),
                         rng.normal(0, 5, n)])
    y = 0.002 * x[:, 0] - 3 * x[:, 1] + 0.1 * x[:, 3] + rng.normal(0, 1, n)
    y[::1000] = np.nan
    keep = np.isfinite(y)
    xs, ys = x[keep], y[keep]
    varying = xs.std(axis=0) > 0
    z = (xs[:, varying] - xs[:, varying].mean(axis=0)) / xs[:, varying].std(axis=0)
    coef = np.linalg.lstsq(z, (ys - ys.mean()) / ys.std(), rcond=None)[0]
    expected = np.zeros(4)
    expected[varying] = coef
    assert statistics.REGRESSION_BLOCK < n
    assert statistics.standardised_regression(x, y) == pytest.approx(expected, abs=1e-10)
    columns = [x[:, j] for j in range(4)]
    assert statistics.standardised_regression(columns, y) == pytest.approx(expected, abs=1e-10)


def test_summary_from_columns_equals_pandas_on_results_csv(tmp_path):
    """The per-column statistics against pandas on the written results.csv (mean, std
    with ddof = 1, quantiles): equal to 1e-12 relative."""
    raw = _study("lhs")
    raw["report"]["uncertainty"] = True
    result = run_study(raw, aircraft=AIRCRAFT, fly_batch=FakeFlight(), out=tmp_path)
    table = pd.read_csv(tmp_path / "results.csv")
    metrics = metrics_for("climb", ("fixed", "min_time", "max_distance"))
    by_pandas = summarize(table, metrics=metrics, strategies=["min_time", "max_distance"])
    numeric = ["n", "mean", "std", "min", "p2_5", "p97_5", "max"]
    assert np.allclose(result.summary[numeric].to_numpy(float),
                       by_pandas[numeric].to_numpy(float), rtol=1e-12, atol=1e-12)
    part = table[table["strategy"] == "min_time"]["delta_time_pct"]
    row = result.analysis.intervals.query("strategy == 'min_time' and column == "
                                          "'delta_time_pct'").iloc[0]
    assert row["p95"] == pytest.approx(part.quantile(0.95), rel=1e-12)
    assert row["std"] == pytest.approx(part.std(), rel=1e-12)
    assert len(table) == 80 * 3 and result.n_scenarios == 80


def test_a_large_study_draws_an_evenly_spaced_subset_and_tables_every_scenario(monkeypatch):
    monkeypatch.setattr(result_columns, "FIGURE_SCENARIOS", 9)
    raw = _study("random")
    raw["report"]["max_bar_scenarios"] = 4
    result = run_study(raw, aircraft=AIRCRAFT, fly_batch=FakeFlight())
    # the first 4 (bars) and 9 evenly spaced: 0, 10, 20, 30, 40, 49, 59, 69, 79 -> 12
    assert any("draw 12 of the 80 scenarios" in note for note in result.notes)
    assert set(result.summary["n"]) == {80}
    assert {"delta_distributions", "delta_boxes", "delta_pct_bars"} <= set(result.figures)


def test_the_results_of_a_run_with_a_directory_are_read_from_its_chunks(tmp_path):
    """No table of runs is held: ``results`` reads the chunks, equal to an in-memory run."""
    raw = _study("lhs")
    held = run_study(raw, aircraft=AIRCRAFT, fly_batch=FakeFlight())
    streamed = run_study(raw, aircraft=AIRCRAFT, fly_batch=FakeFlight(), out=tmp_path)
    assert "results" not in vars(streamed)  # not built until asked for
    pd.testing.assert_frame_equal(streamed.results, held.results)
    chunks = list(streamed.iter_results())
    assert len(chunks) == 27 and sum(len(c) for c in chunks) == 240  # 80 scenarios / 3


def test_saltelli_blocks_are_the_saltelli_design_of_scipys_sobol_sequence():
    """Rows 20-70 of a Saltelli study (blocks A, B, AB₁, AB₂ of 16 rows) equal
    saltelli_design(16, 2) on PCG64(seed), which stacks scipy's Sobol sequence of
    dimension 4 as A = its columns 0-1, B = 2-3, AB_i = A with column i from B."""
    raw = small_study(n_scenarios=16)
    raw["scenario"]["cruise_alt_ft"] = 33000
    raw["sampling"] = {"method": "sobol", "sobol_indices": True}
    study = load_study(raw, aircraft=AIRCRAFT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        base = qmc.Sobol(4, scramble=True,
                         rng=np.random.Generator(np.random.PCG64(study.seed))).random(16)
    a, b = base[:, :2], base[:, 2:]
    ab1, ab2 = a.copy(), a.copy()
    ab1[:, 0], ab2[:, 1] = b[:, 0], b[:, 1]
    u = np.vstack([a, b, ab1, ab2])
    frame = ScenarioSampler(study).block(20, 64)
    assert (frame["cas2_kt"].to_numpy() - 260) / 60 == pytest.approx(u[20:, 0], abs=1e-12)
    assert (frame["mass_kg"].to_numpy() - 28000) / 5000 == pytest.approx(u[20:, 1], abs=1e-12)


class EmittingDyingFlight(FakeFlight):
    """FakeFlight with emission totals (CO₂ = 3.16 × fuel, the others 0.01 × fuel) whose
    worker dies on the chunk of scenario ``victim`` (that chunk fails twice; the run's own
    process, which made it, never dies)."""

    def __init__(self, victim: int) -> None:
        super().__init__()
        self.victim = victim
        self.parent = os.getpid()

    def __call__(self, aircraft, scenarios, **options):
        if (scenarios.index // 3 == self.victim).any() and os.getpid() != self.parent:
            os._exit(3)
        out = super().__call__(aircraft, scenarios, **options)
        frame = out[0] if isinstance(out, tuple) else out
        for name in ("co2_kg", "h2o_kg", "so2_kg", "nox_kg", "co_kg", "hc_kg"):
            frame[name] = (3.16 if name == "co2_kg" else 0.01) * frame["fuel_kg"]
        return out


def test_a_failed_chunk_without_emission_columns_still_writes_every_column(tmp_path):
    """The chunk recorded as failed has no emission columns; results.csv has them for
    every run (empty for the failed ones) and Δco2 = 3.16 Δfuel elsewhere (round-off)."""
    raw = small_study()
    result = run_study(raw, aircraft=AIRCRAFT, fly_batch=EmittingDyingFlight(victim=4),
                       workers=2, out=tmp_path)
    table = pd.read_csv(tmp_path / "results.csv")
    assert len(table) == 14 * 3 and {"co2_kg", "delta_co2_kg"} <= set(table.columns)
    lost = table["scenario_id"].between(3, 5)
    assert table.loc[lost, "co2_kg"].isna().all() and (table.loc[lost, "status"] == "failed").all()
    kept = table[~lost & (table["strategy"] != "fixed")]
    assert np.allclose(kept["delta_co2_kg"], 3.16 * kept["delta_fuel_kg"], rtol=1e-12)
    shown = [c for c in table.columns if c != "error"]  # "" is read back as NaN
    pd.testing.assert_frame_equal(result.results[shown], table[shown], check_dtype=False)
