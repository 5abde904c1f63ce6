"""The compiled N1 inverse (perfbox.aircraft.engine_kernel) against EngineModel's numpy one.

``EngineModel.n1_for_thrust`` under ``set_kernel("numpy")`` is the reference. The
compiled path finds the same (h, M, ΔISA) cells, forms the same corner weights and
sums, bisects the same N1 columns and interpolates in the same order, so its N1 must
equal numpy's bit for bit (NaN where numpy has NaN), under every policy, and a refused
point must raise numpy's error with its message.
"""

from __future__ import annotations

import numpy as np
import pytest
from kernel_compare import both as _both

import perfbox
from perfbox import compiled
from perfbox.errors import EnvelopeError, TableError

pytest.importorskip("numba")
pytestmark = pytest.mark.usefixtures("kernel_choice")


@pytest.fixture(scope="module")
def engine():
    return perfbox.load_aircraft("crj700").engine


def _points(engine, n: int, seed: int, outside: bool):
    """Random points over the thrust table's (h, M, ΔISA) range (beyond it by 10 % of
    each span when ``outside``) and thrusts over the engine's range at each."""
    rng = np.random.default_rng(seed)
    spans = (engine.altitude_range_m, engine.mach_range, engine.isa_dev_range_K)
    widen = 0.1 if outside else 0.0
    h, m, d = (rng.uniform(lo - widen * (hi - lo), hi + widen * (hi - lo), n)
               for lo, hi in spans)
    compiled.set_kernel("numpy")
    low, high = engine.thrust_limits(np.clip(h, *spans[0]), np.clip(m, *spans[1]),
                                     np.clip(d, *spans[2]))
    margin = 0.1 * (high - low) if outside else 0.0
    f = rng.uniform(low - margin, high + margin)
    return h, m, d, f


@pytest.mark.parametrize("policy", ["clip", "nan"])
@pytest.mark.parametrize("outside", [False, True])
def test_n1_equals_numpy_bit_for_bit(engine, policy, outside):
    h, m, d, f = _points(engine, 3000, seed=3, outside=outside)
    if outside:
        h[:3] = np.nan
        f[3:6] = np.nan
    ref, got = _both(lambda: engine.n1_for_thrust(h, m, d, f, policy=policy))
    assert np.array_equal(ref, got, equal_nan=True)
    # the case is not vacuous: out-of-range points exist and, under "nan", are NaN
    assert np.isnan(ref).any() == (outside and policy == "nan" or outside)


def test_n1_on_the_nodes_and_broadcast(engine):
    """At the table's own nodes (cell boundaries, N1 node thrusts) and with broadcast
    arguments (a scalar thrust against a column of Mach numbers)."""
    alt = np.asarray(engine._thrust.grids[0])
    mach = np.asarray(engine._thrust.grids[1])
    compiled.set_kernel("numpy")
    nodes, _ = engine.thrust_at_n1_nodes(alt[1], mach[1], 0.0)
    ref, got = _both(lambda: engine.n1_for_thrust(alt[1], mach[1], 0.0, nodes[0],
                                                  policy="clip"))
    assert np.array_equal(ref, got)
    np.testing.assert_allclose(got, engine._n1_nodes, rtol=0, atol=1e-9)  # the inverse
    ref, got = _both(lambda: engine.n1_for_thrust(9000.0, mach[:, None], 0.0, 20000.0,
                                                  policy="clip"))
    assert got.shape == (mach.size, 1) and np.array_equal(ref, got)
    ref, got = _both(lambda: engine.n1_for_thrust(9000.0, 0.78, 0.0, 20000.0, policy="clip"))
    assert np.ndim(got) == 0 and ref == got


def test_refusals_raise_numpys_errors(engine):
    lo, hi = engine.altitude_range_m
    messages = []
    for name in ("numpy", "numba"):
        compiled.set_kernel(name)
        with pytest.raises(TableError) as err:
            engine.n1_for_thrust(np.array([5000.0, hi + 500.0]), 0.5, 0.0, 20000.0)
        messages.append(str(err.value))
        with pytest.raises(EnvelopeError, match="outside the engine's range") as err:
            engine.n1_for_thrust(9000.0, 0.78, 0.0, 1e7)
        messages.append(str(err.value))
    assert messages[:2] == messages[2:]
    # in range, "raise" returns the compiled N1, equal to numpy's
    ref, got = _both(lambda: engine.n1_for_thrust(9000.0, 0.78, 0.0, 12000.0))
    assert ref == got


@pytest.mark.parametrize("n", [1, 37, 1000])
@pytest.mark.parametrize("rating", ["MCL", "MCR", "IDLE"])
def test_rated_thrust_and_fuel_flow_equal_numpys_two_lookups(engine, rating, n):
    """The fused rating + thrust/fuel-flow lookup against numpy's n1_rating then
    thrust_and_fuel_flow (under 256 points and above, where the rating lookup's numpy
    path changes), bit for bit, the table's edges included."""
    rng = np.random.default_rng(n)
    spans = (engine.altitude_range_m, engine.mach_range, engine.isa_dev_range_K)
    h, m, d = (rng.uniform(lo, hi, n) for lo, hi in spans)
    h[:1], m[-1:] = spans[0][1], spans[1][0]  # on the grids' ends

    def numpy_way():
        n1 = engine.n1_rating(rating, h, m, d)
        thrust, fuel = engine.thrust_and_fuel_flow(h, m, d, n1, policy="clip")
        return n1, thrust, fuel

    compiled.set_kernel("numpy")
    ref = numpy_way()
    assert all(np.array_equal(a, b) for a, b in
               zip(ref, engine.rated_thrust_and_fuel_flow(rating, h, m, d), strict=True))
    compiled.set_kernel("numba")
    got = engine.rated_thrust_and_fuel_flow(rating, h, m, d)
    for a, b in zip(ref, got, strict=True):
        assert np.array_equal(a, b)


def test_rated_thrust_outside_the_rating_table_raises_numpys_error(engine):
    lo, hi = engine.altitude_range_m
    h = np.array([5000.0, hi + 100.0])
    m, d = np.full(2, 0.5), np.zeros(2)
    messages = []
    for name in ("numpy", "numba"):
        compiled.set_kernel(name)
        with pytest.raises(TableError) as err:
            engine.rated_thrust_and_fuel_flow("MCL", h, m, d)
        messages.append(str(err.value))
    assert messages[0] == messages[1]


@pytest.mark.parametrize("idle", [False, True])
@pytest.mark.parametrize("n", [1, 29, 600])
def test_level_state_equals_numpys_lookups(engine, idle, n):
    """The fused engine state of a thrust-unknown trim (N1 of the thrust, thrust and
    fuel flow there, N1 of MCR, the idle thrust) against numpy's separate lookups, bit
    for bit, thrusts beyond the engine's range (clipped N1) included."""
    rng = np.random.default_rng(100 + n)
    spans = (engine.altitude_range_m, engine.mach_range, engine.isa_dev_range_K)
    h, m, d = (rng.uniform(lo, hi, n) for lo, hi in spans)
    compiled.set_kernel("numpy")
    low, high = engine.thrust_limits(h, m, d)
    f = rng.uniform(low - 0.1 * (high - low), high + 0.1 * (high - low))

    def numpy_way():
        n1 = engine.n1_for_thrust(h, m, d, f, policy="clip")
        thrust, fuel = engine.thrust_and_fuel_flow(h, m, d, n1, policy="clip")
        n1_mcr = engine.n1_rating("MCR", h, m, d)
        idle_thrust = (engine.thrust(h, m, d, engine.n1_rating("IDLE", h, m, d), policy="clip")
                       if idle else None)
        return n1, thrust, fuel, n1_mcr, idle_thrust

    ref = numpy_way()
    compiled.set_kernel("numba")
    got = engine.level_state(h, m, d, f, idle=idle)
    for a, b in zip(ref, got, strict=True):
        assert (a is None and b is None) or np.array_equal(a, b)
    with pytest.raises(TableError):
        engine.level_state(np.append(h, 1e5), np.append(m, 0.5), np.append(d, 0.0),
                           np.append(f, 1e4), idle=idle)
