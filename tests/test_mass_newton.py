"""The Newton step on a climb's Picard masses (perfbox.flight.mass_newton).

References from outside the code: the closed-form discrete solutions of a mass rate linear
in the mass (on which one Newton step from any start lands exactly), central finite
differences of the trim's path angle in the mass, and the same flights flown with plain
Picard steps (the fixed point, and so the answer, is the same; only the passes differ).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox.flight import compiled_accel, compiled_climb, compiled_level, mass_newton, sweep
from perfbox.trim.api import condition
from perfbox.trim.assembly import SpeedLaw, TrimKind, assemble, solve_trim
from perfbox.trim.balance import Problem

pytestmark = pytest.mark.usefixtures("kernel_choice")


@pytest.fixture(scope="module")
def ac() -> Any:
    return perfbox.load_aircraft("crj700")


@pytest.mark.parametrize("euler", [False, True], ids=["trapezoidal", "euler"])
def test_one_step_solves_a_mass_rate_linear_in_the_mass(euler: bool) -> None:
    # dm/dh = F(m) = a - b m: the discrete trapezoidal fixed point is
    # m_j = (m_{j-1} (1 - b Δh/2) + a Δh) / (1 + b Δh/2), Euler's m_j = m_{j-1} + Δh F(m_{j-1}).
    # From any masses the pass integrates F at, one linearised step (G = -b, exact for a
    # linear F) lands on it.
    a, b = -0.02, 1e-6  # [kg/m], [1/m]
    s = np.array([[0.0, 300.0, 700.0, 1000.0, 1500.0, 1500.0],
                  [0.0, 500.0, 1000.0, 1500.0, 2000.0, 2500.0]])
    m0 = np.array([30000.0, 25000.0])
    exact = np.empty_like(s)
    exact[:, 0] = m0
    for j in range(1, s.shape[1]):
        ds = s[:, j] - s[:, j - 1]
        if euler:
            exact[:, j] = exact[:, j - 1] + ds * (a - b * exact[:, j - 1])
        else:
            exact[:, j] = (exact[:, j - 1] * (1 - 0.5 * b * ds) + a * ds) / (1 + 0.5 * b * ds)
    mass_at = m0[:, None] + np.array([[0.0, -50.0, 20.0, -300.0, 10.0, 10.0]])  # any start
    f = a - b * mass_at
    ds = np.diff(s, axis=1)
    steps = ds * f[:, :-1] if euler else 0.5 * ds * (f[:, :-1] + f[:, 1:])
    mass_new = np.concatenate((m0[:, None], m0[:, None] + np.cumsum(steps, axis=1)), axis=1)
    out = mass_newton.corrected(s, mass_at, mass_new, np.full(s.shape, -b), euler)
    np.testing.assert_allclose(out, exact, rtol=1e-13)  # (rounding only)
    # the plain Picard step is off by about b Δh times the start's error
    assert np.abs(mass_new - exact).max() > 1e-3


def test_a_step_it_cannot_trust_leaves_the_picard_masses() -> None:
    # a fuel rate growing with the mass fast enough that 1 - Δh G / 2 < 0.5 at a node
    s = np.array([[0.0, 1000.0, 2000.0], [0.0, 1000.0, 2000.0]])
    mass_at = np.full((2, 3), 30000.0)
    mass_new = mass_at - np.array([[0.0, 10.0, 20.0]])
    g = np.array([[0.0, 0.0, 1.5e-3], [0.0, 1e-5, 1e-5]])  # row 0: 1 - 0.75 < 0.5
    out = mass_newton.corrected(s, mass_at, mass_new, g, False)
    np.testing.assert_array_equal(out[0], mass_new[0])
    assert not np.array_equal(out[1], mass_new[1])


def test_the_unknowns_slopes_are_the_trims_derivatives_in_the_mass(ac: Any) -> None:
    # Climb trims at MCL, with ΔISA, a wind gradient and a CG off the reference, against
    # central differences of the solved unknowns over ±5 kg (truncation ~ 1e-9 relative;
    # the trims converge to 1e-10 in the residuals, ~1e-10 rad: tolerance 1e-3 relative).
    h = np.array([6000.0, 15000.0, 27000.0, 36000.0])
    mass = np.array([27000.0, 30000.0, 33000.0, 29000.0])
    kw = dict(altitude_ft=h, cas_kt=np.array([250.0, 290.0, 290.0, 270.0]), isa_dev_K=8.0,
              cg_pct_mac=30.0, extra={"wind_gradient": 0.001})
    law = SpeedLaw(TrimKind.RATED, on_mach=False, rating="MCL")

    def solved(m: np.ndarray) -> tuple[Any, Any]:
        c, _, _ = condition(ac, mass_kg=m, **kw)
        inputs = assemble(ac, c, law)
        return inputs, solve_trim(ac, inputs)

    inputs, sol = solved(mass)
    problem = Problem(ac, inputs)
    _, jac = problem.fun_jac(sol.unknowns, np.arange(h.size))
    slope = mass_newton.unknowns_slope(
        jac, sol.unknowns[2], problem.kv1, inputs.wind_factor,
        0.0 if problem.inertia is None else problem.inertia, problem.weight, inputs.mass)
    up, down = solved(mass + 5.0)[1], solved(mass - 5.0)[1]
    central = (up.unknowns - down.unknowns) / 10.0  # (α, δ_stab, γ) per kg
    assert np.all(central[2] < 0.0) and np.all(central[0] > 0.0)  # heavier: flatter, higher α
    for row in range(3):
        np.testing.assert_allclose(slope[row], central[row], rtol=1e-3,
                                   atol=1e-3 * np.abs(central[row]).max())


SCENARIOS = pd.DataFrame({
    "mass_kg": [30000.0, 33000.0, 27000.0, 31000.0],
    "cas2_kt": [290.0, 270.0, 310.0, 300.0],
    "mach": [0.77, 0.74, 0.78, 0.76],
    "cruise_alt_ft": [35000.0, 31000.0, 37000.0, 33000.0],
    "isa_dev_K": [0.0, 12.0, -8.0, 5.0],
    "wind_tail_kt": [0.0, -30.0, 25.0, 10.0],
    "wind_gradient_kt_per_ft": [0.0, 0.001, -0.0005, 0.0],
})


@pytest.mark.parametrize("strategy", ["fixed", "min_time"])
def test_the_newton_step_moves_the_passes_not_the_answer(
        ac: Any, monkeypatch: pytest.MonkeyPatch, strategy: str) -> None:
    # The numpy passes (the compiled ones take the same step and are held to them by
    # tests/test_compiled_passes.py), with the Newton step and with plain Picard steps:
    # the same climbs within the Picard tolerance (1 g per node: the fuel to 5e-6
    # relative, the rest to 1e-6), in fewer passes.
    counts: dict[bool, list[int]] = {True: [], False: []}
    picard = sweep._picard
    frames = {}
    for newton in (True, False):
        with monkeypatch.context() as m:
            for module in (compiled_climb, compiled_accel, compiled_level):
                m.setattr(module, "applies", lambda *args: False)

            def counted(*args: Any, newton: bool = newton, **kwargs: Any) -> Any:
                out = picard(*args, **kwargs)
                if isinstance(args[0], sweep.Climb):
                    counts[newton].append(out[-1])
                return out

            m.setattr(sweep, "_picard", counted)
            if not newton:
                m.setattr(mass_newton, "corrected", lambda s, at, new, g, euler: new)
            frames[newton] = perfbox.fly_batch(ac, SCENARIOS, strategy=strategy)
    assert (frames[True]["status"] == "ok").all()
    fuel = [c for c in frames[True].columns if c.endswith("fuel_kg")]
    numbers = [c for c in frames[True].select_dtypes("number").columns if c not in fuel]
    pd.testing.assert_frame_equal(frames[True][fuel], frames[False][fuel], check_exact=False,
                                  rtol=5e-6, atol=1e-6)
    pd.testing.assert_frame_equal(frames[True][numbers], frames[False][numbers],
                                  check_exact=False, rtol=1e-6, atol=1e-6)
    assert len(counts[True]) == len(counts[False]) == 3  # the three climb segments
    assert sum(counts[True]) < sum(counts[False])
