"""Tests of Monte Carlo studies: distributions, designs, statistics, execution, resume.

The runs use the closed-form ``FakeFlight`` of tests/test_studies.py (every
difference it reports has a known value); one test flies the real engine on
two workers. Tolerances are stated beside each check.
"""

from __future__ import annotations

import copy
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from scipy import special, stats
from test_studies import AIRCRAFT, FakeFlight, small_study

from perfbox.errors import StudyError
from perfbox.studies import analysis, outputs, statistics
from perfbox.studies.distributions import moments, quantile
from perfbox.studies.run import load_study, run_study, sample_scenarios
from perfbox.studies.sampling import parse_study
from perfbox.studies.spec import FieldSpec
from perfbox.studies.uncertainty import correlate, design, saltelli_design

# ------------------------------------------------------------------------ distributions

SPECS = [
    FieldSpec("x", "uniform", low=260.0, high=320.0),
    FieldSpec("x", "normal", mean=0.0, std=5.0),
    FieldSpec("x", "normal", mean=30500.0, std=1500.0, low=26000.0, high=31000.0),
    FieldSpec("x", "triangular", low=15.0, mode=20.0, high=35.0),
    FieldSpec("x", "lognormal", mu=0.0, sigma=0.3),
    FieldSpec("x", "choice", values=(31000.0, 33000.0, 35000.0), p=(0.2, 0.3, 0.5)),
    FieldSpec("x", "empirical", values=(1.0, 1.0, 2.0, 7.0), p=(0.1, 0.2, 0.3, 0.4)),
]


@pytest.mark.parametrize("spec", SPECS, ids=[f"{s.kind}{i}" for i, s in enumerate(SPECS)])
def test_sample_moments_match_the_closed_forms(spec):
    """200,000 draws: the mean within 5 standard errors of the closed form, the variance
    within 5 of its standard errors (sqrt((μ4 − σ⁴)/n), μ4 estimated from the sample)."""
    n = 200_000
    x = quantile(spec, np.random.default_rng(1).random(n))
    mean, variance = moments(spec)
    assert abs(x.mean() - mean) < 5 * math.sqrt(variance / n)
    mu4 = np.mean((x - x.mean()) ** 4)
    assert abs(x.var(ddof=1) - variance) < 5 * math.sqrt((mu4 - variance ** 2) / n)
    if spec.low is not None:
        assert x.min() >= spec.low and x.max() <= spec.high


def test_truncated_normal_closed_form_against_scipy():
    spec = SPECS[2]
    a, b = (26000.0 - 30500.0) / 1500.0, (31000.0 - 30500.0) / 1500.0
    reference = stats.truncnorm(a, b, loc=30500.0, scale=1500.0)
    assert moments(spec) == pytest.approx((reference.mean(), reference.var()), rel=1e-10)


def test_empirical_table_from_a_csv_inside_the_study_folder(tmp_path):
    (tmp_path / "tables").mkdir()
    (tmp_path / "tables" / "mass.csv").write_text("# observed take-off masses\n"
                                                  "mass_kg,flights\n29000,1\n31000,3\n")
    raw = small_study()
    raw["scenario"]["mass_kg"] = {"distribution": "empirical", "file": "tables/mass.csv",
                                  "column": "mass_kg", "weight_column": "flights"}
    path = tmp_path / "study.toml"  # the study is given as data, with its file's path
    study = parse_study(raw, path=path)
    spec = study.field("mass_kg")
    assert spec.values == (29000.0, 31000.0) and spec.p == (0.25, 0.75)
    raw["scenario"]["mass_kg"]["file"] = "../outside.csv"
    (tmp_path.parent / "outside.csv").write_text("mass_kg\n1\n")
    with pytest.raises(StudyError, match="scenario.mass_kg.file"):
        parse_study(raw, path=path)


def test_gaussian_copula_gives_the_normal_score_correlation():
    """Pearson correlation of the normal scores = ρ (±0.01 at n = 100,000); the
    marginals stay uniform (KS test p > 0.01)."""
    u = np.random.default_rng(2).random((100_000, 2))
    coupled = correlate(u, [[1.0, -0.4], [-0.4, 1.0]])
    z = special.ndtri(coupled)
    assert np.corrcoef(z.T)[0, 1] == pytest.approx(-0.4, abs=0.01)
    assert stats.kstest(coupled[:, 0], "uniform").pvalue > 0.01


def test_latin_hypercube_puts_one_point_in_every_stratum():
    u = design("lhs", 64, 3, np.random.default_rng(0))
    for column in u.T:
        assert sorted(np.floor(column * 64).astype(int)) == list(range(64))


@pytest.mark.parametrize("method", ["random", "lhs", "sobol", "halton"])
def test_designs_are_deterministic_and_cut_to_a_prefix(method):
    raw = small_study(n_scenarios=16)
    raw["sampling"] = {"method": method, "correlated": ["cas2_kt", "mass_kg"],
                       "correlation": [[1.0, 0.5], [0.5, 1.0]]}
    study = load_study(raw, aircraft=AIRCRAFT)
    first = sample_scenarios(study)
    pd.testing.assert_frame_equal(first, sample_scenarios(study))
    pd.testing.assert_frame_equal(first.iloc[:5], sample_scenarios(study, max_scenarios=5))
    other = copy.deepcopy(raw)
    other["study"]["seed"] = 4
    assert not first.equals(sample_scenarios(load_study(other, aircraft=AIRCRAFT)))


def test_a_bad_correlation_matrix_is_refused():
    raw = small_study()
    raw["sampling"] = {"correlated": ["cas2_kt", "mass_kg"],
                       "correlation": [[1.0, 1.5], [1.5, 1.0]]}
    with pytest.raises(StudyError, match="sampling.correlation"):
        load_study(raw, aircraft=AIRCRAFT)


def test_wind_scale_and_direction_turn_the_wind_columns():
    raw = small_study()
    raw["scenario"].update(wind_tail_kt=30, wind_scale={"distribution": "lognormal", "mu": 0,
                                                        "sigma": 0.2},
                           wind_direction_deg={"distribution": "uniform", "low": -90,
                                               "high": 90})
    frame = sample_scenarios(load_study(raw, aircraft=AIRCRAFT))
    theta = np.radians(frame["wind_direction_deg"])
    assert np.allclose(frame["wind_tail_kt"], 30 * frame["wind_scale"] * np.cos(theta))
    assert np.allclose(frame["wind_cross_kt"], 30 * frame["wind_scale"] * np.sin(theta))


# --------------------------------------------------------------------------- statistics

ISHIGAMI_S1 = (0.3139, 0.4424, 0.0)
ISHIGAMI_ST = (0.5576, 0.4424, 0.2437)
"""Analytic indices of the Ishigami function for a = 7, b = 0.1 (Ishigami & Homma 1990;
Saltelli et al., *Global Sensitivity Analysis: The Primer*, 2008, §4.8)."""


def test_sobol_indices_of_the_ishigami_function():
    """Saltelli design with N = 2^14 scrambled Sobol points: every index within 0.01 of
    the analytic value (measured: |error| <= 0.0002 with this seed)."""
    n = 2 ** 14
    x = -np.pi + 2 * np.pi * saltelli_design(n, 3, np.random.default_rng(7))
    y = np.sin(x[:, 0]) + 7 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])
    blocks = y.reshape(-1, n)
    first, total = statistics.sobol_indices(blocks[0], blocks[1], blocks[2:])
    assert first == pytest.approx(ISHIGAMI_S1, abs=0.01)
    assert total == pytest.approx(ISHIGAMI_ST, abs=0.01)


def test_t_interval_covers_the_true_mean_about_95_percent_of_the_time():
    """1,000 small studies of 20 normal draws: coverage 0.95 ± 0.02 (3 binomial s.d.)."""
    rng = np.random.default_rng(11)
    hits = []
    for _ in range(1000):
        ci = statistics.mean_interval(rng.normal(3.0, 2.0, 20))
        hits.append(ci.low <= 3.0 <= ci.high)
    assert np.mean(hits) == pytest.approx(0.95, abs=0.02)


def test_bootstrap_interval_covers_a_skewed_mean():
    """200 studies of 40 lognormal draws (σ = 0.5): BCa coverage within [0.89, 0.99]
    (0.95 nominal; BCa undercovers slightly for small skewed samples; 3 s.d. = 0.046)."""
    rng = np.random.default_rng(12)
    true = math.exp(0.5 ** 2 / 2)
    hits = []
    for i in range(200):
        ci = statistics.bootstrap_interval(rng.lognormal(0.0, 0.5, 40), seed=i,
                                           n_resamples=499)
        hits.append(ci.low <= true <= ci.high)
    assert 0.89 <= np.mean(hits) <= 0.99


def test_running_mean_ends_at_the_sample_mean_and_interval():
    x = np.random.default_rng(3).normal(size=500)
    curve = statistics.running_mean(x)
    final = statistics.mean_interval(x)
    assert curve["n"][-1] == 500
    assert curve["mean"][-1] == pytest.approx(x.mean())
    assert (curve["low"][-1], curve["high"][-1]) == pytest.approx((final.low, final.high))
    assert curve["mean"][0] == pytest.approx(x[:2].mean())


def test_standardised_regression_coefficients_of_a_linear_model():
    """y = 2 x1 − x2 with x1 ~ U(0, 1), x2 ~ U(0, 3): SRC_j = b_j σ_j / σ_y exactly."""
    rng = np.random.default_rng(4)
    x = np.column_stack([rng.random(10_000), 3 * rng.random(10_000), np.ones(10_000)])
    y = 2 * x[:, 0] - x[:, 1]
    sigma = x.std(axis=0)
    expected = np.array([2 * sigma[0], -sigma[1], 0.0]) / y.std()
    assert statistics.standardised_regression(x, y) == pytest.approx(expected, abs=1e-9)


# ---------------------------------------------------------------------------- execution

def mc_study(*, uncertainty: bool = False, **study_keys) -> dict:
    study_keys.setdefault("n_scenarios", 12)  # 24 scenarios, 8 chunks of 3
    raw = small_study(**study_keys)
    raw["sampling"] = {"method": "lhs"}
    raw["report"]["uncertainty"] = uncertainty
    return raw


def _comparable(result) -> pd.DataFrame:
    return result.results.drop(columns=["error"]).reset_index(drop=True)


def test_one_and_two_workers_and_any_chunking_give_identical_results(tmp_path):
    base = run(mc_study(uncertainty=True), workers=1, out=tmp_path / "one")
    pooled = run(mc_study(uncertainty=True), workers=2, out=tmp_path / "two")
    rechunked = mc_study()
    rechunked["run"]["chunk_size"] = 24
    whole = run(rechunked, workers=1)
    pd.testing.assert_frame_equal(_comparable(base), _comparable(pooled))
    pd.testing.assert_frame_equal(_comparable(base), _comparable(whole))
    pd.testing.assert_frame_equal(base.analysis.intervals, pooled.analysis.intervals)
    # the histories kept from the chunks flown here (one worker) equal those flown again
    # after a pool flew the chunks (two)
    pd.testing.assert_frame_equal(base.histories, pooled.histories)
    assert {"strategy_distributions", "convergence"} <= set(pooled.figures)
    assert "sensitivity" not in pooled.figures  # FakeFlight's Δ% do not vary with the inputs
    assert set(analysis.FIGURES) == set(outputs.ANALYSIS_FIGURES)
    assert (tmp_path / "two" / "intervals.csv").exists()
    # the figures drawn one after the other (one worker) and in parallel (two): same bytes
    pngs = {d: {p.name: p.read_bytes() for p in (tmp_path / d).glob("*.png")}
            for d in ("one", "two")}
    assert len(pngs["one"]) == len(base.figures) and pngs["one"] == pngs["two"]


def test_a_dask_local_cluster_gives_identical_results():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        on_dask = run(mc_study(), executor="dask", scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(_comparable(run(mc_study())), _comparable(on_dask))


def test_killed_and_resumed_run_ends_with_identical_results(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run(mc_study(), out=tmp_path / "cut", fly_batch=FakeFlight(interrupt_after=3))
    resumed_fly = FakeFlight()
    resumed = run(mc_study(), out=tmp_path / "cut", fly_batch=resumed_fly)
    assert resumed_fly.calls == 5 + 1  # the five missing chunks and the example histories
    full = run(mc_study(), out=tmp_path / "full")
    pd.testing.assert_frame_equal(_comparable(resumed), _comparable(full))


class DyingFlight(FakeFlight):
    """Kills its worker process when a chunk holds scenario ``victim`` (never the process
    that made it, the run's)."""

    def __init__(self, victim: int) -> None:
        super().__init__()
        self.victim = victim
        self.parent = os.getpid()

    def __call__(self, aircraft, scenarios, **options):
        if (scenarios.index // 3 == self.victim).any() and os.getpid() != self.parent:
            os._exit(3)
        return super().__call__(aircraft, scenarios, **options)


class RaisingFlight(FakeFlight):
    """Raises for every call holding scenario ``victim`` (fly_batch itself fails)."""

    def __init__(self, victim: int) -> None:
        super().__init__()
        self.victim = victim

    def __call__(self, aircraft, scenarios, **options):
        if (scenarios.index // 3 == self.victim).any():  # run_id // 3 strategies
            raise RuntimeError(f"engine failure near scenario {self.victim}")
        return super().__call__(aircraft, scenarios, **options)


def test_a_raising_chunk_keeps_every_other_chunks_results():
    """fly_batch raises for the runs of scenario 10 (chunk 9–11): only they fail,
    with the reason; every other run equals the clean study's."""
    clean = run(mc_study())
    hit = run(mc_study(), fly_batch=RaisingFlight(victim=10))
    bad = hit.results["scenario_id"] == 10
    assert set(hit.failures["scenario_id"]) == {10}
    assert hit.results.loc[bad, "error"].str.contains("engine failure").all()
    pd.testing.assert_frame_equal(_comparable(hit)[~bad.to_numpy()],
                                  _comparable(clean)[~bad.to_numpy()])


def test_a_chunk_whose_worker_dies_is_retried_then_recorded_and_the_rest_kept(tmp_path,
                                                                              monkeypatch):
    clean = run(mc_study())
    spool = tmp_path / "spool"  # where the pool's aircraft file goes
    spool.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(spool))
    broken = run(mc_study(), workers=2, fly_batch=DyingFlight(victim=7),
                 out=tmp_path / "out")
    # the workers of every pool (one more after each death) read the one aircraft file,
    # removed at the end
    assert list(spool.iterdir()) == []
    lost = broken.results["scenario_id"].between(6, 8)
    assert (broken.results.loc[lost, "status"] == "failed").all()
    assert broken.results.loc[lost, "error"].str.contains("chunk failed twice").all()
    kept = ~broken.results["scenario_id"].between(6, 8)
    pd.testing.assert_frame_equal(_comparable(broken)[kept.to_numpy()],
                                  _comparable(clean)[kept.to_numpy()])
    assert len(broken.failures) == 9
    chunks = sorted(p.name for p in (tmp_path / "out" / "chunks").glob("scenarios_*"))
    assert len(chunks) == 7 and not any("0000006-" in name for name in chunks)


KILLED_AS_ITS_WORKERS_START = """
import os, signal
from perfbox.studies import execution
from perfbox.studies.run import load_study

if __name__ == "__main__":
    with execution._shipped({"stand-in": "aircraft"}) as path:
        pool = execution._pool(len, path, load_study("winglet_climb_50"), 2)
        pool.submit(len, [])  # each submit starts a worker
        pool.submit(len, [])
        print(*pool._processes, flush=True)
        os.kill(os.getpid(), signal.SIGKILL)  # the run dies before its workers are up
"""


def _running(pid: int) -> bool:
    """Whether the process ``pid`` runs (a zombie, which init may never reap, does not)."""
    try:
        with open(f"/proc/{pid}/status") as status:
            return next(line.split()[1] for line in status if line.startswith("State:")) != "Z"
    except (FileNotFoundError, ProcessLookupError, StopIteration):
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_run_killed_while_its_workers_start_leaves_no_worker_behind(tmp_path):
    script = tmp_path / "killed.py"
    script.write_text(KILLED_AS_ITS_WORKERS_START)
    # (stdout to a file: a worker left behind would hold a pipe open)
    with open(tmp_path / "workers.txt", "w") as out:
        subprocess.run([sys.executable, str(script)], stdout=out, check=False, timeout=120,
                       env={**os.environ, "TMPDIR": str(tmp_path)})
    workers = [int(pid) for pid in (tmp_path / "workers.txt").read_text().split()]
    assert len(workers) == 2
    deadline = time.monotonic() + 30.0  # a worker starts in 1-2 s, then sees the run gone
    while any(_running(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    left = [pid for pid in workers if _running(pid)]
    for pid in left:  # not left to the other tests
        os.kill(pid, signal.SIGKILL)
    assert left == []


def test_the_shipped_monte_carlo_study_flies_on_two_workers_as_on_one():
    """winglet_climb_mc cut to 4 scenarios in chunks of 2, with the real engine."""
    study = load_study("winglet_climb_mc")
    assert study.total_scenarios == 100_000 and study.sampling.method == "lhs"
    frame = sample_scenarios(study)
    for column, low, high in (("cas2_kt", 260, 320), ("cruise_alt_ft", 30000, 35000),
                              ("mach", 0.72, 0.78)):
        assert frame[column].between(low, high).all()
    rho = stats.spearmanr(frame["cruise_alt_ft"], frame["mass_kg"]).statistic
    assert rho == pytest.approx(6 / np.pi * np.arcsin(-0.2), abs=0.02)  # copula ρ = -0.4
    study = replace(study, run=replace(study.run, chunk_size=2))
    one = run_study(study, workers=1, max_scenarios=4)
    two = run_study(study, workers=2, max_scenarios=4)
    assert (one.results["status"] == "ok").all()
    pd.testing.assert_frame_equal(_comparable(one), _comparable(two))
    assert "Uncertainty of the differences" in two.to_markdown()


class IshigamiFlight(FakeFlight):
    """``min_time`` climbs ``1000 s + Ishigami(x)`` longer than ``fixed``, x mapped to
    [-π, π]³ from cas2_kt ∈ [260, 320], mach ∈ [0.72, 0.78], mass_kg ∈ [28000, 33000]."""

    def __call__(self, aircraft, scenarios, **options):
        out = super().__call__(aircraft, scenarios, **options)
        frame = out[0] if isinstance(out, tuple) else out
        x = [np.pi * (2 * (scenarios[name].to_numpy(float) - low) / (high - low) - 1)
             for name, low, high in (("cas2_kt", 260, 320), ("mach", 0.72, 0.78),
                                     ("mass_kg", 28000, 33000))]
        ishigami = np.sin(x[0]) + 7 * np.sin(x[1]) ** 2 + 0.1 * x[2] ** 4 * np.sin(x[0])
        fast = (scenarios["strategy"] == "min_time").to_numpy()
        frame["climb_time_s"] = 1000.0 + np.where(fast, ishigami, 0.0)
        return out


def test_a_saltelli_study_reports_the_ishigami_sobol_indices():
    """The design through the whole study (sampling, chunks, analysis): N = 1024,
    each index within 0.05 of the analytic value (estimator error ~0.02 at this N)."""
    raw = {
        "study": {"kind": "climb", "seed": 5, "n_scenarios": 1024,
                  "strategies": ["fixed", "min_time"]},
        "run": {"chunk_size": 1024}, "report": {"uncertainty": True, "dpi": 30},
        "sampling": {"method": "sobol", "sobol_indices": True},
        "scenario": {"cas2_kt": {"distribution": "uniform", "low": 260, "high": 320},
                     "mach": {"distribution": "uniform", "low": 0.72, "high": 0.78},
                     "mass_kg": {"distribution": "uniform", "low": 28000, "high": 33000}},
    }
    result = run(raw, fly_batch=IshigamiFlight())
    assert result.n_scenarios == 1024 * 5
    table = result.analysis.sensitivity
    rows = table[(table["strategy"] == "min_time") & (table["quantity"] == "Δt [%]")]
    assert list(rows["input"]) == ["cas2_kt", "mach", "mass_kg"]
    assert rows["S1"].to_numpy() == pytest.approx(ISHIGAMI_S1, abs=0.05)
    assert rows["ST"].to_numpy() == pytest.approx(ISHIGAMI_ST, abs=0.05)


def test_csv_chunks_without_pyarrow_and_a_resume_across_formats(tmp_path, monkeypatch):
    monkeypatch.setattr(outputs, "CHUNK_FORMAT", "csv")
    first = run(mc_study(), out=tmp_path)
    assert {p.suffix for p in (tmp_path / "chunks").iterdir()} == {".csv"}
    monkeypatch.setattr(outputs, "CHUNK_FORMAT", "parquet")
    again = FakeFlight()
    resumed = run(mc_study(), out=tmp_path, fly_batch=again)
    assert again.calls == 0  # every chunk and the example histories reused
    pd.testing.assert_frame_equal(_comparable(first), _comparable(resumed))


def run(raw, **kwargs):
    kwargs.setdefault("fly_batch", FakeFlight())
    return run_study(raw, aircraft=AIRCRAFT, **kwargs)


def test_the_sampled_twist_rate_is_flown():
    """A sampled twist-actuator rate is stored with the scenario and handed to fly_batch."""
    raw = small_study()
    raw["scenario"]["twist_rate_deg_per_s"] = {"distribution": "uniform", "low": 0.5,
                                               "high": 2.0}
    fly = FakeFlight()
    result = run(raw, fly_batch=fly)
    assert result.results["twist_rate_deg_per_s"].between(0.5, 2.0).all()
    assert all("twist_rate_deg_per_s" in call["columns"] for call in fly.options)


