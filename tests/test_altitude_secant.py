"""The secant step on an acceleration's Picard altitudes (perfbox.flight.altitude_secant).

References from outside the code: the closed-form discrete solution of rates linear in the
altitude (on which one secant step from any start lands exactly, the secant of a linear
rate being its derivative), and the same flights flown with plain Picard steps (the fixed
point, and so the answer, is the same; only the passes differ).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox.flight import altitude_secant, compiled_accel, compiled_climb, compiled_level, sweep

pytestmark = pytest.mark.usefixtures("kernel_choice")

# rates per unit of CAS linear in the altitude, F_q = P_q + Q_q h (t, x, m, h)
P = np.array([0.4, 60.0, -0.3, 2.0])  # [s, m, kg, m per m/s]
Q = np.array([2e-4, 3e-2, -1e-4, 4e-2])  # [per m]


def _integrated(s: np.ndarray, h_at: np.ndarray, start: np.ndarray, euler: bool
                ) -> np.ndarray:
    """One pass: the rates at the altitudes ``h_at`` integrated over ``s`` from ``start``."""
    f = P[:, None, None] + Q[:, None, None] * h_at[None]
    ds = np.diff(s, axis=1)
    inc = ds * f[:, :, :-1] if euler else 0.5 * ds * (f[:, :, :-1] + f[:, :, 1:])
    out = np.empty_like(f)
    out[:, :, 0] = start
    out[:, :, 1:] = start[:, :, None] + np.cumsum(inc, axis=2)
    return out


def _exact(s: np.ndarray, start: np.ndarray, euler: bool) -> np.ndarray:
    """The discrete fixed point, node after node: for the trapezoidal rule the altitude
    solves h_j = h_{j-1} + Δs (F_h(h_{j-1}) + F_h(h_j))/2 exactly, linear in h_j."""
    m, k = s.shape
    out = np.empty((4, m, k))
    out[:, :, 0] = start
    for j in range(1, k):
        ds = s[:, j] - s[:, j - 1]
        h0 = out[3, :, j - 1]
        if euler:
            h1 = h0 + ds * (P[3] + Q[3] * h0)
        else:
            h1 = (h0 + 0.5 * ds * (2.0 * P[3] + Q[3] * h0)) / (1.0 - 0.5 * ds * Q[3])
        out[3, :, j] = h1
        for q in range(3):
            f0, f1 = P[q] + Q[q] * h0, P[q] + Q[q] * h1
            out[q, :, j] = out[q, :, j - 1] + (ds * f0 if euler else 0.5 * ds * (f0 + f1))
    return out


@pytest.mark.parametrize("euler", [False, True], ids=["trapezoidal", "euler"])
def test_one_step_solves_rates_linear_in_the_altitude(euler: bool) -> None:
    # Two passes from arbitrary altitudes give each rate's secant, here its exact
    # derivative Q; one step from the second pass lands on the fixed point (uneven CAS
    # grids, a row whose last nodes repeat its end).
    s = np.array([[70.0, 72.0, 75.0, 77.5, 80.0, 80.0],
                  [120.0, 121.0, 123.0, 126.0, 128.0, 129.0]])
    start = np.array([[0.0, 100.0], [0.0, 5000.0], [30000.0, 25000.0], [3048.0, 6000.0]])
    h1 = start[3][:, None] + np.array([[0.0, 40.0, -30.0, 200.0, 90.0, 90.0]])
    first = _integrated(s, h1, start, euler)
    h2 = first[3]
    second = _integrated(s, h2, start, euler)
    used = np.ones(s.shape, dtype=bool)
    f1 = P[:, None, None] + Q[:, None, None] * h1[None]
    f2 = P[:, None, None] + Q[:, None, None] * h2[None]
    g = altitude_secant.slopes(f2, f1, h2, h1, used)
    moved = np.abs(h2 - h1) >= altitude_secant.MIN_CHANGE_M
    np.testing.assert_allclose(g[:, moved], np.broadcast_to(Q[:, None], g[:, moved].shape),
                               rtol=1e-7)
    out = altitude_secant.stepped(s, h2, second, g, euler)
    exact = _exact(s, start, euler)
    np.testing.assert_allclose(out, exact, rtol=1e-12, atol=1e-9)  # (rounding only)
    # the plain Picard pass is metres off the fixed point
    assert np.abs(second[3] - exact[3]).max() > 1.0


def test_no_secant_without_a_move_or_a_trimmed_node() -> None:
    f = np.ones((4, 1, 4))
    f_before = np.zeros((4, 1, 4))
    h = np.array([[1000.0, 1000.0005, 1010.0, 1020.0]])  # node 1: moved 0.5 mm
    h_before = np.full((1, 4), 1000.0)
    used = np.array([[True, True, True, False]])
    g = altitude_secant.slopes(f, f_before, h, h_before, used)
    np.testing.assert_array_equal(g[:, 0, :2], 0.0)  # (not moved, moved too little)
    np.testing.assert_allclose(g[:, 0, 2], 0.1)
    np.testing.assert_array_equal(g[:, 0, 3], 0.0)  # (not integrated)


def test_a_step_it_cannot_trust_leaves_the_picard_states() -> None:
    # a climb rate growing with the altitude fast enough that 1 - Δs G/2 < 0.5 at a node
    s = np.array([[0.0, 1.0, 2.0], [0.0, 1.0, 2.0]])
    h_at = np.full((2, 3), 3000.0)
    new = np.zeros((4, 2, 3))
    new[3] = h_at + np.array([[0.0, 10.0, 20.0]])
    g = np.zeros((4, 2, 3))
    g[3] = np.array([[0.0, 0.0, 1.5], [0.0, 1e-3, 1e-3]])  # row 0: 1 - 0.75 < 0.5
    g[0] = 1e-3
    out = altitude_secant.stepped(s, h_at, new, g, False)
    np.testing.assert_array_equal(out[:, 0], new[:, 0])
    assert not np.array_equal(out[:, 1], new[:, 1])


SCENARIOS = pd.DataFrame({
    "mass_kg": [30000.0, 33000.0, 27000.0, 31000.0, 29000.0],
    "cas2_kt": [290.0, 270.0, 310.0, 300.0, 320.0],
    "mach": [0.77, 0.74, 0.78, 0.76, 0.75],
    "cruise_alt_ft": [35000.0, 31000.0, 37000.0, 33000.0, 34000.0],
    "isa_dev_K": [0.0, 12.0, -8.0, 5.0, 15.0],
    "wind_tail_kt": [0.0, -30.0, 25.0, 10.0, 0.0],
    "wind_gradient_kt_per_ft": [0.0, 0.001, -0.0005, 0.0, 0.002],
    "accel_vs_fpm": [1000.0, 1000.0, 1500.0, 500.0, 1000.0],
})


@pytest.mark.parametrize("compiled", [False, True], ids=["numpy", "compiled"])
@pytest.mark.parametrize("strategy", ["fixed", "min_time"])
def test_the_secant_step_moves_the_passes_not_the_answer(
        ac: Any, monkeypatch: pytest.MonkeyPatch, strategy: str, compiled: bool) -> None:
    # The accelerations at 10,000 ft (at 500-1,500 fpm, with ΔISA and wind gradients)
    # with the secant step and with plain Picard steps: the same flights within the
    # Picard tolerance (1 g and 1 mm per node: the fuel to 5e-6 relative, the rest to
    # 1e-6), in fewer node trims (the numpy passes) or passes (the compiled ones, which
    # run where numba is used).
    if compiled and perfbox.compiled.kernel_name() != "numba":
        pytest.skip("the compiled passes need numba")
    trims = {True: 0, False: 0}
    passes = {True: 0, False: 0}
    run, one_pass = compiled_accel.run, sweep._pass
    frames = {}
    for secant in (True, False):
        with monkeypatch.context() as m:
            if not compiled:
                for module in (compiled_climb, compiled_accel, compiled_level):
                    m.setattr(module, "applies", lambda *args: False)

            def counted(*args: Any, secant: bool = secant, **kw: Any) -> Any:
                out = run(*args, **kw)
                if out is not None:
                    passes[secant] += int(out.passes.sum())  # (each scenario's)
                return out

            def trimmed(segment: Any, *args: Any, secant: bool = secant, **kw: Any) -> Any:
                if isinstance(segment, sweep.Accel):
                    trims[secant] += args[5].size  # (the nodes' rows)
                return one_pass(segment, *args, **kw)

            m.setattr(compiled_accel, "run", counted)
            m.setattr(sweep, "_pass", trimmed)
            if not secant:  # (both the numpy and the compiled passes)
                m.setattr(sweep, "_steps_altitudes", lambda *args: False)
            frames[secant] = perfbox.fly_batch(ac, SCENARIOS, strategy=strategy)
    assert (frames[True]["status"] == "ok").all()
    fuel = [c for c in frames[True].columns if c.endswith("fuel_kg")]
    numbers = [c for c in frames[True].select_dtypes("number").columns if c not in fuel]
    pd.testing.assert_frame_equal(frames[True][fuel], frames[False][fuel], check_exact=False,
                                  rtol=5e-6, atol=1e-6)
    pd.testing.assert_frame_equal(frames[True][numbers], frames[False][numbers],
                                  check_exact=False, rtol=1e-6, atol=1e-6)
    if compiled:
        assert passes[True] < passes[False]
    else:
        assert trims[True] < trims[False]


@pytest.fixture(scope="module")
def ac() -> Any:
    return perfbox.load_aircraft("crj700")
