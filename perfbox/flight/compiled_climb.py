"""A climb's Picard passes compiled, scenario by scenario (the optional ``fast`` extra).

A pass of a climb's sweep (:func:`perfbox.flight.sweep._picard`), or of an idle descent's,
moves nothing of a node but its mass: the altitude, speeds, wind and rating's thrust and
fuel flow stay, so the trim equations change only in their weight and inertia terms.
Once the nodes' trim inputs are assembled, each pass is the trim of every node (the
compiled Newton iteration of :mod:`perfbox.trim.kernel`, from the previous pass's
unknowns), the rates dt/dh, dx/dh, dm/dh, the segment's quadrature and the convergence
test. This module runs those passes for each unconverged scenario in one compiled call,
until the scenario has converged, with the sweep's own rules:

- a scenario with a strategy chooses its nodes' twist in the sweep's twist pass, as
  :meth:`perfbox.flight.model.TrimModel.trim_nodes` does: the compiled search of
  :mod:`perfbox.trim.twist_kernel` from that pass's trims (their residuals and
  Jacobians by the trim kernel's own functions), then the trims again at the chosen
  twist (its winglet terms by :mod:`perfbox.aircraft.winglet.kernel`), which the later
  passes fly; it does not converge before that pass;
- a node is bad where its trim failed, a rate is not finite, no track can be held, or
  the segment's end test holds (a climb's rate below the residual rate, a node placed on
  a located ceiling excepted; an idle descent that does not descend); past the first bad
  node nothing is integrated;
- the trapezoidal rule with each step's time for a rate of climb linear in altitude, or
  Euler, in the operations' order of :func:`perfbox.flight.sweep._integrate`;
- converged when no node's mass moved by more than the tolerance, or (the wind not
  depending on the course) its last change and the contraction measured by the first two
  passes predict the next one within it;
- otherwise the next pass starts from the Newton step on the masses of
  :mod:`perfbox.flight.mass_newton` (the nodes' rate-of-climb derivatives in the mass from
  the Newton iteration's last Jacobians), and each node's trim from the pass's unknowns
  moved along their derivatives in the mass to its new mass.

A scenario whose trim does not converge at some node in a pass is handed back before that
pass: the sweep's numpy pass flies it again, with the scipy fallback of the trims. The
numpy passes stay the reference, and are what runs without numba or with
``set_kernel("numpy")``; the two agree to rounding (the compiled sine, cosine and
logarithm may differ from numpy's in the last bit).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox import compiled
from perfbox.aircraft.winglet import kernel as winglet_kernel
from perfbox.flight.mass_newton import MIN_DENOMINATOR
from perfbox.flight.model import CompiledTrims, TwistSearch
from perfbox.flight.segments import Climb, NodeStates
from perfbox.flight.state import NodeConditions, Scenarios, TrimmedNodes
from perfbox.trim import kernel, twist_kernel
from perfbox.trim.kernel import INERTIA, KV1, KW, MACH, MASS, WEIGHT
from perfbox.units import G0

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

RUNNING, CONVERGED, HANDED_BACK, EXHAUSTED = 0, 1, 2, 3
"""A scenario's state after the compiled passes: converged, handed back to the numpy pass
(a trim that did not converge), or out of passes."""


@dataclass(frozen=True)
class Rules:
    """The sweep's convergence rules (:mod:`perfbox.flight.sweep`), as its module holds them
    when the passes run."""

    mass_tolerance_kg: float
    altitude_tolerance_m: float
    predicted_stop: float
    max_contraction: float
    predictable: bool
    max_passes: int
    euler: bool
    twist_pass: int
    altitude_secant: bool = False
    """Whether an acceleration's passes take the secant step on its altitudes
    (:mod:`perfbox.flight.altitude_secant`)."""


@dataclass(frozen=True)
class Passes:
    """What the compiled passes did to the scenarios ``rows`` (segment rows) whose nodes are
    the flat positions ``at``: their last pass's ``nodes`` and ``trimmed`` (at ``at``), the
    state of each scenario (:data:`CONVERGED` ...), its number of passes, and the
    contraction ``rho`` of every row of the sweep."""

    rows: IntArray
    at: IntArray
    nodes: NodeConditions
    trimmed: TrimmedNodes
    state: IntArray
    passes: IntArray
    rho: FloatArray


END_TESTS = {"residual rate": 0, "not descending": 1}
"""The end tests of :attr:`perfbox.flight.segments.Climb.compiled_end`, by their code in the
compiled passes: the rate of climb below the residual rate (a climb), the rate of change of
altitude not negative (an idle descent)."""


def applies(segment: object, scenarios: Scenarios, limited: bool) -> bool:
    """Whether a sweep's passes may run compiled: a climb or an idle descent (a
    :class:`~perfbox.flight.segments.Climb` with its rates and a compiled end test) in a
    wind that does not depend on the course, without a twist actuator limit, with the
    compiled kernels in use."""
    kind = type(segment)
    return (isinstance(segment, Climb) and kind.rates is Climb.rates
            and kind.compiled_end in END_TESTS and not limited
            and compiled.kernel_name() == "numba"
            and (scenarios.wind_model is None or not scenarios.wind_model.needs_course))


def run(segment: Climb, trims: CompiledTrims, nodes: NodeConditions, rows: IntArray,
        at: IntArray, scenario_rows: IntArray, s: FloatArray, y: NodeStates,
        start: FloatArray, exempt: BoolArray | None, first_moved: FloatArray,
        rho: FloatArray, passes: int, rules: Rules,
        trimmed_at: Callable[..., TrimmedNodes]) -> Passes | None:
    """Run the passes of the scenarios ``scenario_rows`` of a climb's sweep to convergence.

    Parameters
    ----------
    segment : Climb
    trims : CompiledTrims
        The nodes' trims as the compiled solver reads them (the node model's
        ``compiled_trims`` of ``nodes``), and the unknowns the first pass starts from.
    nodes : NodeConditions
        The conditions of the scenarios' nodes, the flat positions ``at`` of the sweep
        (every valid node of each scenario, in order).
    rows : ndarray of int
        The segment row of every flat node of the sweep.
    at : ndarray of int
        The flat positions of the scenarios' nodes.
    scenario_rows : ndarray of int
        The segment rows run, increasing.
    s : ndarray, shape (m, K)
        The segment's altitudes [m].
    y : NodeStates
        The states at the nodes (m, K), updated in place for the rows run.
    start : ndarray, shape (4, m)
        The state at each row's first node.
    exempt : ndarray of bool, optional
        The flat nodes placed on a located event.
    first_moved, rho : ndarray, shape (m,)
        Each row's largest change of its first pass and the contraction of its first two
        (NaN before its second pass), updated in place.
    passes : int
        The passes run so far (0: none; the compiled passes are then the sweep's first).
    rules : Rules
    trimmed_at : callable
        The node model's ``compiled_trimmed``.

    Returns
    -------
    Passes or None
        None when no scenario got through a pass. Its trimmed nodes' ``attitude.warm_start``
        holds the unknowns the next pass starts from (where a row was handed back before
        its first compiled pass, those it was given).
    """
    offsets, cols = _layout(rows, at, scenario_rows, s.shape[0])
    c = nodes.condition
    n = at.size
    ratio = atm.rate_ratio_unchecked(c.altitude, c.isa_dev)
    tail, cross = _flat(nodes.wind.tail, n), _flat(nodes.wind.cross, n)
    fuel, dvdt = _flat(trims.inputs.fuel_flow, n), _flat(trims.inputs.dvdt, n)
    ex = np.zeros(n, dtype=bool) if exempt is None else np.ascontiguousarray(exempt[at])
    p = trims.prepared
    x0 = trims.start.copy()
    out = _outputs(x0, y, rows[at], cols, trims.twist_deg, passes, scenario_rows.size)
    sweep = _compiled()
    arrays = (y.t, y.x, y.mass, y.h)
    choose_row, per_search, constants, engine = _search_args(trims.search, offsets, n,
                                                             c.altitude, c.isa_dev)

    def part(first_row: int, stop_row: int) -> None:
        sweep(first_row, stop_row, scenario_rows, offsets, s, *arrays, start, x0, p.data, dvdt,
              trims.inertia, p.unknown, p.max_step, p.tol, p.max_iter, p.constants, p.tables,
              p.twist, p.g, p.alpha_lo_deg, p.alpha_hi_deg, p.configured, p.config,
              np.ascontiguousarray(c.tas, dtype=float), ratio, tail, cross, fuel,
              float(segment.residual_roc), END_TESTS[str(segment.compiled_end)], ex,
              first_moved, rho, passes,
              rules.max_passes, rules.mass_tolerance_kg, rules.altitude_tolerance_m,
              rules.predicted_stop, rules.max_contraction, rules.predictable, rules.euler,
              choose_row, per_search, rules.twist_pass, constants, engine, *out)

    _run_rows(part, offsets, n)
    if not (out.passes > passes).any():
        return None
    final = nodes.with_mass(out.state_at[2], out.state_at[1], None, None)
    trimmed = trimmed_at(trims, final, out.x, out.residual, out.converged, out.iterations,
                         out.in_range, out.twist)
    return Passes(rows=scenario_rows, at=at, nodes=final, trimmed=trimmed, state=out.state,
                  passes=out.passes, rho=rho)


class Outputs(NamedTuple):
    """What a compiled call of the passes fills, in the kernels' order: each node's
    unknowns, residuals, convergence, iterations and range flag at its last pass, its
    state (t, x, m, h) there (4, n) and twist [deg]; each row's state (:data:`CONVERGED`
    ...) and its passes."""

    x: FloatArray
    residual: FloatArray
    converged: BoolArray
    iterations: npt.NDArray[np.int64]
    in_range: BoolArray
    state_at: FloatArray
    twist: FloatArray
    state: npt.NDArray[np.int64]
    passes: npt.NDArray[np.int64]


def _flat(values: Any, n: int) -> FloatArray:
    """``values`` as a float64 array of the ``n`` nodes in the kernels' layout
    (:func:`perfbox.compiled.one_layout`; broadcast if need be)."""
    if isinstance(values, np.ndarray) and values.shape == (n,) and values.dtype == np.float64:
        return compiled.one_layout(values)
    return np.ascontiguousarray(np.broadcast_to(values, (n,)), dtype=float)


def _layout(rows: IntArray, at: IntArray, scenario_rows: IntArray, m: int
            ) -> tuple[IntArray, IntArray]:
    """Where each of the rows ``scenario_rows`` (of ``m``) starts among the flat nodes
    ``at`` (offsets, one more than the rows), and each node's column."""
    counts = np.bincount(rows[at], minlength=m)[scenario_rows]
    offsets = np.zeros(counts.size + 1, dtype=np.intp)
    np.cumsum(counts, out=offsets[1:])
    return offsets, _cols(offsets)


def _outputs(x0: FloatArray, y: NodeStates, node_rows: IntArray, cols: IntArray,
             twist_deg: FloatArray, passes: int, m: int) -> Outputs:
    """The outputs of a call of ``m`` rows whose nodes start from ``x0`` (3, n) at the states
    ``y`` (the rows ``node_rows``, columns ``cols``) and twists, after ``passes`` passes;
    ``y``'s arrays, which the call updates in place, checked writable and C-contiguous."""
    for a in (y.t, y.x, y.mass, y.h):
        assert a.flags.c_contiguous and a.flags.writeable
    n = x0.shape[1]
    return Outputs(x=x0.copy(), residual=np.zeros((3, n)), converged=np.zeros(n, dtype=bool),
                   iterations=np.zeros(n, dtype=np.int64), in_range=np.zeros(n, dtype=bool),
                   state_at=np.stack((y.t, y.x, y.mass, y.h))[:, node_rows, cols],
                   twist=np.array(twist_deg, dtype=float),
                   state=np.zeros(m, dtype=np.int64),
                   passes=np.full(m, passes, dtype=np.int64))


def _search_args(search: TwistSearch | None, offsets: IntArray, n: int, *more: Any
                 ) -> tuple[BoolArray, FloatArray, Any, Any]:
    """The twist choice's arguments of a call: which rows choose, each node's strategy
    code, cost index [kg/s] and ``more`` rows, the search's constants and engine tables
    (None, None: the kernel's variant without the choice)."""
    rows = offsets.size - 1
    if search is None:
        return np.zeros(rows, dtype=bool), np.zeros((2 + len(more), n)), None, None
    per_node = np.stack([search.code, search.cost_index_kg_s,
                         *(np.broadcast_to(a, (n,)) for a in more)]).astype(float)
    return (np.ascontiguousarray(search.chooses[offsets[:-1]]), per_node, search.constants,
            search.engine)


def _run_rows(part: Callable[[int, int], None], offsets: IntArray, n: int) -> None:
    """``part(first_row, stop_row)`` over the threads' parts of the ``n`` nodes
    (:func:`perfbox.compiled.run_split`), each cut at the start of a row."""
    compiled.run_split(lambda i, j: part(int(offsets.searchsorted(i)),
                                         int(offsets.searchsorted(j))), n)


def _cols(offsets: IntArray) -> IntArray:
    """The column of each flat node of rows whose nodes start at ``offsets``."""
    counts = np.diff(offsets)
    return np.arange(int(offsets[-1])) - np.repeat(offsets[:-1], counts)


_per_row = compiled.PerPoint()
_driver: Callable[..., Any] | None = None


def _compiled() -> Callable[..., Any]:
    """The compiled :func:`_climb_rows`, compiled (or loaded from numba's cache) once, with
    the trim kernel's compiled Newton iteration."""
    global _driver
    if _driver is None:
        compiled.jit_functions(globals(), _per_row.names, (), imported={
            "_newton_points": kernel._compiled(),
            "_search_points": twist_kernel._compiled(),
            "_terms_points": winglet_kernel._compiled(),
            "_newton_step": kernel._newton_step})
        _driver = globals()["_climb_rows"]
    return _driver


def _unbound(*args: Any) -> Any:  # bound to the compiled functions on compiling
    raise NotImplementedError


_newton_points = _search_points = _terms_points = _newton_step = _unbound


@_per_row
def _climb_rows(first_row: int, stop_row: int, order: IntArray, offsets: IntArray,
                s: FloatArray, yt: FloatArray, yx: FloatArray, ym: FloatArray, yh: FloatArray,
                start: FloatArray, warm: FloatArray, data: FloatArray, dvdt: FloatArray,
                inertia: bool, unknown: int, max_step: FloatArray, tol: float, max_iter: int,
                constants: FloatArray, tables: FloatArray, twist: bool, g: FloatArray,
                alpha_lo_deg: float, alpha_hi_deg: float, configured: bool, config: Any,
                tas: FloatArray, ratio: FloatArray, tail: FloatArray, cross: FloatArray,
                fuel: FloatArray, residual_roc: float, end_test: int, exempt: BoolArray,
                first_moved: FloatArray, rho: FloatArray, passes0: int, max_passes: int,
                mass_tol: float, alt_tol: float, predicted_stop: float,
                max_contraction: float, predictable: bool, euler: bool,
                choose_row: BoolArray, per_search: FloatArray, twist_pass: int,
                search: tuple[Any, ...] | None, engine: tuple[Any, ...] | None,
                out_x: FloatArray, out_r: FloatArray, out_conv: BoolArray,
                out_iter: npt.NDArray[np.int64], out_inside: BoolArray, state_at: FloatArray,
                out_twist: FloatArray, state: npt.NDArray[np.int64],
                done_passes: npt.NDArray[np.int64]) -> None:
    """The passes of the rows ``order[first_row:stop_row]`` (see :func:`run`); the nodes of
    ``order[i]`` are the flat nodes ``offsets[i]:offsets[i + 1]`` (its columns from 0).

    A row with ``choose_row`` chooses its nodes' twist in pass ``twist_pass``, as
    :meth:`perfbox.flight.model.TrimModel.trim_nodes` does: the compiled search
    (:func:`perfbox.trim.twist_kernel._search_points`, with ``search`` its constants and
    ``per_search`` each node's strategy code, cost index [kg/s], altitude [m] and ΔISA [K])
    from the pass's trims and their Jacobians, then the trims again at the chosen twist
    (:func:`_twist_pass`), which the later passes fly (``out_twist``); before that pass it
    does not converge.
    """
    k = s.shape[1]
    f = np.zeros((4, k))
    new = np.empty((4, k))
    good = np.zeros(k, dtype=np.bool_)
    g_fuel = np.zeros(k)  # each node's G [1/m] (perfbox.flight.mass_newton)
    dx_dm = np.zeros((3, k))  # its unknowns' derivatives in the mass [rad/kg]
    mass_at = np.zeros(k)  # the masses it was trimmed at [kg]
    for i in range(first_row, stop_row):
        r = order[i]
        a, b = offsets[i], offsets[i + 1]
        nn = b - a
        p = passes0
        flown = twist
        gg = g[:, :, a:b].copy() if twist else g
        a_lo, a_hi = alpha_lo_deg, alpha_hi_deg  # (the fit's with a twist flown)
        chosen = not choose_row[i]
        row_twist = out_twist[a:b].copy()
        while True:
            if p >= max_passes:
                state[i] = 3
                break
            d = data[:, a:b].copy()
            x_start = warm[:, a:b].copy()
            for j in range(nn):
                mass = ym[r, j]
                d[WEIGHT, j] = mass * G0
                d[MASS, j] = mass
                if inertia:
                    d[INERTIA, j] = mass * dvdt[a + j]
                if p > passes0 and unknown == 0:  # the last pass's unknowns at the new mass
                    for u in range(3):
                        x_start[u, j] += dx_dm[u, j] * (mass - mass_at[j])
            xs, rs, cv, it, ins, jac = _newton_points(
                x_start, d, unknown, max_step, tol, max_iter, constants, tables,
                flown, gg, a_lo, a_hi, configured, config)
            if not cv.all():
                state[i] = 2  # the numpy pass, with its fallback, flies this one
                break
            # (``search`` None, a call without strategies: the choice is not compiled)
            if search is not None and not chosen and p + 1 == twist_pass:
                # the strategy's twist at this pass's trims, then the trims at that twist
                chosen = choose_row[i]
                best, gg, xs, rs, cv, it, ins, jac = _twist_pass(
                    xs, rs, jac, xs[2], d, unknown, max_step, tol, max_iter, constants, tables,
                    configured, config, tas[a:b], ratio[a:b], tail[a:b], cross[a:b],
                    fuel[a:b], per_search[:, a:b], d[MACH], search, engine, chosen,
                    np.empty(nn))
                if not cv.all():
                    state[i] = 2
                    break
                flown = chosen
                a_lo, a_hi = search[11], search[12]  # (the fit's α range)
                row_twist[:] = best
            p += 1
            if unknown == 0:  # (γ the unknown: a climb at a rating)
                _mass_slopes(xs, jac, d, tas[a:b], ratio[a:b], fuel[a:b], g_fuel, dx_dm,
                             mass_at)
            # the rates at the nodes and the first that ends the climb
            first = k
            f[:, :] = 0.0
            for j in range(nn):
                q = a + j
                roc = tas[q] * math.sin(xs[2, j]) * ratio[q]
                along = tas[q] * math.cos(xs[2, j])
                square = along**2 - cross[q]**2
                gs = (math.sqrt(square) if square > 0.0 else math.nan) + tail[q]
                per = 1.0 / roc
                f1, f2 = gs * per, -fuel[q] * per
                usable = np.isfinite(per) and np.isfinite(f1) and np.isfinite(f2)
                if end_test == 0:
                    stop = not (roc >= residual_roc) and not exempt[q]
                else:
                    stop = not (roc < 0.0) and not exempt[q]
                if (not usable or not np.isfinite(gs) or stop) and first == k:
                    first = j
                good[j] = usable
                if usable:
                    f[0, j], f[1, j], f[2, j], f[3, j] = per, f1, f2, 1.0
            for j in range(first + 1, k):
                f[0, j] = f[1, j] = f[2, j] = f[3, j] = 0.0
            _integrate_row(s, r, f, start, euler, new)
            converged = _converged(new, ym, yh, r, min(nn, first + 1), good, p, first_moved,
                                   rho, mass_tol, alt_tol, predictable, predicted_stop,
                                   max_contraction, p < twist_pass and not chosen)
            if not converged and unknown == 0:
                for j in range(k):
                    if j >= nn or j > first or not good[j] or not np.isfinite(g_fuel[j]):
                        g_fuel[j] = 0.0
                _newton_masses(s, r, ym, new, g_fuel, euler)
            _commit(a, nn, r, xs, rs, cv, it, ins, row_twist, new, yt, yx, ym, yh, warm, out_x,
                    out_r, out_conv, out_iter, out_inside, state_at, out_twist)
            done_passes[i] = p
            if converged:
                state[i] = 1
                break


@_per_row
def _mass_slopes(xs: FloatArray, jac: FloatArray, d: FloatArray, tas: FloatArray,
                 ratio: FloatArray, fuel: FloatArray, g_fuel: FloatArray, dx_dm: FloatArray,
                 mass_at: FloatArray) -> None:
    """A row's nodes' mass sensitivities at their solved trims ``xs`` (3, nn), Jacobians
    ``jac`` and inputs ``d``, as :mod:`perfbox.flight.mass_newton` forms them: the unknowns'
    derivatives in the mass into ``dx_dm`` (3, K), G [1/m] into ``g_fuel`` (K,), the masses
    into ``mass_at``."""
    for j in range(xs.shape[1]):
        sin_g, cos_g = math.sin(xs[2, j]), math.cos(xs[2, j])
        w, mass = d[WEIGHT, j], d[MASS, j]
        dr = (-(sin_g * (d[KV1, j] + d[KW, j] * cos_g) + d[INERTIA, j] / w) / mass,
              -cos_g / mass, 0.0)
        slope = _newton_step(((jac[0, 0, j], jac[0, 1, j], jac[0, 2, j]),
                              (jac[1, 0, j], jac[1, 1, j], jac[1, 2, j]),
                              (jac[2, 0, j], jac[2, 1, j], jac[2, 2, j])), dr)
        roc = tas[j] * sin_g * ratio[j]
        g_fuel[j] = fuel[j] * (tas[j] * cos_g * ratio[j] * slope[2]) / (roc * roc)
        dx_dm[0, j], dx_dm[1, j], dx_dm[2, j] = slope
        mass_at[j] = mass


@_per_row
def _newton_masses(s: FloatArray, r: int, ym: FloatArray, new: FloatArray, g_fuel: FloatArray,
                   euler: bool) -> None:
    """Row ``r``'s next masses (``new[2]``, integrated from the trims at ``ym[r]``) corrected
    by the linearised step, as :func:`perfbox.flight.mass_newton.corrected` does (left as
    they are where it would leave them)."""
    out = np.empty(s.shape[1])
    if _corrected_row(s, r, ym[r], new[2], g_fuel, euler, out):
        for j in range(1, out.size):
            new[2, j] = out[j]


@_per_row
def _corrected_row(s: FloatArray, r: int, at: FloatArray, new: FloatArray, g: FloatArray,
                   euler: bool, out: FloatArray) -> bool:
    """The linearised step of :func:`perfbox.flight.mass_newton.correction` on row ``r``:
    the states ``new`` (K,) integrated from the trims at ``at`` (K,), whose rates'
    derivative in that state is ``g`` (K,), corrected into ``out`` (K,); whether the step
    holds (every node's implicit factor at least :data:`MIN_DENOMINATOR`, and finite)."""
    k = s.shape[1]
    out[0] = new[0]
    c = 0.0
    ok = True
    for j in range(1, k):
        ds = s[r, j] - s[r, j - 1]
        e0 = new[j - 1] - at[j - 1]
        if euler:
            c = c + ds * g[j - 1] * (e0 + c)
        else:
            e1 = new[j] - at[j]
            den = 1.0 - 0.5 * ds * g[j]
            ok = ok and den >= MIN_DENOMINATOR
            c = (c * (1.0 + 0.5 * ds * g[j - 1])
                 + 0.5 * ds * (g[j - 1] * e0 + g[j] * e1)) / den
        out[j] = new[j] + c
        ok = ok and np.isfinite(out[j])
    return ok


@_per_row
def _twist_pass(xs: FloatArray, r0: FloatArray, jac: FloatArray, gamma: FloatArray,
                d: FloatArray, unknown: int, max_step: FloatArray, tol: float, max_iter: int,
                constants: FloatArray, tables: FloatArray, configured: bool, config: Any,
                tas: FloatArray, ratio: FloatArray, tail: FloatArray, cross: FloatArray,
                fuel: FloatArray, per_search: FloatArray, mach: FloatArray,
                search: tuple[Any, ...], engine: tuple[Any, ...], chosen: bool,
                offset: FloatArray) -> tuple[Any, ...]:
    """One row's twist pass, as :meth:`perfbox.flight.model.TrimModel.trim_nodes` makes it:
    the twist [deg] the compiled search chooses at the row's solved trims ``xs`` (their
    residuals ``r0`` and Jacobians ``jac`` there, from the Newton iteration's last
    evaluation, as ``Problem.fun_jac`` forms them for
    :func:`perfbox.trim.twist_kernel.search`; their path angles ``gamma`` [rad]), then the
    winglet terms at the nodes' Mach numbers ``mach`` and those twists (clipped to the
    fit's range, as ``WingletFit.twist_terms`` clips them; their offsets from the fit's
    reference twist into ``offset``), then the trims again at them from ``xs``.

    ``search`` holds the search's constants (:attr:`TwistSearch.constants`), ``engine``
    its engine tables, ``per_search`` each node's strategy code, cost index [kg/s],
    altitude [m] and ΔISA [K]; ``chosen`` is the trim solver's twist flag (the row's
    choice, passed as a bool, not the literal, so that the solver keeps one signature).
    Returns the twists, the terms and the Newton iteration's outputs.
    """
    (horner, n_twist, p_alpha, mach_lo, mach_hi, twist_ref, twist_lo, twist_hi, grid,
     stencils, kind, fit_alpha_lo, fit_alpha_hi) = search
    nn = xs.shape[1]
    per_point = np.empty((9, nn))
    for j in range(nn):
        along = tas[j] * math.cos(gamma[j])
        square = along**2 - cross[j]**2
        gs = (math.sqrt(square) if square > 0.0 else math.nan) + tail[j]
        per_point[0, j], per_point[1, j] = per_search[0, j], per_search[1, j]
        per_point[2, j], per_point[3, j], per_point[4, j] = gs, tas[j], ratio[j]
        per_point[5, j], per_point[6, j] = gamma[j], fuel[j]
        per_point[7, j], per_point[8, j] = per_search[2, j], per_search[3, j]
    (count, e_grids, e_sizes, n1_nodes, e_values, f_grids, f_starts, f_sizes, f_inv_h,
     f_strides, f_offsets, f_stack) = engine
    best = _search_points(xs, r0, jac, d, unknown, constants, tables, horner, n_twist, p_alpha,
                          mach_lo, mach_hi, twist_ref, twist_lo, twist_hi, fit_alpha_lo,
                          fit_alpha_hi, grid, stencils, kind, per_point, count, e_grids,
                          e_sizes, n1_nodes, e_values, f_grids, f_starts, f_sizes, f_inv_h,
                          f_strides, f_offsets, f_stack)
    for j in range(nn):
        x = best[j]
        x = twist_lo if x < twist_lo else (twist_hi if x > twist_hi else x)
        offset[j] = x - twist_ref
    terms = np.empty((p_alpha + 1, 3, nn))
    _terms_points(horner, mach, offset, n_twist, p_alpha, mach_lo, mach_hi, terms)
    x1, r1, cv, it, ins, jac1 = _newton_points(xs, d, unknown, max_step, tol, max_iter,
                                               constants, tables, chosen, terms,
                                               fit_alpha_lo, fit_alpha_hi, configured, config)
    return best, terms, x1, r1, cv, it, ins, jac1


@_per_row
def _commit(a: int, nn: int, r: int, xs: FloatArray, rs: FloatArray, cv: BoolArray,
            it: npt.NDArray[np.int64], ins: BoolArray, twist: FloatArray, new: FloatArray,
            yt: FloatArray, yx: FloatArray, ym: FloatArray, yh: FloatArray, warm: FloatArray,
            out_x: FloatArray, out_r: FloatArray, out_conv: BoolArray,
            out_iter: npt.NDArray[np.int64], out_inside: BoolArray, state_at: FloatArray,
            out_twist: FloatArray) -> None:
    """Row ``r``'s pass done: its ``nn`` nodes' trims (the flat nodes from ``a``), twists and
    states (t, x, m, h) at which they were trimmed into the outputs, the unknowns into the
    next pass's start ``warm``, and the row's integrated states ``new`` (4, K) into its
    states."""
    for j in range(nn):
        q = a + j
        out_twist[q] = twist[j]
        state_at[0, q], state_at[1, q] = yt[r, j], yx[r, j]
        state_at[2, q], state_at[3, q] = ym[r, j], yh[r, j]
        out_conv[q] = cv[j]
        out_iter[q] = it[j]
        out_inside[q] = ins[j]
        for u in range(3):
            out_x[u, q] = xs[u, j]
            out_r[u, q] = rs[u, j]
            warm[u, q] = xs[u, j]
    for j in range(new.shape[1]):
        yt[r, j], yx[r, j], ym[r, j], yh[r, j] = new[0, j], new[1, j], new[2, j], new[3, j]


@_per_row
def _converged(new: FloatArray, ym: FloatArray, yh: FloatArray, r: int, used: int,
               good: BoolArray, p: int, first_moved: FloatArray, rho: FloatArray,
               mass_tol: float, alt_tol: float, predictable: bool, predicted_stop: float,
               max_contraction: float, choosing: bool) -> bool:
    """Whether row ``r`` has converged after its pass ``p``: the sweep's test
    (:func:`perfbox.flight.sweep._picard`) on the largest change of the mass and altitude
    of its first ``used`` nodes where ``good``, from ``ym``, ``yh`` to ``new`` (rows 2, 3),
    or on its prediction from the contraction ``rho`` (measured here by the first two
    passes, with ``first_moved``); never while the strategy has yet to choose
    (``choosing``)."""
    moved = 0.0
    for j in range(used):
        if good[j]:
            v = abs(new[2, j] - ym[r, j]) / mass_tol + abs(new[3, j] - yh[r, j]) / alt_tol
            if v > moved:
                moved = v
    if p == 1:
        first_moved[r] = moved
    elif p == 2:
        rho[r] = moved / first_moved[r] if first_moved[r] > 0.0 else math.inf
    converged = moved <= 1.0
    if predictable and p >= 2:
        c = rho[r]
        converged = converged or (moved <= predicted_stop and c <= max_contraction
                                  and moved * c / (1.0 - c) <= 1.0)
    return converged and not choosing


@_per_row
def _integrate_row(s: FloatArray, r: int, f: FloatArray, start: FloatArray, euler: bool,
                   new: FloatArray) -> None:
    """The states ``new`` (4, K) of row ``r`` from its rates per metre ``f`` (4, K): as
    :func:`perfbox.flight.sweep._integrate` of a climb, in its order of operations."""
    k = s.shape[1]
    c0 = c1 = c2 = c3 = 0.0
    for u in range(4):
        new[u, 0] = start[u, r]
    for j in range(1, k):
        ds = s[r, j] - s[r, j - 1]
        if euler:
            i0, i1, i2, i3 = ds * f[0, j - 1], ds * f[1, j - 1], ds * f[2, j - 1], ds * f[3, j - 1]
        else:
            i0 = 0.5 * ds * (f[0, j - 1] + f[0, j])
            i1 = 0.5 * ds * (f[1, j - 1] + f[1, j])
            i2 = 0.5 * ds * (f[2, j - 1] + f[2, j])
            i3 = 0.5 * ds * (f[3, j - 1] + f[3, j])
            r0, r1 = 1.0 / f[0, j - 1], 1.0 / f[0, j]
            ratio = r1 / r0
            if abs(ratio - 1.0) > 1e-9:
                dt = ds * np.log(ratio) / (r1 - r0)
            else:
                dt = 2.0 * ds / (r0 + r1)
            t1 = dt * (0.5 * (f[1, j - 1] * r0 + f[1, j] * r1))
            t2 = dt * (0.5 * (f[2, j - 1] * r0 + f[2, j] * r1))
            if (np.isfinite(dt) and np.isfinite(t1) and np.isfinite(t2) and np.isfinite(ds)
                    and r0 * r1 > 0.0):
                i0, i1, i2, i3 = dt, t1, t2, ds
        c0 += i0
        c1 += i1
        c2 += i2
        c3 += i3
        new[0, j] = c0 + start[0, r]
        new[1, j] = c1 + start[1, r]
        new[2, j] = c2 + start[2, r]
        new[3, j] = c3 + start[3, r]
