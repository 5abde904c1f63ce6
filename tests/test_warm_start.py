"""Warm starts of a sweep (the TOD iteration's), against the same sweep started cold;
and the sweep's predicted stop, against the same sweep iterated far past its tolerance.

The reference of a warm-started sweep is the cold sweep of the same segment from
the same state: both iterate the same equations to the Picard tolerance
(:data:`perfbox.flight.sweep.MASS_TOLERANCE_KG`, 1 g per node), so they must agree
to a few times that, while the warm start takes no more passes.
"""

from __future__ import annotations

import numpy as np
import pytest

import perfbox
from perfbox.flight import sweep as sweep_module
from perfbox.flight.descent import Seed, idle_descent, warm_start
from perfbox.flight.model import TrimModel
from perfbox.flight.segments import NodeStates
from perfbox.flight.state import Scenarios
from perfbox.flight.sweep import MASS_TOLERANCE_KG, Integrator, sweep
from perfbox.trim.twist import strategy_codes
from perfbox.units import FT, KT


@pytest.fixture(scope="module")
def ac():
    return perfbox.load_aircraft("crj700")


def scenarios(n: int) -> Scenarios:
    full = lambda v: np.full(n, float(v))  # noqa: E731
    return Scenarios(isa_dev=full(5.0), cg_pct_mac=full(25.0), wind_tail_kt=full(10.0),
                     wind_gradient_kt_per_ft=full(5e-4), wind_cross_kt=full(0.0),
                     strategy=strategy_codes(["fixed"] * n), cost_index_kg_min=full(0.0))


def descend(ac, mass_kg, step_ft=1000.0, **kw):
    """The idle descent at 280 KCAS from 10,000 ft up to FL300, swept backwards."""
    model = TrimModel(ac)
    n = len(mass_kg)
    seg = idle_descent("descent_cas", False, np.full(n, 280.0 * KT), np.full(n, 30000.0 * FT),
                       step_ft * FT, model.altitude_nodes)
    h0 = np.full(n, 10000.0 * FT)
    start = NodeStates(t=np.zeros(n), x=np.zeros(n), mass=np.asarray(mass_kg, float), h=h0)
    return seg, h0, start, lambda **more: sweep(seg, model, scenarios(n), np.arange(n), start,
                                                h0, integrator=Integrator.TRAPEZOIDAL,
                                                **kw, **more)


def test_seed_interpolates_linearly_and_keeps_its_nodes() -> None:
    # closed form: a quantity linear in the variable is reproduced exactly, between the
    # nodes and beyond the ends (along the end steps); at the seed's own nodes the values
    # come back as they were
    s = np.array([[0.0, 1.0, 3.0, 3.0], [2.0, 4.0, 5.0, 9.0]])
    last = np.array([2, 3])
    value = 7.0 - 2.5 * s
    seed = Seed(s=s, burnt=value - value[:, :1], last=last)
    new = np.array([[-1.0, 0.5, 2.0, 4.0], [2.0, 3.0, 8.0, 11.0]])
    assert np.allclose(seed.at(new, value), 7.0 - 2.5 * new, rtol=0, atol=1e-12)
    own = seed.at(s, value)
    valid = np.arange(4)[None, :] <= last[:, None]
    assert np.array_equal(own[valid], value[valid])


def test_warm_sweep_matches_cold(ac) -> None:
    # an earlier sweep 3 kg heavier (the TOD iteration's landing-mass step is ~1 kg); the
    # cold sweep stops after its second pass here too, on its predicted next change
    seg, h0, start, run = descend(ac, [29000.0, 31000.0])
    earlier = descend(ac, [29003.0, 31003.0])[3]()
    cold = run()
    warm = run(**warm_start(seg, h0, start.x, Seed.of(earlier)))
    assert warm.passes <= cold.passes, (warm.passes, cold.passes)
    assert np.array_equal(warm.s, cold.s)
    # the end state: mass to a few Picard tolerances, time and distance to 1e-6
    e_w, e_c = warm.end(), cold.end()
    assert np.all(np.abs(e_w.mass - e_c.mass) < 5 * MASS_TOLERANCE_KG), e_w.mass - e_c.mass
    assert np.allclose(e_w.t, e_c.t, rtol=1e-6, atol=0.0)
    assert np.allclose(e_w.x, e_c.x, rtol=1e-6, atol=0.0)


def test_warm_start_onto_other_nodes(ac) -> None:
    # a coarse earlier sweep (5,000 ft steps) seeds one on 1,000 ft steps: the masses
    # interpolated onto the new nodes; the result as the cold sweep's, to the tolerance
    seg, h0, start, run = descend(ac, [30000.0])
    coarse = descend(ac, [30000.0], step_ft=5000.0)[3]()
    warm = run(**warm_start(seg, h0, start.x, Seed.of(coarse)))
    cold = run()
    assert coarse.s.shape[1] < warm.s.shape[1]
    assert warm.passes <= cold.passes
    assert abs(warm.end().mass[0] - cold.end().mass[0]) < 5 * MASS_TOLERANCE_KG


def test_max_passes_stops_early(ac) -> None:
    # an estimate: one pass, not converged (the cold sweep needs more)
    run = descend(ac, [30000.0])[3]
    one, full = run(max_passes=1), run()
    assert one.passes == 1 < full.passes
    # its burn is an estimate: within 1 % of the converged one here
    burn_one = one.y.mass[0, 0] - one.end().mass[0]
    burn_full = full.y.mass[0, 0] - full.end().mass[0]
    assert abs(burn_one / burn_full - 1.0) < 0.01, (burn_one, burn_full)


def test_the_predicted_stop_is_within_the_tolerance(ac, monkeypatch) -> None:
    # The reference: the same sweep with the stop on the last change alone, and iterated
    # to 1e-9 kg. With the Newton step on the masses (perfbox.flight.mass_newton) this
    # idle descent converges in 2 passes either way (measured; 3 to 1e-9 kg), with every
    # node's mass within the tolerance of the reference (measured: 3e-8 kg). Its rates
    # were those at masses at most 50 g off, 2e-6 of these masses: time and distance to
    # 1e-6 relative (measured: 5e-10).
    run = descend(ac, [27000.0, 30000.0, 33000.0])[3]
    predicted = run()
    monkeypatch.setattr(sweep_module, "PREDICTED_STOP", 0.0)
    plain = run()
    monkeypatch.setattr(sweep_module, "MASS_TOLERANCE_KG", 1e-9)
    exact = run()
    assert predicted.passes <= plain.passes < exact.passes
    valid = np.arange(exact.s.shape[1])[None, :] <= exact.last[:, None]
    assert np.array_equal(predicted.s, exact.s)
    assert np.all(np.abs(predicted.y.mass - exact.y.mass)[valid] <= MASS_TOLERANCE_KG)
    inner = valid & (np.arange(exact.s.shape[1])[None, :] > 0)
    for name in ("t", "x"):
        got, want = getattr(predicted.y, name)[inner], getattr(exact.y, name)[inner]
        assert np.allclose(got, want, rtol=1e-6, atol=0.0), name


def test_the_predicted_stop_saves_passes_on_the_standard_climb(ac, monkeypatch) -> None:
    # The standard climb to FL350 (its acceleration at 10,000 ft and cruise included): the
    # predicted stop ends some of its sweeps a pass earlier (measured: 12 passes over its
    # sweeps against 14 on the last change alone; 15 against 16 with min_time).
    picard = sweep_module._picard
    counts: list[int] = []

    def counted(*args, **kwargs):
        out = picard(*args, **kwargs)
        counts.append(out[-1])
        return out

    monkeypatch.setattr(sweep_module, "_picard", counted)
    profile = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
    totals = []
    for stop in (sweep_module.PREDICTED_STOP, 0.0):
        monkeypatch.setattr(sweep_module, "PREDICTED_STOP", stop)
        counts.clear()
        perfbox.fly(ac, profile, mass_kg=30000.0)
        totals.append(sum(counts))
    assert totals[0] < totals[1]
