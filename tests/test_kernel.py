"""The compiled trim kernel (perfbox.trim.kernel) against the numpy reference solver.

The numpy path (perfbox.trim.solver.newton_batch on Problem.evaluate) is the reference:
the kernel runs the same damped Newton iteration on the same residuals, Jacobian and
table lookups, point by point. Both stop when every scaled residual is below 1e-10, so
converged unknowns of the two paths may differ by what rounding does to the last Newton
step: about 1e-10 of the (well-conditioned) Jacobian's inverse, i.e. ~1e-9 relative at
most. The tests allow rtol = 1e-9 (atol 1e-12 rad for the angles, 1e-6 N for thrust);
measured on the CRJ700 (numba 0.68.1, numpy 2.4, x86-64) the two paths agree exactly
(max difference 0.0, same iteration counts), since the operations are the same in the
same order. The converged flags must be identical.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from kernel_compare import both as _both

import perfbox
from perfbox import compiled
from perfbox.errors import PerfboxError
from perfbox.trim import kernel
from perfbox.trim.assembly import SpeedLaw, TrimCondition, TrimKind, assemble, solve_trim
from perfbox.trim.balance import Problem
from perfbox.units import FT

RTOL = 1e-9  # see the module docstring
pytestmark = pytest.mark.usefixtures("kernel_choice")


@pytest.fixture(scope="module")
def ac():
    return perfbox.load_aircraft("crj700")


def _agree(ref, fast, names):
    assert np.array_equal(np.asarray(ref.converged), np.asarray(fast.converged))
    for name in names:
        a, b = np.asarray(getattr(ref, name), float), np.asarray(getattr(fast, name), float)
        atol = 1e-6 if "thrust" in name else 1e-12
        np.testing.assert_allclose(b, a, rtol=RTOL, atol=atol, err_msg=name)
    np.testing.assert_array_equal(np.asarray(fast.iterations), np.asarray(ref.iterations))


def _draw(n, seed):
    rng = np.random.default_rng(seed)
    return dict(altitude_ft=rng.uniform(2000.0, 37000.0, n), cas_kt=rng.uniform(220.0, 300.0, n),
                mass_kg=rng.uniform(24000.0, 34000.0, n), isa_dev_K=rng.uniform(-15.0, 20.0, n),
                cg_pct_mac=rng.uniform(10.0, 35.0, n))


@pytest.mark.parametrize("twist", [False, True])
def test_climb_gamma_unknown(ac, twist):
    inputs = _draw(400, 1)
    if twist:
        lo, hi = ac.aero.twist_range_deg
        inputs["twist_deg"] = np.random.default_rng(2).uniform(lo, hi, 400)
    ref, fast = _both(lambda: perfbox.trim_climb(ac, **inputs, on_error="nan"))
    assert np.mean(ref.converged) > 0.9
    _agree(ref, fast, ["alpha_deg", "dstab_deg", "gamma_deg", "roc_fpm", "residual_x",
                       "residual_z", "residual_m"])


@pytest.mark.parametrize("twist", [False, True])
def test_level_thrust_unknown(ac, twist):
    inputs = _draw(300, 3)
    if twist:
        inputs["twist_deg"] = np.random.default_rng(4).uniform(-10.0, 10.0, 300)
    ref, fast = _both(lambda: perfbox.trim_level(ac, **inputs, on_error="nan"))
    assert np.mean(ref.converged) > 0.9
    _agree(ref, fast, ["alpha_deg", "dstab_deg", "thrust_N", "n1_pct", "fuel_flow_kgps"])


@pytest.mark.parametrize("twist", [False, True])
def test_accel_dvdt_and_gamma_unknowns(ac, twist):
    inputs = _draw(300, 5)
    if twist:
        inputs["twist_deg"] = np.random.default_rng(6).uniform(-10.0, 10.0, 300)
    vs = np.random.default_rng(7).uniform(0.0, 1500.0, 300)
    ref, fast = _both(lambda: perfbox.trim_accel(ac, vs_fpm=vs, **inputs,
                                                    on_error="nan"))  # dV/dt unknown
    _agree(ref, fast, ["alpha_deg", "dstab_deg", "dvdt_kt_per_s"])
    ref, fast = _both(lambda: perfbox.trim_accel(ac, dvdt_kt_per_s=0.5, **inputs,
                                                    on_error="nan"))  # γ
    _agree(ref, fast, ["alpha_deg", "dstab_deg", "gamma_deg"])


def _raw_condition(ac, n, seed, twist):
    """A condition past the tables' range for some points (the solver clips), with NaN."""
    rng = np.random.default_rng(seed)
    altitude = rng.uniform(0.0, 41000.0, n) * FT
    mach = rng.uniform(0.12, 0.9, n)  # slow points need α beyond the tables
    mass = rng.uniform(20000.0, 40000.0, n)
    cg = np.full(n, 25.0)
    mass[5::23] = np.nan
    cg[::17] = np.nan
    tw = rng.uniform(-25.0, 25.0, n) if twist else None  # beyond the fit: clipped
    return TrimCondition.at_speed(altitude, np.zeros(n), mass, cg, mach=mach, twist_deg=tw)


@pytest.mark.parametrize("kind", [TrimKind.RATED, TrimKind.LEVEL, TrimKind.ACCEL_VS])
@pytest.mark.parametrize("twist", [False, True])
def test_outside_the_tables_and_nan(ac, kind, twist):
    c = _raw_condition(ac, 600, 11, twist)
    law = {TrimKind.RATED: SpeedLaw(kind, on_mach=False),
           TrimKind.LEVEL: SpeedLaw(kind),
           TrimKind.ACCEL_VS: SpeedLaw(kind, vs=np.full(600, 5.0))}[kind]
    inputs = assemble(ac, c, law)
    pytest.importorskip("numba")
    kernel.set_kernel("numba")
    assert kernel.applies(Problem(ac, inputs))
    ref, fast = _both(lambda: solve_trim(ac, inputs))
    assert not ref.in_tables.all() and ref.in_tables.any()  # both kinds of point occur
    assert np.isnan(ref.alpha).any() and not ref.converged.all()
    np.testing.assert_array_equal(fast.in_tables, ref.in_tables)
    np.testing.assert_array_equal(np.isnan(fast.unknowns), np.isnan(ref.unknowns))
    _agree(ref, fast, ["alpha", "dstab", "gamma", "dvdt", "thrust"])


def test_newton_alone_without_fallback(ac):
    # the points the Newton iteration leaves unconverged are the same (no scipy fallback)
    c = _raw_condition(ac, 400, 12, False)
    inputs = assemble(ac, c, SpeedLaw(TrimKind.RATED, on_mach=False))
    ref, fast = _both(lambda: solve_trim(ac, inputs, fallback=False))
    assert not ref.converged.all()
    _agree(ref, fast, ["alpha", "dstab", "gamma"])
    np.testing.assert_allclose(fast.residual, ref.residual, rtol=RTOL, atol=1e-12)


def test_batch_and_single_points_are_the_same(ac):
    pytest.importorskip("numba")
    kernel.set_kernel("numba")
    inputs = _draw(50, 13)
    batch = perfbox.trim_climb(ac, **inputs, on_error="nan")
    for k in np.flatnonzero(np.isfinite(batch.alpha_deg))[:3]:
        one = perfbox.trim_climb(ac, **{name: v[k] for name, v in inputs.items()})
        assert one.alpha_deg == batch.alpha_deg[k] and one.gamma_deg == batch.gamma_deg[k]


def test_configured_and_speedbrake_trims_are_compiled(ac):
    # (their results against numpy's: tests/test_config_kernel.py)
    from perfbox.aircraft.configuration import Configuration

    pytest.importorskip("numba")
    kernel.set_kernel("numba")
    n = 4
    c = TrimCondition.at_speed(np.full(n, 3000.0), np.zeros(n), np.full(n, 30000.0),
                               np.full(n, 25.0), cas=np.full(n, 90.0),
                               config=Configuration(flap_deg=np.full(n, 20.0),
                                                    gear_down=np.zeros(n, dtype=bool),
                                                    speedbrake_deg=np.zeros(n)))
    assert kernel.applies(Problem(ac, assemble(ac, c, SpeedLaw(TrimKind.LEVEL))))
    clean = TrimCondition.at_speed(np.full(n, 9000.0), np.zeros(n), np.full(n, 30000.0),
                                   np.full(n, 25.0), cas=np.full(n, 140.0))
    law = SpeedLaw(TrimKind.PATH_SPEEDBRAKE, rating="IDLE", gamma=np.full(n, -0.06))
    assert kernel.applies(Problem(ac, assemble(ac, clean, law)))
    assert kernel.applies(Problem(ac, assemble(ac, clean, SpeedLaw(TrimKind.LEVEL))))
    kernel.set_kernel("numpy")
    assert not kernel.applies(Problem(ac, assemble(ac, c, SpeedLaw(TrimKind.LEVEL))))


# ------------------------------------------------------------------ the choice
def test_choice_by_function_and_environment(monkeypatch):
    monkeypatch.delenv(kernel.ENVIRONMENT, raising=False)
    assert perfbox.set_kernel("numpy") == "numpy" == kernel.kernel_name()
    monkeypatch.setenv(kernel.ENVIRONMENT, "numpy")
    assert kernel.set_kernel(None) == "numpy"  # the environment's choice
    monkeypatch.setenv(kernel.ENVIRONMENT, "auto")
    expected = "numba" if kernel.numba_available() else "numpy"
    assert kernel.kernel_name() == expected


def test_unknown_kernel_is_an_error(monkeypatch):
    with pytest.raises(PerfboxError, match=r"kernel = 'fortran' is not one of"):
        kernel.set_kernel("fortran")
    kernel.set_kernel(None)
    monkeypatch.setenv(kernel.ENVIRONMENT, "gpu")
    with pytest.raises(PerfboxError, match=r"PERFBOX_KERNEL = 'gpu' is not one of"):
        kernel.kernel_name()
    with pytest.raises(PerfboxError, match="PERFBOX_KERNEL"):
        perfbox.trim_climb("crj700", altitude_ft=10000.0, cas_kt=250.0, mass_kg=30000.0)


def test_numba_missing(monkeypatch):
    monkeypatch.setattr(compiled, "numba_available", lambda: False)
    monkeypatch.delenv(kernel.ENVIRONMENT, raising=False)
    with pytest.raises(PerfboxError, match=r"needs the numba package.*perfbox\[fast\]"):
        kernel.set_kernel("numba")
    assert kernel.set_kernel("auto") == "numpy"
    kernel.set_kernel(None)
    monkeypatch.setenv(kernel.ENVIRONMENT, "numba")
    with pytest.raises(PerfboxError, match="PERFBOX_KERNEL = 'numba' needs the numba"):
        kernel.kernel_name()


def test_import_does_not_load_numba():
    code = ("import sys, perfbox, perfbox.trim, perfbox.trim.kernel; "
            "perfbox.set_kernel('numpy'); "
            "perfbox.trim_climb('crj700', altitude_ft=10000.0, cas_kt=250.0, mass_kg=3e4); "
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("name", ["numpy", "numba"])
def test_a_nan_mass_leaves_the_other_level_trims_to_newton(ac, name):
    """The thrust step limit is 0.1 of the heaviest weight of the batch: a NaN mass (which
    cannot be trimmed) must not make it NaN for every point, which sent the whole batch to
    the per-point scipy fallback."""
    if name == "numba":
        pytest.importorskip("numba")
    kernel.set_kernel(name)
    n = 40
    mass = np.full(n, 30000.0)
    mass[5] = np.nan
    c = TrimCondition.at_speed(np.full(n, 35000.0 * FT), np.zeros(n), mass, np.full(n, 25.0),
                               mach=np.full(n, 0.77))
    sol = solve_trim(ac, assemble(ac, c, SpeedLaw(TrimKind.LEVEL)), fallback=False)
    others = np.arange(n) != 5
    assert sol.converged[others].all() and not sol.converged[5]
    single = solve_trim(ac, assemble(ac, c.take(np.array([0])), SpeedLaw(TrimKind.LEVEL)))
    np.testing.assert_allclose(sol.thrust[others], single.thrust[0], rtol=1e-9)
