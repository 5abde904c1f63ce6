"""Compiled Picard passes (perfbox.flight.compiled_climb, compiled_accel, compiled_level) against
the numpy passes.

The reference is the same flight with the compiled passes switched off (every pass a numpy
pass of perfbox.flight.sweep, with the same compiled trim solver and twist search). The
compiled passes run the same trims, twist choice, rates, quadrature and convergence test
as the numpy passes, so the two differ only by rounding: the compiled sine, cosine and
logarithm may differ from numpy's in the last bit, and an acceleration's compiled
conditions take the CAS's partial derivatives at the node's own Mach number and impact
pressure, where numpy forms them again from its TAS. A last-bit difference in a trim's
inputs may change where its Newton iteration stops (every scaled residual below 1e-10):
the converged angles then differ by up to about 1e-10 rad, 1e-8 relative. The tests allow
rtol 1e-7 (atol 1e-9) on every number of the summaries and histories and require the
same Picard passes in every sweep (measured on the CRJ700, numba 0.68, numpy 2.4,
x86-64: at most 8e-9 relative but in the final approach of a whole flight with
max_distance, whose α and δ_stab differed by up to 7e-8 relative, 6e-9 rad; the twists
the same).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox import compiled
from perfbox.flight import compiled_accel, compiled_climb, compiled_level, sweep
from perfbox.flight.model import TrimModel
from perfbox.flight.route import builtin_route
from perfbox.flight.segments import Climb, Level
from perfbox.flight.state import Scenarios

pytestmark = pytest.mark.usefixtures("kernel_choice")

KERNELS = (compiled_climb, compiled_accel, compiled_level)
RTOL = 1e-7  # see the module docstring
ATOL = 1e-9

SCENARIOS = pd.DataFrame({
    "mass_kg": [30000.0, 33000.0, 27000.0, 31000.0, 34000.0, 29000.0],
    "cas2_kt": [290.0, 270.0, 310.0, 300.0, 290.0, 280.0],
    "mach": [0.77, 0.74, 0.78, 0.76, 0.77, 0.75],
    "cruise_alt_ft": [35000.0, 31000.0, 37000.0, 33000.0, 41000.0, 34000.0],
    "cruise_distance_km": [200.0, 100.0, 300.0, 150.0, 100.0, 50.0],
    "isa_dev_K": [0.0, 12.0, -8.0, 5.0, 0.0, 20.0],
    "wind_tail_kt": [0.0, -30.0, 25.0, 10.0, 0.0, -15.0],
    "wind_gradient_kt_per_ft": [0.0, 0.001, -0.0005, 0.0, 0.0, 0.0008],
})
"""Six flights with ΔISA and wind; the one at 34 t to FL410 stops at its ceiling."""


@pytest.fixture(scope="module")
def ac() -> Any:
    pytest.importorskip("numba")
    return perfbox.load_aircraft("crj700")


def _fly(ac: Any, monkeypatch: pytest.MonkeyPatch, *, compiled_passes: bool, **kw: Any
         ) -> tuple[pd.DataFrame, pd.DataFrame, list[int], int]:
    """The batch with histories, every sweep's passes and the compiled runs that moved."""
    compiled.set_kernel("numba")
    passes: list[int] = []
    runs = [0]
    picard = sweep._picard

    def counted_picard(*args: Any, **kwargs: Any) -> Any:
        out = picard(*args, **kwargs)
        passes.append(out[-1])
        return out

    def counted(run: Any) -> Any:
        def counted_run(*args: Any, **kwargs: Any) -> Any:
            out = run(*args, **kwargs)
            runs[0] += out is not None
            return out
        return counted_run

    with monkeypatch.context() as m:
        m.setattr(sweep, "_picard", counted_picard)
        for module in KERNELS:
            m.setattr(module, "run", counted(module.run))
            if not compiled_passes:
                m.setattr(module, "applies", lambda *args: False)
        frame, histories = perfbox.fly_batch(ac, SCENARIOS, histories=True, **kw)
    return frame, histories, passes, runs[0]


def _agree(ref: Any, fast: Any) -> None:
    frame_ref, hist_ref, passes_ref, _ = ref
    frame, hist, passes, _ = fast
    assert passes == passes_ref
    pd.testing.assert_frame_equal(frame, frame_ref, check_exact=False, rtol=RTOL, atol=ATOL)
    pd.testing.assert_frame_equal(hist, hist_ref, check_exact=False, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("kw", [{}, {"strategy": "min_time"}, {"strategy": "min_fuel"},
                                {"integrator": "euler"}],
                         ids=["fixed", "min_time", "min_fuel", "euler"])
def test_compiled_passes_equal_the_numpy_passes(ac: Any, monkeypatch: pytest.MonkeyPatch,
                                                kw: dict[str, Any]) -> None:
    ref = _fly(ac, monkeypatch, compiled_passes=False, **kw)
    fast = _fly(ac, monkeypatch, compiled_passes=True, **kw)
    # (the three climbs, the acceleration at 10,000 ft and the cruise ran compiled passes)
    assert ref[3] == 0 and fast[3] >= 5
    assert set(fast[0]["status"]) == {"ok", "ceiling"}
    _agree(ref, fast)


@pytest.mark.parametrize("strategy", ["fixed", "max_distance"])
def test_whole_flights_descents_equal_the_numpy_passes(
        ac: Any, monkeypatch: pytest.MonkeyPatch, strategy: str) -> None:
    # Gate to gate on a route: the idle descents' and decelerations' sweeps of the TOD
    # iteration run compiled (with max_distance, the idle descents choose the longest
    # glide's twist in them).
    route = builtin_route("cyul_kdca_arrival")
    kinds: list[str] = []

    def kinds_of(run: Any) -> Any:
        def kind_run(segment: Any, *args: Any, **kwargs: Any) -> Any:
            out = run(segment, *args, **kwargs)
            if out is not None:
                kinds.append(type(segment).__name__)
            return out
        return kind_run

    for module in KERNELS:
        monkeypatch.setattr(module, "run", kinds_of(module.run))
    scenarios = SCENARIOS.drop(columns="cruise_distance_km").iloc[:3]
    compiled.set_kernel("numba")
    fast = perfbox.fly_batch(ac, scenarios, route=route, histories=True, strategy=strategy)
    # (with a strategy a deceleration's passes run compiled only after the twist pass, and
    # these converge in two)
    assert ({"IdleDescent", "Decel", "Level", "PathDescent"} if strategy == "fixed"
            else {"IdleDescent", "Level", "PathDescent"}) <= set(kinds)
    with monkeypatch.context() as m:
        for module in KERNELS:
            m.setattr(module, "applies", lambda *args: False)
        ref = perfbox.fly_batch(ac, scenarios, route=route, histories=True, strategy=strategy)
    for a, b in zip(fast, ref, strict=True):
        pd.testing.assert_frame_equal(a, b, check_exact=False, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("module", KERNELS, ids=["climb", "accel", "level"])
def test_a_scenario_handed_back_is_flown_by_the_numpy_passes(
        ac: Any, monkeypatch: pytest.MonkeyPatch, module: Any) -> None:
    # The first scenario of every compiled call gets a NaN Newton start: its trims fail, so
    # it is handed back before its first compiled pass, and its numpy passes (which start
    # from the unknowns of its last pass, as always) fly it as if none had run.
    ref = _fly(ac, monkeypatch, compiled_passes=False)
    compiled.set_kernel("numba")
    driver = module._compiled()
    states: list[np.ndarray] = []

    def poisoned(first_row: int, stop_row: int, order: Any, offsets: Any, *args: Any) -> None:
        args = list(args)
        warm = args[6].copy()  # (the Newton starts of the rows' nodes)
        if first_row == 0:
            warm[:, offsets[0]:offsets[1]] = np.nan
        args[6] = warm
        driver(first_row, stop_row, order, offsets, *args)
        states.append(args[-2].copy())

    monkeypatch.setattr(module, "_compiled", lambda: poisoned)
    fast = _fly(ac, monkeypatch, compiled_passes=True)
    assert states and all(s[0] == compiled_climb.HANDED_BACK for s in states)
    assert any((s[1:] == compiled_climb.CONVERGED).all() and s.size > 1 for s in states)
    _agree(ref, fast)


@pytest.mark.parametrize("strategy", ["fixed", "min_fuel"])
def test_a_cruise_beyond_mcr_fails_as_in_the_numpy_passes(
        ac: Any, monkeypatch: pytest.MonkeyPatch, strategy: str) -> None:
    # Heavy at ISA+10 with a residual rate of 1 ft/min the climbs reach levels where level
    # flight needs more than the MCR rating: the cruise's end test fails the scenario at
    # the same node, with the same message, in the compiled passes as in numpy's.
    scenarios = pd.DataFrame({"mass_kg": 34000.0, "cruise_alt_ft": [38500.0, 39000.0, 39500.0],
                              "mach": 0.77, "cas2_kt": 290.0, "cruise_distance_km": 300.0,
                              "isa_dev_K": 10.0})
    kw: dict[str, Any] = {"residual_roc_fpm": 1.0, "strategy": strategy, "histories": True}
    compiled.set_kernel("numba")
    levels: list[int] = []
    run = compiled_level.run

    def counted_run(*args: Any, **kwargs: Any) -> Any:
        out = run(*args, **kwargs)
        levels.append(out is not None)
        return out

    monkeypatch.setattr(compiled_level, "run", counted_run)
    fast = perfbox.fly_batch(ac, scenarios, **kw)
    assert any(levels)
    with monkeypatch.context() as m:
        for module in KERNELS:
            m.setattr(module, "applies", lambda *args: False)
        ref = perfbox.fly_batch(ac, scenarios, **kw)
    assert list(fast[0]["status"]) == ["ok", "failed", "failed"]
    assert fast[0]["error"].str.contains("more thrust than the MCR rating").sum() == 2
    for a, b in zip(fast, ref, strict=True):
        pd.testing.assert_frame_equal(a, b, check_exact=False, rtol=RTOL, atol=ATOL)


def test_a_path_below_idle_is_handed_back_to_the_numpy_passes(
        ac: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    # With the MCR rating's thrust posing as idle, every node of the final approach needs
    # less thrust than "idle": its compiled passes hand every scenario back before their
    # first pass, and the numpy passes (the real idle thrust, their speedbrake trims) fly
    # the final as if no compiled pass had run.
    route = builtin_route("cyul_kdca_arrival")
    scenarios = SCENARIOS.drop(columns="cruise_distance_km").iloc[:2]
    compiled.set_kernel("numba")
    with monkeypatch.context() as m:
        for module in KERNELS:
            m.setattr(module, "applies", lambda *args: False)
        ref = perfbox.fly_batch(ac, scenarios, route=route, histories=True)
    level = TrimModel.compiled_level

    def idle_as_mcr(self: TrimModel) -> Any:
        count, grids, sizes, n1, values, mcr, _, pair = level(self)
        return count, grids, sizes, n1, values, mcr, mcr, pair

    finals: list[Any] = []
    run = compiled_level.run

    def kept_run(segment: Any, *args: Any, **kwargs: Any) -> Any:
        out = run(segment, *args, **kwargs)
        if type(segment).__name__ == "PathDescent":
            finals.append(out)
        return out

    monkeypatch.setattr(TrimModel, "compiled_level", idle_as_mcr)
    monkeypatch.setattr(compiled_level, "run", kept_run)
    fast = perfbox.fly_batch(ac, scenarios, route=route, histories=True)
    assert finals and all(out is None for out in finals)
    for a, b in zip(fast, ref, strict=True):
        pd.testing.assert_frame_equal(a, b, check_exact=False, rtol=RTOL, atol=ATOL)


def test_large_sweeps_accelerate_in_numpy_passes(ac: Any, monkeypatch: pytest.MonkeyPatch
                                                 ) -> None:
    # Beyond MAX_ROWS unconverged scenarios an acceleration's passes stay numpy passes.
    monkeypatch.setattr(compiled_accel, "MAX_ROWS", 3)
    ran: list[tuple[str, int]] = []
    run = compiled_accel.run

    def sized_run(segment: Any, trims: Any, rows: Any, at: Any, scenario_rows: Any,
                  *args: Any) -> Any:
        ran.append((segment.label, scenario_rows.size))
        return run(segment, trims, rows, at, scenario_rows, *args)

    monkeypatch.setattr(compiled_accel, "run", sized_run)
    compiled.set_kernel("numba")
    perfbox.fly_batch(ac, SCENARIOS)  # (six accelerate at 10,000 ft)
    assert ran and all(size <= 3 for _, size in ran)
    assert "accel" not in {label for label, _ in ran}
    ran.clear()
    perfbox.fly_batch(ac, SCENARIOS.iloc[:3])
    assert ("accel", 3) in ran


def test_large_or_single_node_cruises_stay_numpy_passes(
        ac: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    # Beyond compiled_level.MAX_ROWS unconverged scenarios, and in a cruise of one node per
    # scenario, level flight's passes stay numpy passes.
    monkeypatch.setattr(compiled_level, "MAX_ROWS", 3)
    ran: list[tuple[str, int]] = []
    run = compiled_level.run

    def sized_run(segment: Any, trims: Any, engine: Any, nodes: Any, rows: Any, at: Any,
                  scenario_rows: Any, *args: Any) -> Any:
        ran.append((segment.label, scenario_rows.size))
        return run(segment, trims, engine, nodes, rows, at, scenario_rows, *args)

    monkeypatch.setattr(compiled_level, "run", sized_run)
    compiled.set_kernel("numba")
    perfbox.fly_batch(ac, SCENARIOS)  # (six cruise)
    assert "cruise" not in {label for label, _ in ran}
    perfbox.fly_batch(ac, SCENARIOS.iloc[:3])
    assert ("cruise", 3) in ran
    ran.clear()
    perfbox.fly_batch(ac, SCENARIOS.iloc[:3].assign(cruise_distance_km=0.0))
    assert not ran  # (a cruise of no extent: one node each)


def test_the_numpy_kernel_runs_no_compiled_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    compiled.set_kernel("numpy")
    assert not compiled_climb.applies(Climb("c", False, np.ones(1), np.ones(1), 1.0, 1.0),
                                      _scenarios(), False)
    assert not compiled_level.applies(Level("l", np.ones(1), np.ones(1), 1.0), _scenarios(),
                                      False)


def _scenarios() -> Scenarios:
    one = np.zeros(1)
    return Scenarios(isa_dev=one, cg_pct_mac=one + 25.0, wind_tail_kt=one,
                     wind_gradient_kt_per_ft=one, wind_cross_kt=one,
                     strategy=np.zeros(1, dtype=np.intp), cost_index_kg_min=one)
