"""A climb's later Picard passes compiled (perfbox.flight.compiled_climb) against the numpy passes.

The reference is the same flight with the compiled passes switched off (every pass a numpy
pass of perfbox.flight.sweep, with the same compiled trim solver). The compiled passes run
the same trims, rates, quadrature and convergence test in the same order of operations,
so the two may differ only where the compiled sine, cosine and logarithm differ from
numpy's in the last bit: the tests allow rtol 1e-9 on every number of the summaries and
histories (measured on the CRJ700, numba 0.68, numpy 2.4, x86-64: exactly equal) and
require the same Picard passes in every sweep.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox.flight import compiled_climb, sweep
from perfbox.flight.route import builtin_route
from perfbox.flight.segments import Climb
from perfbox.flight.state import Scenarios
from perfbox.tables import compiled

pytestmark = pytest.mark.usefixtures("kernel_choice")

RTOL = 1e-9  # see the module docstring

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
    picard, run = sweep._picard, compiled_climb.run

    def counted_picard(*args: Any, **kwargs: Any) -> Any:
        out = picard(*args, **kwargs)
        passes.append(out[-1])
        return out

    def counted_run(*args: Any, **kwargs: Any) -> Any:
        out = run(*args, **kwargs)
        runs[0] += out is not None
        return out

    with monkeypatch.context() as m:
        m.setattr(sweep, "_picard", counted_picard)
        m.setattr(compiled_climb, "run", counted_run)
        if not compiled_passes:
            m.setattr(compiled_climb, "applies", lambda *args: False)
        frame, histories = perfbox.fly_batch(ac, SCENARIOS, histories=True, **kw)
    return frame, histories, passes, runs[0]


def _agree(ref: Any, fast: Any) -> None:
    frame_ref, hist_ref, passes_ref, _ = ref
    frame, hist, passes, _ = fast
    assert passes == passes_ref
    pd.testing.assert_frame_equal(frame, frame_ref, check_exact=False, rtol=RTOL, atol=0.0)
    pd.testing.assert_frame_equal(hist, hist_ref, check_exact=False, rtol=RTOL, atol=1e-12)


@pytest.mark.parametrize("kw", [{}, {"strategy": "min_time"}, {"integrator": "euler"}],
                         ids=["fixed", "min_time", "euler"])
def test_compiled_passes_equal_the_numpy_passes(ac: Any, monkeypatch: pytest.MonkeyPatch,
                                                kw: dict[str, Any]) -> None:
    ref = _fly(ac, monkeypatch, compiled_passes=False, **kw)
    fast = _fly(ac, monkeypatch, compiled_passes=True, **kw)
    assert ref[3] == 0 and fast[3] >= 3  # (each of the three climbs ran compiled passes)
    assert set(fast[0]["status"]) == {"ok", "ceiling"}
    _agree(ref, fast)


def test_whole_flights_idle_descents_equal_the_numpy_passes(
        ac: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    # Gate to gate on a route: the idle descents' sweeps of the TOD iteration run compiled.
    route = builtin_route("cyul_kdca_arrival")
    kinds: list[str] = []
    run = compiled_climb.run

    def kind_run(segment: Any, *args: Any, **kwargs: Any) -> Any:
        out = run(segment, *args, **kwargs)
        if out is not None:
            kinds.append(type(segment).__name__)
        return out

    monkeypatch.setattr(compiled_climb, "run", kind_run)
    scenarios = SCENARIOS.drop(columns="cruise_distance_km").iloc[:3]
    compiled.set_kernel("numba")
    fast = perfbox.fly_batch(ac, scenarios, route=route, histories=True)
    assert "IdleDescent" in kinds
    with monkeypatch.context() as m:
        m.setattr(compiled_climb, "applies", lambda *args: False)
        ref = perfbox.fly_batch(ac, scenarios, route=route, histories=True)
    for a, b in zip(fast, ref, strict=True):
        pd.testing.assert_frame_equal(a, b, check_exact=False, rtol=RTOL, atol=1e-12)


def test_a_scenario_handed_back_is_flown_by_the_numpy_passes(
        ac: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    # The first scenario of every compiled call gets a NaN Newton start: its trims fail, so
    # it is handed back before its first compiled pass, and its numpy passes (which start
    # from the unknowns of its last pass, as always) fly it as if none had run.
    ref = _fly(ac, monkeypatch, compiled_passes=False)
    compiled.set_kernel("numba")
    driver = compiled_climb._compiled()
    states: list[np.ndarray] = []

    def poisoned(first_row: int, stop_row: int, order: Any, offsets: Any, *args: Any) -> None:
        args = list(args)
        warm = args[6].copy()  # (the Newton starts of the rows' nodes)
        if first_row == 0:
            warm[:, offsets[0]:offsets[1]] = np.nan
        args[6] = warm
        driver(first_row, stop_row, order, offsets, *args)
        states.append(args[-2].copy())

    monkeypatch.setattr(compiled_climb, "_compiled", lambda: poisoned)
    fast = _fly(ac, monkeypatch, compiled_passes=True)
    assert states and all(s[0] == compiled_climb.HANDED_BACK for s in states)
    assert any((s[1:] == compiled_climb.CONVERGED).all() and s.size > 1 for s in states)
    _agree(ref, fast)


def test_the_numpy_kernel_runs_no_compiled_pass(monkeypatch: pytest.MonkeyPatch) -> None:
    compiled.set_kernel("numpy")
    assert not compiled_climb.applies(Climb("c", False, np.ones(1), np.ones(1), 1.0, 1.0),
                                      _scenarios(), False)


def _scenarios() -> Scenarios:
    one = np.zeros(1)
    return Scenarios(isa_dev=one, cg_pct_mac=one + 25.0, wind_tail_kt=one,
                     wind_gradient_kt_per_ft=one, wind_cross_kt=one,
                     strategy=np.zeros(1, dtype=np.intp), cost_index_kg_min=one)
