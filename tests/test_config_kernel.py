"""The compiled trim kernel with flaps, gear and speedbrakes against the numpy reference.

The reference is the numpy path: :func:`perfbox.trim.solver.newton_batch` on
:meth:`perfbox.trim.balance.Problem.evaluate`, whose configuration increments are those
of :meth:`perfbox.aircraft.configuration.ConfigurationSet.coefficient_increments`. The
kernel (:mod:`perfbox.trim.kernel`) adds the same increments, looked up by the table
kernel's per-point cell search and blend (bit for bit numpy's, tests/test_grid_kernel.py),
with the same operations in the same order, and runs the same iteration: the unknowns,
residuals, converged flags, iteration counts and in-range flags are expected to be
identical, and are compared exactly (measured on the CRJ700, numba 0.6x, numpy 2.x,
x86-64: no difference). A whole flight through both paths is compared to 1e-9 relative,
the tolerance of tests/test_kernel.py for a chain of solves.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import perfbox
from perfbox.aircraft.configuration import Configuration
from perfbox.flight.route import builtin_route
from perfbox.tables import grid_kernel
from perfbox.trim import kernel
from perfbox.trim.assembly import SpeedLaw, TrimCondition, TrimKind, assemble, solve_trim
from perfbox.trim.balance import Problem, Unknown
from perfbox.units import DEG, FT, KT

pytestmark = pytest.mark.usefixtures("kernel_choice")

SETTINGS_DEG = (0.0, 1.0, 8.0, 20.0, 30.0, 45.0)


@pytest.fixture(scope="module")
def ac():
    return perfbox.load_aircraft("crj700")


def _both(solve):
    """``solve()`` with the numpy path and with the kernel."""
    pytest.importorskip("numba")
    kernel.set_kernel("numpy")
    ref = solve()
    kernel.set_kernel("numba")
    fast = solve()
    return ref, fast


def _identical(ref, fast):
    for name in ("unknowns", "residual", "converged", "iterations", "in_tables"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(ref, name), err_msg=name)


def _configured(ac, n, seed, *, speedbrakes=True, slow=False):
    """Points over every flap setting, gear up and down, speedbrakes retracted or out to
    the maximum, each at a speed its flaps allow (``slow``: down to 0.8 of the setting's
    1-g stall speed, where α leaves the tables), some with NaN inputs."""
    rng = np.random.default_rng(seed)
    configs = ac.configurations
    flap = rng.choice(SETTINGS_DEG, n)
    gear = rng.random(n) < 0.5
    sb = np.where(rng.random(n) < 0.5, 0.0, rng.uniform(0.0, configs.speedbrake_max_deg, n))
    mass = rng.uniform(22000.0, 34000.0, n)
    low = configs.stall_cas_kt(mass, flap) * (0.8 if slow else 1.25)
    cas_kt = rng.uniform(low, np.minimum(configs.vfe_kt(flap), 250.0))
    altitude = rng.uniform(0.0, 12000.0, n) * FT
    cg = rng.uniform(10.0, 35.0, n)
    mass[7::41] = np.nan
    cg[11::37] = np.nan
    config = Configuration(flap, gear, sb if speedbrakes else np.zeros(n))
    return TrimCondition.at_speed(altitude, rng.uniform(-15.0, 20.0, n), mass, cg,
                                  cas=cas_kt * KT, config=config)


LAWS = {
    Unknown.GAMMA: lambda n: SpeedLaw(TrimKind.RATED, on_mach=False),
    Unknown.DVDT: lambda n: SpeedLaw(TrimKind.ACCEL_VS,
                                     vs=np.random.default_rng(3).uniform(-8.0, 5.0, n)),
    Unknown.THRUST: lambda n: SpeedLaw(TrimKind.LEVEL),
}


@pytest.mark.parametrize("unknown", list(LAWS))
@pytest.mark.parametrize("fallback", [False, True])
def test_configured_trims_equal_numpy(ac, unknown, fallback):
    n = 400
    c = _configured(ac, n, 1)
    inputs = assemble(ac, c, LAWS[unknown](n))
    assert inputs.unknown is unknown
    pytest.importorskip("numba")
    kernel.set_kernel("numba")
    assert kernel.applies(Problem(ac, inputs))
    ref, fast = _both(lambda: solve_trim(ac, inputs, fallback=fallback))
    assert np.mean(ref.converged) > 0.8 and not ref.converged.all()  # (the NaN inputs)
    _identical(ref, fast)


@pytest.mark.parametrize("unknown", [Unknown.GAMMA, Unknown.THRUST])
def test_configured_trims_with_winglet_twist(ac, unknown):
    # the winglet increments of the clean coefficients, then the configuration's
    n = 300
    c = _configured(ac, n, 9)
    lo, hi = ac.aero.twist_range_deg
    c = dataclasses.replace(c, twist_deg=np.random.default_rng(10).uniform(lo, hi, n))
    inputs = assemble(ac, c, LAWS[unknown](n))
    assert inputs.twist_deg is not None and inputs.config is not None
    ref, fast = _both(lambda: solve_trim(ac, inputs, fallback=False))
    assert np.mean(ref.converged) > 0.8
    _identical(ref, fast)


def test_accel_at_a_dvdt_gamma_unknown(ac):
    n = 300
    c = _configured(ac, n, 2)
    law = SpeedLaw(TrimKind.ACCEL_DVDT, dvdt=np.full(n, -0.4))
    ref, fast = _both(lambda: solve_trim(ac, assemble(ac, c, law), fallback=False))
    assert np.mean(ref.converged) > 0.8
    _identical(ref, fast)


def _path_speedbrake(ac, n, seed):
    """Idle descents on a fixed path, flaps and gear as the speed allows, from shallow
    (speedbrakes 'retracting' below 0, the table's linear continuation) to steep (beyond
    the table's largest deflection)."""
    rng = np.random.default_rng(seed)
    configs = ac.configurations
    c = _configured(ac, n, seed, speedbrakes=False)
    gamma = rng.uniform(-0.16, -0.02, n)
    return c, SpeedLaw(TrimKind.PATH_SPEEDBRAKE, rating="IDLE", gamma=gamma), configs


@pytest.mark.parametrize("fallback", [False, True])
def test_speedbrake_unknown_equal_numpy_within_and_beyond_the_table(ac, fallback):
    n = 400
    c, law, configs = _path_speedbrake(ac, n, 4)
    inputs = assemble(ac, c, law)
    assert inputs.unknown is Unknown.SPEEDBRAKE
    pytest.importorskip("numba")
    kernel.set_kernel("numba")
    assert kernel.applies(Problem(ac, inputs))
    ref, fast = _both(lambda: solve_trim(ac, inputs, fallback=fallback))
    top = configs.tables["speedbrake_cd"].grids[0][-1]
    sb = ref.unknowns[2][ref.converged]
    assert (sb > top).any() and (sb < 0.0).any() and ((sb > 0.0) & (sb < top)).any()
    _identical(ref, fast)


def test_speedbrake_unknown_starting_retracted(ac):
    # a start at exactly 0: the speedbrakes' deflection slopes alone at the first
    # evaluation (ConfigurationSet._lookup's branch without a deflection)
    n = 200
    c, law, _ = _path_speedbrake(ac, n, 5)
    inputs = assemble(ac, c, law)
    x0 = np.full((3, n), np.nan)
    x0[2] = 0.0
    ref, fast = _both(lambda: solve_trim(ac, inputs, x0=x0, fallback=False))
    assert np.mean(ref.converged) > 0.8
    _identical(ref, fast)


@pytest.mark.parametrize("unknown", [Unknown.GAMMA, Unknown.THRUST])
def test_out_of_the_tables(ac, unknown):
    # slow points (α beyond the tables) and low Mach (below the flap and gear tables'
    # 0.2 near the ground)
    n = 500
    c = _configured(ac, n, 6, slow=True)
    inputs = assemble(ac, c, LAWS[unknown](n))
    assert (inputs.mach < 0.2).any()
    ref, fast = _both(lambda: solve_trim(ac, inputs, fallback=False))
    assert not ref.in_tables.all() and ref.in_tables.any()
    flown = ref.converged & ~ref.in_tables
    assert flown.any()  # solved outside the tables (clipped)
    _identical(ref, fast)


def test_gear_increments_before_the_iteration(ac):
    # the gear's increments and in-range flags, looked up once per point, are those of
    # ConfigurationSet._lookup (flaps up, speedbrakes in: the gear's terms alone), inside
    # and outside the table's Mach range (the clean tables share it on the CRJ700, so the
    # trims cannot tell the gear's flag apart)
    pytest.importorskip("numba")
    kernel.set_kernel("numba")
    configs = ac.configurations
    lo, hi = configs._gear.grids[0][0], configs._gear.grids[0][-1]
    mach = np.array([lo - 0.05, lo, 0.5 * (lo + hi), hi, hi + 0.05, np.nan, 0.3, 0.7])
    gear = np.array([True, True, True, True, True, True, False, False])
    n = mach.size
    config = Configuration(np.zeros(n), gear, np.zeros(n))
    values, _, _, inside = configs._lookup(np.full(n, 0.05), mach, config, np.zeros(n),
                                           "clip", False)
    rows = kernel._gear_rows(configs, mach, gear)
    for k in range(3):
        np.testing.assert_array_equal(rows[k], np.where(gear, values[k], 0.0))
    np.testing.assert_array_equal(rows[3] != 0.0, inside)
    assert not inside.all() and inside.any()


def test_one_point_alone_equals_it_in_a_batch(ac):
    pytest.importorskip("numba")
    kernel.set_kernel("numba")
    c = _configured(ac, 60, 7)
    law = LAWS[Unknown.THRUST](60)
    batch = solve_trim(ac, assemble(ac, c, law))
    for k in np.flatnonzero(batch.converged)[:4]:
        one = solve_trim(ac, assemble(ac, c.take(np.array([k])), law))
        np.testing.assert_array_equal(one.unknowns[:, 0], batch.unknowns[:, k])


def test_one_compiled_signature(ac):
    # clean and configured trims, each third unknown, share the driver's one signature
    n = 50
    c, law, _ = _path_speedbrake(ac, n, 8)
    pytest.importorskip("numba")
    kernel.set_kernel("numba")
    solve_trim(ac, assemble(ac, c, law))
    for make in LAWS.values():
        solve_trim(ac, assemble(ac, c, make(n)))
    perfbox.trim_climb(ac, altitude_ft=10000.0, cas_kt=250.0, mass_kg=30000.0)
    assert len(kernel._compiled().signatures) == 1


def test_whole_flight_the_same_under_both_kernels(ac):
    profile = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
    route = builtin_route("cyul_kdca_arrival")
    ref, fast = _both(lambda: perfbox.fly(ac, profile, mass_kg=30000.0, route=route))
    a, b = ref.history, fast.history
    assert list(a.columns) == list(b.columns) and len(a) == len(b)
    assert (a["flap_deg"] > 0.0).any() and a["gear_down"].any()  # an approach was flown
    for name in a.columns:
        if a[name].dtype.kind in "fiub":
            np.testing.assert_allclose(b[name].to_numpy(float), a[name].to_numpy(float),
                                       rtol=1e-9, atol=1e-12, err_msg=name)
        else:
            assert (a[name] == b[name]).all(), name


def test_the_kernel_point_bounds_are_the_groups(ac):
    # grid_kernel._inside_one against GridGroup._bounds at the edges of the flap tables,
    # within and just beyond their 1e-9 relative tolerance, and NaN
    if kernel.numba_available():
        grid_kernel._compiled()  # (the compiled function, else the plain one)
    group = ac.configurations._flaps
    packed = grid_kernel.packed(group)
    (f0, f1), (a0, a1), (m0, m1) = ((g[0], g[-1]) for g in group.grids)
    eps_in, eps_out = 0.5e-9, 2e-9
    points = [(f0, a0 - eps_in * (a1 - a0), m0), (f0, a0 - eps_out * (a1 - a0), m0),
              (f1, a1, m1 + eps_in * (m1 - m0)), (f1, a1, m1 + eps_out * (m1 - m0)),
              (20.0 * DEG, 0.1, np.nan), (np.nan, 0.1, 0.3), (20.0 * DEG, 0.1, 0.3)]
    coords = [np.array(axis, dtype=float) for axis in zip(*points, strict=True)]
    expected = group._bounds(coords)[1]
    assert expected.any() and not expected.all()
    for inside, point in zip(expected, points, strict=True):
        x = np.array(point, dtype=float)
        assert grid_kernel._inside_one(x, packed.grids, packed.starts, packed.sizes) == inside
