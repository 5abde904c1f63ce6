"""An acceleration's Picard passes compiled, scenario by scenario (the optional ``fast`` extra).

An acceleration (or an idle deceleration) holding a vertical speed is swept over a CAS
grid, and its nodes' altitudes move from pass to pass with the times the pass before
integrated: every pass forms each node's flight condition again. This module runs those
passes for each unconverged scenario of a sweep (:func:`perfbox.flight.sweep._picard`) in
one compiled call, as the numpy pass does them:

- the condition at the node's CAS and altitude (the standard atmosphere's own functions
  of :mod:`perfbox.atmosphere.kernels`, compiled: temperature, pressure, Mach, TAS,
  density), the wind of the scenario's linear law there;
- the rating's N1, thrust and fuel flow (the compiled engine lookup
  :func:`perfbox.aircraft.engine_kernel._rated_points`), the path angle of the vertical
  speed, the trim equations' terms (those of :func:`perfbox.trim.assembly.assemble` and
  :class:`perfbox.trim.balance.Problem`), with a twist the winglet terms at the node's
  Mach (:mod:`perfbox.aircraft.winglet.kernel`);
- the trim (the compiled Newton iteration of :mod:`perfbox.trim.kernel`, from the last
  pass's unknowns), the rates dt/dCAS, dx/dCAS, dm/dCAS, dh/dCAS with the CAS's partial
  derivatives, the end test (no speed gained, or none lost in a deceleration);
- the trapezoidal rule (or Euler) over the CAS, and the convergence test on the masses
  and altitudes of :mod:`perfbox.flight.sweep`; from a row's second compiled pass on,
  the secant step on its altitudes (:mod:`perfbox.flight.altitude_secant`);
- a scenario with a strategy chooses its nodes' twist in the sweep's twist pass, as the
  climb's compiled passes choose it (:func:`perfbox.flight.compiled_climb._twist_pass`).

A sweep of more than :data:`MAX_ROWS` unconverged scenarios stays in numpy passes. A
scenario is handed back to the numpy pass before a pass in which a node leaves the
atmosphere's or the rating table's range (the numpy pass raises the error the user
reads) or a trim does not converge (the numpy pass has the scipy fallback). The numpy
passes stay the reference, and are what runs without numba or with
``set_kernel("numpy")``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import compiled
from perfbox.aircraft import engine_kernel
from perfbox.aircraft.winglet import kernel as winglet_kernel
from perfbox.atmosphere import constants as atc
from perfbox.atmosphere import kernels as atk
from perfbox.flight import compiled_climb
from perfbox.flight.altitude_secant import MIN_CHANGE_M
from perfbox.flight.compiled_climb import Passes, Rules, _layout, _outputs, _run_rows, _search_args
from perfbox.flight.model import AccelTrims
from perfbox.flight.segments import Accel, NodeStates
from perfbox.flight.state import NodeConditions, Scenarios, TrimmedNodes
from perfbox.trim import kernel
from perfbox.trim.kernel import (
    CG,
    GAMMA,
    GEAR_IN,
    INERTIA,
    KV1,
    KW,
    MACH,
    MASS,
    MOMENT,
    QS,
    QSC,
    THRUST,
    WEIGHT,
)
from perfbox.units import FT, G0, KT

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

MAX_ROWS = 128
"""The most unconverged scenarios a sweep hands to the compiled passes. Each compiled pass
forms the nodes' conditions one point at a time, where numpy's passes form them for all
the nodes at once: for a few scenarios the compiled passes save numpy's per-call costs,
for many their scalar logarithms and powers cost more than numpy's vectorised ones. The
standard climb's acceleration at 10,000 ft, on one thread: 0.42x numpy's time for one
scenario, 0.58x for 16, 0.85x for 64, 1.15x for 256 and 1.18x for 1,024."""

END_TESTS = {"gains speed": 0, "loses speed": 1}
"""The end tests of :attr:`perfbox.flight.segments.Accel.compiled_end`, by their code in the
compiled passes: dV/dt not positive (an acceleration), not negative (a deceleration)."""


def applies(segment: object, scenarios: Scenarios, limited: bool) -> bool:
    """Whether a sweep's passes may run compiled: an acceleration or a deceleration at a
    vertical speed (an :class:`~perfbox.flight.segments.Accel` with its conditions, rates
    and a compiled end test) in the scenarios' linear wind laws, without a twist actuator
    limit, with the compiled kernels in use."""
    kind = type(segment)
    return (isinstance(segment, Accel) and not segment.by_dvdt
            and kind.rates is Accel.rates and kind.condition is Accel.condition
            and kind.compiled_end in END_TESTS and not limited
            and scenarios.wind_model is None and compiled.kernel_name() == "numba")


def run(segment: Accel, trims: AccelTrims, rows: IntArray, at: IntArray,
        scenario_rows: IntArray, scen: IntArray, s: FloatArray, y: NodeStates,
        start: FloatArray, exempt: BoolArray | None, first_moved: FloatArray,
        rho: FloatArray, passes: int, rules: Rules, scenarios: Scenarios,
        finish: Callable[..., tuple[NodeConditions, TrimmedNodes]]) -> Passes | None:
    """Run the passes of the scenarios ``scenario_rows`` of an acceleration's sweep to
    convergence.

    Arguments as :func:`perfbox.flight.compiled_climb.run`; ``scen`` is the scenario of
    each segment row, ``finish(states, twist, x, residual, converged, iterations,
    in_range)`` the conditions and trimmed nodes of the unknowns ``x`` (3, n) solved at
    the nodes' final states (a :class:`NodeStates` of flat arrays) and twists [deg].
    """
    n = at.size
    offsets, cols = _layout(rows, at, scenario_rows, s.shape[0])
    law = segment.law(rows[at])
    sc = scen[rows[at]]
    per_node = np.stack([
        s[rows[at], cols], scenarios.isa_dev[sc], scenarios.cg_pct_mac[sc],
        np.broadcast_to(np.asarray(law.vs, dtype=float), (n,)),
        scenarios.wind_tail_kt[sc], scenarios.wind_gradient_kt_per_ft[sc],
        scenarios.wind_cross_kt[sc]]).astype(float)
    p = trims.prepared
    x0 = trims.start.copy()
    out = _outputs(x0, y, rows[at], cols, trims.twist_deg, passes, scenario_rows.size)
    arrays = (y.t, y.x, y.mass, y.h)
    sweep = _compiled()
    horner, n_twist, p_alpha, mach_lo, mach_hi = trims.winglet
    ex = np.zeros(n, dtype=bool) if exempt is None else np.ascontiguousarray(exempt[at])
    offset = np.ascontiguousarray(trims.offset_deg, dtype=float)
    choose_row, per_search, constants, engine = _search_args(trims.search, offsets, n)

    def part(first_row: int, stop_row: int) -> None:
        sweep(first_row, stop_row, scenario_rows, offsets, s, *arrays, start, x0, per_node,
              p.unknown, p.max_step, p.tol, p.max_iter, p.constants, p.tables,
              trims.twist, horner, n_twist, p_alpha, mach_lo, mach_hi, offset,
              p.alpha_lo_deg, p.alpha_hi_deg, p.configured, p.config, trims.rating,
              trims.pair, trims.s_ref_m2,
              trims.mac_m, trims.engines, END_TESTS[str(segment.compiled_end)], ex,
              first_moved, rho, passes, rules.max_passes, rules.mass_tolerance_kg,
              rules.altitude_tolerance_m, rules.predicted_stop, rules.max_contraction,
              rules.predictable, rules.euler, choose_row, per_search, rules.twist_pass,
              rules.altitude_secant, constants, engine, *out)

    _run_rows(part, offsets, n)
    if not (out.passes > passes).any():
        return None
    nodes, trimmed = finish(NodeStates(*out.state_at), out.twist, out.x, out.residual,
                            out.converged, out.iterations, out.in_range)
    return Passes(rows=scenario_rows, at=at, nodes=nodes, trimmed=trimmed, state=out.state,
                  passes=out.passes, rho=rho)


_per_row = compiled.PerPoint()
_driver: Callable[..., Any] | None = None
_ATMOSPHERE = ("_t_std", "_p", "_qc_from_cas", "_mach_from_qc", "_sound", "_dt_dh")
"""The standard atmosphere's functions the passes call, compiled from their own code
(:mod:`perfbox.atmosphere.kernels`) and inlined."""


def _compiled() -> Callable[..., Any]:
    """The compiled :func:`_accel_rows`, compiled (or loaded from numba's cache) once, with
    the trim kernel's Newton iteration, the engine's rated lookup, the winglet terms and
    the atmosphere's functions."""
    global _driver
    if _driver is None:
        winglet_kernel._compiled()
        compiled_climb._compiled()
        compiled.jit_functions(globals(), _per_row.names, _ATMOSPHERE, imported={
            "_newton_points": kernel._compiled(),
            "_rated_points": engine_kernel._compiled("_rated_points"),
            "_terms_points": winglet_kernel._terms_points,
            "_twist_pass": compiled_climb._twist_pass, "_converged": compiled_climb._converged,
            "_commit": compiled_climb._commit, "_corrected_row": compiled_climb._corrected_row})
        _driver = globals()["_accel_rows"]
    return _driver


def _unbound(*args: Any) -> Any:  # bound to the compiled functions on compiling
    raise NotImplementedError


_newton_points = _rated_points = _terms_points = _unbound
_twist_pass = _converged = _commit = _corrected_row = _unbound
# the standard atmosphere's own functions, compiled with this module's
_t_std, _p, _qc_from_cas, _mach_from_qc = atk._t_std, atk._p, atk._qc_from_cas, atk._mach_from_qc
_sound, _dt_dh = atk._sound, atk._dt_dh
_per_row.names.extend(_ATMOSPHERE)


@_per_row
def _accel_rows(first_row: int, stop_row: int, order: IntArray, offsets: IntArray,
                s: FloatArray, yt: FloatArray, yx: FloatArray, ym: FloatArray, yh: FloatArray,
                start: FloatArray, warm: FloatArray, per_node: FloatArray, unknown: int,
                max_step: FloatArray, tol: float, max_iter: int, constants: FloatArray,
                tables: FloatArray, twist: bool, horner: FloatArray, n_twist: int,
                p_alpha: int, mach_lo: float, mach_hi: float, offset_deg: FloatArray,
                alpha_lo_deg: float, alpha_hi_deg: float, configured: bool, config: Any,
                rating: Any, pair: Any,
                s_ref: float, mac: float, engines: int, end_test: int, exempt: BoolArray,
                first_moved: FloatArray, rho: FloatArray, passes0: int, max_passes: int,
                mass_tol: float, alt_tol: float, predicted_stop: float,
                max_contraction: float, predictable: bool, euler: bool,
                choose_row: BoolArray, per_search: FloatArray, twist_pass: int,
                secant: bool, search: tuple[Any, ...] | None, engine: tuple[Any, ...] | None,
                out_x: FloatArray, out_r: FloatArray, out_conv: BoolArray,
                out_iter: npt.NDArray[np.int64], out_inside: BoolArray, state_at: FloatArray,
                out_twist: FloatArray, state: npt.NDArray[np.int64],
                done_passes: npt.NDArray[np.int64]) -> None:
    """The passes of the rows ``order[first_row:stop_row]`` (see :func:`run`): the nodes of
    ``order[i]`` are the flat nodes ``offsets[i]:offsets[i + 1]``, ``per_node`` their CAS
    [m/s], ΔISA [K], CG [% MAC], vertical speed [m/s], tailwind at 0 ft [kt], its gradient
    [kt/ft] and crosswind [kt]; ``state_at`` (4, n) receives each node's (t, x, m, h) of
    its last pass. A row with ``choose_row`` chooses its nodes' twist in pass
    ``twist_pass`` as :func:`perfbox.flight.compiled_climb._climb_rows` does
    (``per_search``: each node's strategy code and cost index [kg/s]). With ``secant`` a
    row's next pass starts from the secant step on its altitudes
    (:mod:`perfbox.flight.altitude_secant`), as the numpy passes' does."""
    k = s.shape[1]
    f = np.zeros((4, k))
    new = np.empty((4, k))
    good = np.zeros(k, dtype=np.bool_)
    blank = np.zeros((1, 3, 1))
    # the last pass's rates, altitudes, integrated nodes and twists, for the secant step
    f_before = np.zeros((4, k))
    secants = np.zeros((4, k))
    h_before = np.zeros(k)
    used_before = np.zeros(k, dtype=np.bool_)
    twist_before = np.zeros(k)
    for i in range(first_row, stop_row):
        r = order[i]
        a, b = offsets[i], offsets[i + 1]
        nn = b - a
        p = passes0
        stepping = False  # (no pass of this row's before the first compiled one)
        flown = twist
        a_lo, a_hi = alpha_lo_deg, alpha_hi_deg  # (the fit's with a twist flown)
        row_offset = offset_deg[a:b].copy()
        chosen = not choose_row[i]
        row_twist = out_twist[a:b].copy()
        tas = np.empty(nn)
        density = np.empty(nn)
        ratio = np.empty(nn)
        tail = np.empty(nn)
        fuel = np.empty(nn)
        d = np.zeros((19, nn))
        points = np.empty((3, nn))
        mach_row = np.empty(nn)
        slope = np.empty(nn)
        dcas_dtas = np.empty(nn)
        # the impact pressure of each node's CAS, and a factor of ∂V_c/∂V, fixed by it
        qc = np.empty(nn)
        qc_term = np.empty(nn)
        for j in range(nn):
            qc[j] = _qc_from_cas(per_node[0, a + j])
            qc_term[j] = (1.0 + qc[j] / atc.P0) ** (1.0 / atc._EXP - 1.0) / (
                atc.P0 * per_node[0, a + j])
        while True:
            if p >= max_passes:
                state[i] = 3
                break
            # the nodes' conditions at their altitudes (out of range: the numpy pass's error)
            inside = True
            for j in range(nn):
                q = a + j
                h = yh[r, j]
                cas, isa = per_node[0, q], per_node[1, q]
                t_std = _t_std(h)
                temperature = t_std + isa
                if not (h >= atc.H_MIN and h <= atc.H_MAX and temperature > 0.0
                        and cas >= 0.0 and cas < atc.A0):
                    inside = False
                    break
                pressure = _p(h)
                qc_over_p = qc[j] / pressure
                mach = _mach_from_qc(qc_over_p)
                if not (mach >= 0.0 and mach < atc.MACH_MAX):
                    inside = False
                    break
                sound = _sound(temperature)
                tas[j] = mach * sound
                ratio[j] = t_std / temperature
                # the CAS's partial derivatives (kernels.cas_partials_unchecked, at the
                # node's own Mach and impact pressure): ∂V_c/∂V, and dV/dh_p at constant
                # CAS (the second of kernels._cas_rates)
                power = (1.0 + atc._HALF_KM1 * mach**2) ** (atc._EXP - 1.0)
                dcas_dtas[j] = atc.A0 * atc.A0 * pressure * mach * power * qc_term[j] / sound
                den = mach * power
                dmach_dh = G0 / (atc.KAPPA * atc.R_AIR * t_std) * (
                    qc_over_p / den if den > 0.0 else 0.0)
                slope[j] = (sound * dmach_dh
                            + mach * sound / (2.0 * temperature) * _dt_dh(h))
                mach_row[j] = mach
                points[0, j], points[1, j], points[2, j] = h, mach, isa
                density[j] = pressure / (atc.R_AIR * temperature)
            if not inside:
                state[i] = 2
                break
            found, n1, per_engine, fuel_engine = _rated_points(points, rating, pair)
            if not found:
                state[i] = 2
                break
            for j in range(nn):
                q = a + j
                mass = ym[r, j]
                thrust = engines * per_engine[j]
                fuel[j] = engines * fuel_engine[j]
                gradient = per_node[5, q]
                tail[j] = (per_node[4, q] + gradient * yh[r, j] / FT) * KT
                qd = 0.5 * density[j] * tas[j]**2
                qs = qd * s_ref
                qsc = qs * mac
                d[MACH, j] = mach_row[j]
                d[CG, j] = per_node[2, q]
                d[WEIGHT, j] = mass * G0
                d[QS, j] = qs
                d[QSC, j] = qsc
                d[MASS, j] = mass
                d[KV1, j] = 1.0
                d[KW, j] = tas[j] / G0 * gradient * KT / FT * ratio[j]
                d[THRUST, j] = thrust
                sin_gamma = per_node[3, q] / (ratio[j] * tas[j])
                if sin_gamma < -1.0:
                    sin_gamma = -1.0
                elif sin_gamma > 1.0:
                    sin_gamma = 1.0
                d[GAMMA, j] = np.arcsin(sin_gamma)
                d[MOMENT, j] = thrust * constants[1] / qsc
                d[INERTIA, j] = 0.0
                d[GEAR_IN, j] = 1.0
            if flown:
                g = np.empty((p_alpha + 1, 3, nn))
                _terms_points(horner, mach_row, row_offset, n_twist, p_alpha, mach_lo,
                              mach_hi, g)
            else:
                g = blank
            xs, rs, cv, it, ins, jac = _newton_points(
                warm[:, a:b].copy(), d, unknown, max_step, tol, max_iter, constants, tables,
                flown, g, a_lo, a_hi, configured, config)
            if not cv.all():
                state[i] = 2  # the numpy pass, with its fallback, flies this one
                break
            # (``search`` None, a call without strategies: the choice is not compiled)
            if search is not None and not chosen and p + 1 == twist_pass:
                # the strategy's twist at this pass's trims, then the trims at that twist
                at_search = np.empty((4, nn))
                for j in range(nn):
                    at_search[0, j], at_search[1, j] = per_search[0, a + j], per_search[1, a + j]
                    at_search[2, j], at_search[3, j] = yh[r, j], per_node[1, a + j]
                chosen = choose_row[i]
                best, g, xs, rs, cv, it, ins, jac = _twist_pass(
                    xs, rs, jac, d[GAMMA], d, unknown, max_step, tol, max_iter, constants,
                    tables, configured, config, tas, ratio, tail, per_node[6, a:b] * KT, fuel,
                    at_search, mach_row, search, engine, chosen, row_offset)
                if not cv.all():
                    state[i] = 2
                    break
                flown = chosen
                a_lo, a_hi = search[11], search[12]  # (the fit's α range)
                row_twist[:] = best
            p += 1
            # the rates at the nodes and the first that ends the segment
            first = k
            f[:, :] = 0.0
            for j in range(nn):
                q = a + j
                gamma, dvdt = d[GAMMA, j], xs[2, j]
                hdot = tas[j] * math.sin(gamma) * ratio[j]
                along = tas[j] * math.cos(gamma)
                cross = per_node[6, q] * KT
                square = along**2 - cross**2
                gs = (math.sqrt(square) if square > 0.0 else math.nan) + tail[j]
                dc_dv = dcas_dtas[j]
                per = 1.0 / (dc_dv * dvdt - dc_dv * slope[j] * hdot)
                f1, f2, f3 = gs * per, -fuel[j] * per, hdot * per
                usable = (np.isfinite(per) and np.isfinite(f1) and np.isfinite(f2)
                          and np.isfinite(f3))
                stop = not (dvdt > 0.0) if end_test == 0 else not (dvdt < 0.0)
                if (not usable or not np.isfinite(gs) or (stop and not exempt[q])) \
                        and first == k:
                    first = j
                good[j] = usable
                if usable:
                    f[0, j], f[1, j], f[2, j], f[3, j] = per, f1, f2, f3
            for j in range(first + 1, k):
                f[0, j] = f[1, j] = f[2, j] = f[3, j] = 0.0
            _integrate_row(s, r, f, start, euler, new)
            converged = _converged(new, ym, yh, r, min(nn, first + 1), good, p, first_moved,
                                   rho, mass_tol, alt_tol, predictable, predicted_stop,
                                   max_contraction, p < twist_pass and not chosen)
            if secant:
                # (a node whose twist changed between the passes has no secant)
                for j in range(k):
                    used = j < nn and j <= first and good[j]
                    held = row_twist[j] if j < nn else math.nan
                    if not converged and stepping:
                        same = held == twist_before[j] or (
                            math.isnan(held) and math.isnan(twist_before[j]))
                        for u in range(4):
                            secants[u, j] = _secant(f[u, j], f_before[u, j], yh[r, j],
                                                    h_before[j],
                                                    used and used_before[j] and same)
                    used_before[j] = used
                    twist_before[j] = held
                if not converged and stepping:
                    _secant_step(s, r, yh, new, secants, euler)
                for j in range(k):
                    h_before[j] = yh[r, j]
                    for u in range(4):
                        f_before[u, j] = f[u, j]
                stepping = True
            _commit(a, nn, r, xs, rs, cv, it, ins, row_twist, new, yt, yx, ym, yh, warm, out_x,
                    out_r, out_conv, out_iter, out_inside, state_at, out_twist)
            done_passes[i] = p
            if converged:
                state[i] = 1
                break


@_per_row
def _secant(f: float, f_before: float, h: float, h_before: float, used: bool) -> float:
    """A rate's secant in the altitude between two passes, as
    :func:`perfbox.flight.altitude_secant.slopes` forms it (0 where it forms none)."""
    dh = h - h_before
    if not used or not abs(dh) >= MIN_CHANGE_M:
        return 0.0
    g = (f - f_before) / dh
    return g if np.isfinite(g) else 0.0


@_per_row
def _secant_step(s: FloatArray, r: int, yh: FloatArray, new: FloatArray, g: FloatArray,
                 euler: bool) -> None:
    """Row ``r``'s next states ``new`` (4, K), integrated from the trims at the altitudes
    ``yh[r]``, moved by the secant step of the rates' secants ``g`` (4, K), as
    :func:`perfbox.flight.altitude_secant.stepped` moves them (left as they are where it
    would leave them)."""
    k = s.shape[1]
    out = np.empty((4, k))
    for u in range(3):
        out[u, 0] = new[u, 0]
    ok = _corrected_row(s, r, yh[r], new[3], g[3], euler, out[3])
    sums = np.zeros(3)
    for j in range(1, k):
        ds = s[r, j] - s[r, j - 1]
        for u in range(3):
            before = g[u, j - 1] * (out[3, j - 1] - yh[r, j - 1])
            if euler:
                sums[u] += ds * before
            else:
                sums[u] += 0.5 * ds * (before + g[u, j] * (out[3, j] - yh[r, j]))
            out[u, j] = new[u, j] + sums[u]
    for j in range(k):
        for u in range(4):
            ok = ok and np.isfinite(out[u, j])
    if ok:
        for j in range(k):
            for u in range(4):
                new[u, j] = out[u, j]


@_per_row
def _integrate_row(s: FloatArray, r: int, f: FloatArray, start: FloatArray, euler: bool,
                   new: FloatArray) -> None:
    """The states ``new`` (4, K) of row ``r`` from its rates per unit of CAS ``f`` (4, K):
    as :func:`perfbox.flight.sweep._integrate` (the trapezoidal rule or Euler), in its
    order of operations."""
    k = s.shape[1]
    c = np.zeros(4)
    for u in range(4):
        new[u, 0] = start[u, r]
    for j in range(1, k):
        ds = s[r, j] - s[r, j - 1]
        for u in range(4):
            if euler:
                c[u] += ds * f[u, j - 1]
            else:
                c[u] += 0.5 * ds * (f[u, j - 1] + f[u, j])
            new[u, j] = c[u] + start[u, r]

