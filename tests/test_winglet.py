"""Tests of perfbox.aircraft.winglet (data loader, fits, correction), its generator, figures."""

from __future__ import annotations

import hashlib
import math
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from perfbox.aircraft.winglet.fit import (
    COEFFICIENTS,
    WingletFit,
    fit_winglet,
    load_winglet,
    load_winglet_data,
    winglet_data_from_frame,
)
from perfbox.errors import TableError
from perfbox.plots.winglet import (
    GUIDE,
    plot_twist_schedule,
    plot_winglet_changes,
    plot_winglet_coefficients,
    plot_winglet_residuals,
)
from perfbox.resources import data_dir
from perfbox.synth.winglet import (
    CRJ700_CONDITIONS,
    TWIST_DEG,
    baseline_from_tables,
    generate,
    wing_body_sources,
    winglet_samples,
    write_winglet_csv,
)
from perfbox.units import DEG

TWIST_REF_DEG = -2.67
"""The reference twist the shipped data declare (the original winglet) [deg]."""
AERO = data_dir("aero_tables") / "crj700"
SHIPPED_CSV = AERO / "winglet_twist.csv"
SHIPPED_FIT = AERO / "winglet_fit.toml"
REAL_TABLES = all(path.is_file() for path, _, _ in wing_body_sources(AERO).values())


def standin_baseline(alpha_deg, mach):
    """A simple wing-body: CL = 5.0 (α - α0), parabolic polar with A = 7.65, e = 0.78."""
    alpha = np.asarray(alpha_deg, dtype=float) * DEG
    mach = np.asarray(mach, dtype=float)
    cl = 5.0 * (alpha + 2.5 * DEG) / np.sqrt(1.0 - mach**2) * math.sqrt(1.0 - 0.31**2)
    cd = 0.02 + cl**2 / (math.pi * 7.65 * 0.78)
    cm = -0.03 - 0.08 * cl
    return cl, cd, cm


@pytest.fixture(scope="module")
def csv_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The shipped data file, or (before it exists) one made from the stand-in baseline."""
    if SHIPPED_CSV.is_file():
        return SHIPPED_CSV
    path = tmp_path_factory.mktemp("winglet") / "winglet_twist.csv"
    return write_winglet_csv(winglet_samples(standin_baseline), path,
                             provenance=["stand-in baseline for the tests"])


@pytest.fixture(scope="module")
def data(csv_path: Path):
    return load_winglet_data(csv_path)


@pytest.fixture(scope="module")
def fit(data) -> WingletFit:
    return fit_winglet(data)


# ---------------------------------------------------------------- fit quality and trends


def test_r2_above_seed_level(fit: WingletFit) -> None:
    # docs/physics.md §3.4: the seed's polynomial fits reached R² > 0.98. r2_twist is stricter: it
    # measures only the twist-induced variation (about each condition's and alpha's mean).
    report = fit.report()
    assert list(report.index) == list(COEFFICIENTS)
    assert (report["r2"] > 0.98).all(), report
    assert (report["r2_twist"] > 0.98).all(), report
    assert (report["n_points"] == 5 * 7 * len(TWIST_DEG)).all()


def test_fit_recovers_a_known_polynomial() -> None:
    # Reference: samples built from an exact polynomial increment on an arbitrary baseline
    # must give back its coefficients (least squares of an exactly representable model).
    rng = np.random.default_rng(5)
    truth = rng.normal(scale=1e-4, size=(3, 5, 4, 3)) / np.array([1, 10, 100, 1000])[:, None]
    rows = []
    for alt, mach in CRJ700_CONDITIONS:
        for a in range(-2, 5):
            base = rng.normal(size=3)
            for t in TWIST_DEG:
                x = t - TWIST_REF_DEG
                powers = (mach ** np.arange(5))[:, None, None] * (x ** np.arange(1, 5))[
                    None, :, None] * (a ** np.arange(3))[None, None, :]
                rows.append([alt, mach, a, t, *(base + (truth * powers).sum(axis=(1, 2, 3)))])
    frame = pd.DataFrame(rows, columns=["altitude_ft", "mach", "alpha_deg", "twist_deg",
                                        *COEFFICIENTS])
    # the truth is a quartic in twist: fit it at that order (the default relative fit is of
    # order 6); both methods recover it exactly
    data = winglet_data_from_frame(frame, twist_ref_deg=TWIST_REF_DEG)
    np.testing.assert_allclose(fit_winglet(data, method="absolute").coefficients, truth,
                               rtol=1e-6, atol=1e-12)
    fitted = fit_winglet(data, order_twist=4)
    np.testing.assert_allclose(fitted.coefficients, truth, rtol=1e-6, atol=1e-12)
    assert (fitted.report()["max_abs_residual"] < 1e-12).all()


def relative_changes(fit: WingletFit, alpha_deg: float, mach: float, twist: np.ndarray):
    cl0, cd0, _ = fit.reference_coefficients(alpha_deg, mach)
    d_cl, d_cd = fit.delta(alpha_deg * DEG, mach, twist)[:2]
    return 100.0 * d_cd / cd0, 100.0 * d_cl / cl0


TWIST_FINE = np.linspace(-20.0, 20.0, 401)


@pytest.mark.parametrize("alpha_deg", [1.0, 2.0, 3.0])
def test_drag_trend_of_published_study(fit: WingletFit, alpha_deg: float) -> None:
    # Published trend (docs/crj700.md §4): drag change marginal at M 0.31-0.54, about -0.4 % at
    # M >= 0.66 with its minimum between twist -12 and +5 deg, rising towards +-20 deg.
    for _, mach in CRJ700_CONDITIONS:
        d_cd, _ = relative_changes(fit, alpha_deg, mach, TWIST_FINE)
        i = int(np.argmin(d_cd))
        if mach >= 0.66:
            assert -0.6 <= d_cd[i] <= -0.25, (mach, d_cd[i])
            assert -12.0 <= TWIST_FINE[i] <= 5.0, (mach, TWIST_FINE[i])
        else:
            inner = np.abs(TWIST_FINE) <= 10.0
            assert np.abs(d_cd[inner]).max() < 0.15, (mach, np.abs(d_cd[inner]).max())
        # rising towards both ends of the range
        at = {t: float(np.interp(t, TWIST_FINE, d_cd)) for t in (-20.0, -15.0, 15.0, 20.0)}
        assert at[-20.0] > at[-15.0] and at[20.0] > at[15.0], (mach, at)
        assert min(at[-20.0], at[20.0]) > d_cd[i] + 0.05


@pytest.mark.parametrize("alpha_deg", [1.0, 2.0, 3.0])
def test_lift_trend_of_published_study(fit: WingletFit, alpha_deg: float) -> None:
    # Published trend: lift rises with twist to about +0.5 % at twist 10-15 deg, then
    # falls; the lift change is smaller at higher Mach.
    peaks = {}
    for _, mach in CRJ700_CONDITIONS:
        _, d_cl = relative_changes(fit, alpha_deg, mach, TWIST_FINE)
        j = int(np.argmax(d_cl))
        peaks[mach] = d_cl[j]
        assert 0.0 < TWIST_FINE[j] < 20.0 and d_cl[-1] < d_cl[j] - 0.1, (mach, TWIST_FINE[j])
        assert np.all(np.diff(d_cl[: j + 1]) > 0.0)  # rising from -20 deg to the peak
        if mach <= 0.45:
            assert 0.3 <= d_cl[j] <= 0.7, (mach, d_cl[j])
            assert 8.0 <= TWIST_FINE[j] <= 17.0, (mach, TWIST_FINE[j])
    assert peaks[0.79] < peaks[0.31] - 0.1 and peaks[0.79] < peaks[0.45]


# ---------------------------------------------------------------- the correction


def test_reference_twist_gives_exactly_the_baseline(fit: WingletFit) -> None:
    rng = np.random.default_rng(1)
    alpha = rng.uniform(-6.0, 10.0, 2000) * DEG   # inside and outside the fitted alpha range
    mach = rng.uniform(0.2, 0.9, 2000)            # inside and outside the fitted Mach range
    for value in fit.delta(alpha, mach, TWIST_REF_DEG):
        assert np.all(np.abs(value) <= 1e-15)
    for value in fit.delta(0.03, 0.7, np.full((3, 1), TWIST_REF_DEG)):
        assert value.shape == (3, 1) and np.all(value == 0.0)


def test_alpha_derivatives_match_finite_differences(fit: WingletFit) -> None:
    rng = np.random.default_rng(2)
    n = 400
    alpha = rng.uniform(-1.9, 3.9, n) * DEG
    alpha[:100] = rng.uniform(-6.0, -2.1, 100) * DEG   # tangent extension below the range
    alpha[100:200] = rng.uniform(4.1, 9.0, 100) * DEG  # and above
    mach = rng.uniform(0.31, 0.79, n)
    twist = rng.uniform(-20.0, 20.0, n)
    h = 1e-6
    up = fit.delta(alpha + h, mach, twist)
    down = fit.delta(alpha - h, mach, twist)
    mid = fit.delta(alpha, mach, twist)
    for k in range(3):
        fd = (up[k] - down[k]) / (2.0 * h)
        # central difference of a smooth function: error ~ h^2 C''' ; round-off ~ 1e-16 C / h
        np.testing.assert_allclose(mid[3 + k], fd, rtol=1e-6, atol=1e-9)
    # value and slope continuous across the edges of the fitted alpha range
    lo, hi = fit.alpha_range_deg
    for edge in (lo, hi):
        inside = fit.delta(edge * DEG, 0.7, 10.0)
        outside = fit.delta(edge * DEG + np.copysign(1e-9, edge), 0.7, 10.0)
        for k in range(6):
            assert outside[k] == pytest.approx(inside[k], rel=1e-6, abs=1e-12)


def test_broadcasting_with_a_candidate_axis(fit: WingletFit) -> None:
    rng = np.random.default_rng(3)
    alpha = rng.uniform(-2.0, 6.0, 50) * DEG
    mach = rng.uniform(0.3, 0.8, 50)
    candidates = np.linspace(-20.0, 20.0, 7)
    out = fit.delta(alpha, mach, candidates[:, None])
    for value in out:
        assert value.shape == (7, 50)
    for i, t in enumerate(candidates):
        single = fit.delta(alpha, mach, np.full(50, t))
        for k in range(6):
            np.testing.assert_array_equal(out[k][i], single[k])
    # points x candidates layout, Mach on the points axis only
    alpha2 = rng.uniform(-2.0, 4.0, (50, 7)) * DEG
    out2 = fit.delta(alpha2, mach[:, None], candidates)
    ref2 = fit.delta(alpha2.ravel(), np.repeat(mach, 7), np.tile(candidates, 50))
    for k in range(6):
        assert out2[k].shape == (50, 7)
        np.testing.assert_allclose(out2[k].ravel(), ref2[k], rtol=1e-13, atol=1e-16)
    scalar = fit.delta(0.02, 0.7, 5.0)
    assert all(np.ndim(v) == 0 for v in scalar)


def test_mach_is_clamped_and_twist_policy(fit: WingletFit) -> None:
    lo, hi = fit.mach_range
    for outside, edge in ((0.2, lo), (0.88, hi)):
        a, b = fit.delta(0.03, outside, 8.0), fit.delta(0.03, edge, 8.0)
        assert all(x == y for x, y in zip(a, b, strict=True))
    with pytest.raises(TableError, match=r"twist_deg = 25 outside the fitted range -20 \.\.\. 20"):
        fit.delta(0.03, 0.7, np.array([0.0, 25.0]))
    for policy in ("raise", "clip"):
        with pytest.raises(TableError, match="twist_deg = nan"):
            fit.delta(0.03, 0.7, np.nan, policy=policy)
    clipped = fit.delta(0.03, 0.7, 25.0, policy="clip")
    assert all(x == y for x, y in zip(clipped, fit.delta(0.03, 0.7, 20.0), strict=True))
    nan = fit.delta(0.03, 0.7, np.array([25.0, 0.0]), policy="nan")
    assert all(np.isnan(v[0]) and np.isfinite(v[1]) for v in nan)
    with pytest.raises(TableError, match="policy"):
        fit.delta(0.03, 0.7, 0.0, policy="extrapolate")


def test_save_load_round_trip(fit: WingletFit, tmp_path: Path) -> None:
    path = fit.save(tmp_path / "fit.toml")
    back = WingletFit.load(path)
    rng = np.random.default_rng(4)
    args = (rng.uniform(-4, 8, 500) * DEG, rng.uniform(0.2, 0.9, 500), rng.uniform(-20, 20, 500))
    for x, y in zip(fit.delta(*args), back.delta(*args), strict=True):
        np.testing.assert_array_equal(x, y)
    loose = {"check_column_type": False, "check_index_type": False}
    pd.testing.assert_frame_equal(fit.report(), back.report(), **loose)
    pd.testing.assert_frame_equal(fit.reference, back.reference, **loose)
    assert (back.mach_range, back.twist_range_deg) == (fit.mach_range, fit.twist_range_deg)
    broken = tmp_path / "broken.toml"
    # the default (relative) fit is of order 6 in twist: a wrong order must be refused
    assert f"order_twist = {fit.order_twist}" in path.read_text()
    broken.write_text(path.read_text().replace(f"order_twist = {fit.order_twist}",
                                               "order_twist = 3"))
    with pytest.raises(TableError, match="broken.toml"):
        WingletFit.load(broken)


def test_residuals_match_the_report(fit: WingletFit, data) -> None:
    predicted = fit.predict(data)
    report = fit.report()
    for name in COEFFICIENTS:
        res = predicted[f"{name}_residual"].to_numpy()
        assert math.sqrt(np.mean(res**2)) == pytest.approx(report.loc[name, "rms_residual"],
                                                           rel=1e-6)
        assert np.abs(res).max() == pytest.approx(report.loc[name, "max_abs_residual"], rel=1e-6)
        # the samples scatter by +-0.02 %; the fit's residuals stay within 0.1 % of the
        # coefficient (plus 0.1 % of its rms, for C_M crossing zero)
        scale = np.abs(predicted[name]) + math.sqrt(np.mean(predicted[name] ** 2))
        assert np.all(np.abs(res) <= 1e-3 * scale)


def test_load_winglet_from_a_directory_is_cached_until_the_file_changes(tmp_path: Path) -> None:
    path = write_winglet_csv(winglet_samples(standin_baseline), tmp_path / "winglet_twist.csv",
                             provenance=["stand-in"])
    first = load_winglet(tmp_path)
    assert load_winglet(tmp_path) is first and load_winglet(path) is first
    write_winglet_csv(winglet_samples(standin_baseline, seed=3), path, provenance=["changed"])
    second = load_winglet(tmp_path)
    assert second is not first
    assert not np.array_equal(second.coefficients, first.coefficients)
    with pytest.raises(TableError, match="not found"):
        load_winglet(tmp_path / "nowhere")


# ---------------------------------------------------------------- shipped files


@pytest.mark.skipif(not SHIPPED_CSV.is_file(), reason="winglet_twist.csv not generated yet")
def test_load_winglet_fits_the_shipped_file() -> None:
    fit = load_winglet("crj700")
    assert load_winglet("crj700") is fit            # cached
    assert load_winglet(AERO) is fit
    direct = fit_winglet(load_winglet_data(SHIPPED_CSV))
    np.testing.assert_array_equal(fit.coefficients, direct.coefficients)
    text = SHIPPED_CSV.read_text()
    assert "SYNTHETIC" in text and "replace" in text.lower()


@pytest.mark.skipif(not SHIPPED_FIT.is_file(), reason="winglet_fit.toml not generated yet")
def test_shipped_fit_file_matches_the_data() -> None:
    saved = WingletFit.load(SHIPPED_FIT)
    head = tomllib.loads(SHIPPED_FIT.read_text())["winglet"]
    assert head["source"] == "winglet_twist.csv"
    assert head["source_sha256"] == hashlib.sha256(SHIPPED_CSV.read_bytes()).hexdigest()
    fresh = load_winglet("crj700")
    rng = np.random.default_rng(6)
    args = (rng.uniform(-2, 4, 300) * DEG, rng.uniform(0.31, 0.79, 300), rng.uniform(-20, 20, 300))
    for x, y in zip(saved.delta(*args), fresh.delta(*args), strict=True):
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-13)


@pytest.mark.skipif(not (REAL_TABLES and SHIPPED_CSV.is_file()),
                    reason="wing-body tables or winglet data not generated yet")
def test_regenerating_reproduces_the_shipped_files(tmp_path: Path) -> None:
    data_path, fit_path = generate(AERO, out_dir=tmp_path)
    assert data_path.read_bytes() == SHIPPED_CSV.read_bytes()
    regenerated, shipped = WingletFit.load(fit_path), WingletFit.load(SHIPPED_FIT)
    # The fit is a least-squares solution: LAPACK and BLAS builds round it differently,
    # amplified by the design's conditioning (measured: 1.1e-9 relative on one of the 270
    # coefficients between numpy 2.x builds), so the coefficients agree to 1e-7; the
    # fitted increments, what the model uses, to 1e-12 absolute (they are up to 0.04;
    # measured 5e-14).
    np.testing.assert_allclose(regenerated.coefficients, shipped.coefficients, rtol=1e-7,
                               atol=1e-15)
    rng = np.random.default_rng(6)
    args = (rng.uniform(-2, 4, 3000) * DEG, rng.uniform(0.31, 0.79, 3000),
            rng.uniform(-20, 20, 3000))
    for x, y in zip(regenerated.delta(*args), shipped.delta(*args), strict=True):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)
    # the original winglet's rows are the baseline tables (to the 9 digits written)
    frame = load_winglet_data(SHIPPED_CSV).frame
    ref = frame[frame["twist_deg"] == TWIST_REF_DEG]
    assert len(ref) == 5 * 7
    cl, cd, cm = baseline_from_tables(AERO)(ref["alpha_deg"].to_numpy(), ref["mach"].to_numpy())
    np.testing.assert_allclose(ref["CL"], cl, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(ref["CD"], cd, rtol=1e-8)
    np.testing.assert_allclose(ref["CM"], cm, rtol=1e-8, atol=1e-12)


def test_generator_baseline_rows_and_seed() -> None:
    a = winglet_samples(standin_baseline)
    b = winglet_samples(standin_baseline)
    pd.testing.assert_frame_equal(a, b)
    ref = a[a["twist_deg"] == TWIST_REF_DEG]
    cl, cd, cm = standin_baseline(ref["alpha_deg"].to_numpy(), ref["mach"].to_numpy())
    np.testing.assert_array_equal(ref["CL"], cl)
    np.testing.assert_array_equal(ref["CD"], cd)
    np.testing.assert_array_equal(ref["CM"], cm)
    other = winglet_samples(standin_baseline, seed=1)
    assert not np.array_equal(other["CD"], a["CD"])


# ---------------------------------------------------------------- malformed files


def _write(path: Path, frame: pd.DataFrame) -> Path:
    path.write_text(f"# test file\n# twist_ref_deg = {TWIST_REF_DEG}\n" + frame.to_csv(index=False))
    return path


@pytest.fixture(scope="module")
def good_frame(data) -> pd.DataFrame:
    return data.frame.copy()


def test_missing_condition(good_frame: pd.DataFrame, tmp_path: Path) -> None:
    path = _write(tmp_path / "four_conditions.csv", good_frame[good_frame["mach"] != 0.79])
    with pytest.raises(TableError, match=r"four_conditions\.csv: 4 Mach condition.*order 4 "
                                         r"needs at least 5"):
        load_winglet_data(path)
    assert load_winglet_data(path, order_mach=3).conditions.shape == (4, 2)
    with pytest.raises(TableError, match="4 Mach condition"):
        fit_winglet(load_winglet_data(path, order_mach=3), order_mach=4)


def test_too_small_twist_range(good_frame: pd.DataFrame, tmp_path: Path) -> None:
    path = _write(tmp_path / "narrow.csv", good_frame[good_frame["twist_deg"].abs() <= 5.0])
    with pytest.raises(TableError, match=r"narrow\.csv: condition .* covers twist_deg -5 \.\.\. 5; "
                                         r"the fit needs the twist range -20 \.\.\. 20"):
        load_winglet_data(path)
    few = _write(tmp_path / "few.csv", good_frame[good_frame["twist_deg"].isin([-20, TWIST_REF_DEG,
                                                                                 20])])
    with pytest.raises(TableError, match=r"few\.csv: .* 3 twist value.*order 4 needs at least 5"):
        load_winglet_data(few)


def test_missing_column_nan_duplicates_and_holes(good_frame: pd.DataFrame,
                                                 tmp_path: Path) -> None:
    path = _write(tmp_path / "no_cm.csv", good_frame.drop(columns="CM"))
    with pytest.raises(TableError, match=r"no_cm\.csv: missing column\(s\) CM"):
        load_winglet_data(path)
    bad = good_frame.copy()
    bad.loc[17, "CD"] = np.nan
    with pytest.raises(TableError, match=r"with_nan\.csv: non-finite .* column CD \(data row 18\)"):
        load_winglet_data(_write(tmp_path / "with_nan.csv", bad))
    text = good_frame.copy().astype(object)
    text.loc[3, "CL"] = "abc"
    with pytest.raises(TableError, match=r"text\.csv: non-finite or non-numeric value 'abc'"):
        load_winglet_data(_write(tmp_path / "text.csv", text))
    dup = pd.concat([good_frame, good_frame.iloc[[5]]])
    with pytest.raises(TableError, match=r"dup\.csv: duplicate sample"):
        load_winglet_data(_write(tmp_path / "dup.csv", dup))
    hole = good_frame.drop(index=40)
    row = good_frame.loc[40]
    combo = rf"\({row['alpha_deg']:g}, {row['twist_deg']:g}\)"
    with pytest.raises(TableError, match=rf"hole\.csv: condition .* misses 1 .*{combo}"):
        load_winglet_data(_write(tmp_path / "hole.csv", hole))
    extra = good_frame.assign(CY=0.0)
    with pytest.raises(TableError, match=r"extra\.csv: unknown column\(s\) CY"):
        load_winglet_data(_write(tmp_path / "extra.csv", extra))
    with pytest.raises(TableError, match="order_twist must be an integer >= 1"):
        fit_winglet(load_winglet_data(_write(tmp_path / "ok.csv", good_frame)), order_twist=0)


# ---------------------------------------------------------------- figures


def curves(ax) -> list:
    """The data and fit lines of an axes (without the reference guide lines)."""
    return [line for line in ax.lines if line.get_gid() != GUIDE]


def test_figures(fit: WingletFit, data) -> None:
    n_cond, n_twist = len(CRJ700_CONDITIONS), len(TWIST_DEG)
    fig = plot_winglet_coefficients(fit, data, alpha_deg=2.0)
    assert len(fig.axes) == 3
    for ax in fig.axes:
        assert len(curves(ax)) == 2 * n_cond
        markers = curves(ax)[n_cond:]
        assert [len(line.get_xdata()) for line in markers] == [n_twist] * n_cond
        assert all(line.get_linestyle() == "None" for line in markers)
    # the fitted line passes through the fitted value at the reference twist
    line = curves(fig.axes[1])[0]
    assert np.interp(TWIST_REF_DEG, line.get_xdata(), line.get_ydata()) == pytest.approx(
        fit.reference_coefficients(2.0, 0.31)[1], rel=1e-4)
    fig2 = plot_winglet_changes(fit, alpha_deg=2.0)
    # three axes since the figure shows the pitching-moment increment too (issue #16 item 3)
    assert len(fig2.axes) == 3 and all(len(curves(ax)) == n_cond for ax in fig2.axes)
    residuals = plot_winglet_residuals(fit, data)
    assert len(residuals.axes) == 3
    assert sum(len(line.get_xdata()) for line in curves(residuals.axes[1])) == len(data.frame)
    fig3 = plot_winglet_changes(fit, data, alpha_deg=2.0, mach=[0.66, 0.79])
    assert all(len(curves(ax)) == 4 for ax in fig3.axes)
    # at the reference twist the relative change is zero
    d_cd = curves(fig3.axes[0])[1]
    at_ref = np.interp(TWIST_REF_DEG, d_cd.get_xdata(), d_cd.get_ydata())
    assert at_ref == pytest.approx(0.0, abs=1e-3)
    with pytest.raises(ValueError, match="alpha_deg = 2.5"):
        plot_winglet_changes(fit, alpha_deg=2.5)
    history = pd.DataFrame({
        "altitude_ft": np.tile(np.arange(5000.0, 36000.0, 1000.0), 3),
        "twist_deg": np.repeat([-2.67, -8.0, 5.0], 31),
        "strategy": np.repeat(["fixed", "min_fuel", "min_time"], 31),
    })
    fig4 = plot_twist_schedule(history)
    (ax,) = fig4.axes
    assert [line.get_label() for line in ax.lines] == ["fixed", "min_fuel", "min_time"]
    assert all(len(line.get_xdata()) == 31 for line in ax.lines)
    assert len(plot_twist_schedule(history.drop(columns="strategy")).axes[0].lines) == 1
    with pytest.raises(ValueError, match="twist_deg"):
        plot_twist_schedule(history.drop(columns="twist_deg"))


def test_twist_terms_then_delta_at_equal_delta_bit_for_bit(fit: WingletFit) -> None:
    """The split evaluation a trim uses (the α-independent terms once, then each α) gives
    exactly the numbers of delta(): flat points, candidate axes, scalars, both policies;
    and the aerodynamic model gives the same coefficients from either."""
    rng = np.random.default_rng(5)
    n = 300
    alpha = rng.uniform(-6.0, 14.0, n) * DEG  # beyond the fitted α range on both sides
    mach = rng.uniform(0.2, 0.9, n)  # beyond the fitted Mach range on both sides
    twist = rng.uniform(-25.0, 25.0, n)  # beyond the fitted twist range on both sides
    cases = [(alpha, mach, twist), (alpha, mach, rng.uniform(-25.0, 25.0, (4, 1))),
             (alpha[:3], 0.7, 1.5), (0.05, 0.7, 1.5), (np.tile(alpha, (2, 1)), mach, twist)]
    for policy in ("clip", "nan"):
        for a, m, t in cases:
            direct = fit.delta(a, m, t, policy=policy)
            split = fit.delta_at(fit.twist_terms(m, t, policy=policy), a)
            for d, s in zip(direct, split, strict=True):
                assert d.shape == s.shape
                assert np.array_equal(d, s, equal_nan=True)
    terms = fit.twist_terms(mach, twist, policy="clip")
    idx = np.arange(0, n, 3)
    for d, s in zip(fit.delta(alpha[idx], mach[idx], twist[idx], policy="clip"),
                    fit.delta_at(terms, alpha[idx], idx), strict=True):
        assert np.array_equal(d, s)
    with pytest.raises(TableError, match="twist_deg"):
        fit.twist_terms(mach, twist, policy="raise")
