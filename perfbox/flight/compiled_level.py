"""Level flight's and a given path's Picard passes compiled, scenario by scenario (the
optional ``fast`` extra).

A pass of a cruise's sweep (:func:`perfbox.flight.sweep._picard`, a
:class:`~perfbox.flight.segments.Level` segment), or of a descent on a given air-relative
path (:class:`~perfbox.flight.descent.PathDescent`, the final approach), moves nothing of a
node but its mass, as a climb's does: the altitude, speed, wind, configuration and the
trims' inputs stay, the thrust is the trim's third unknown. Each pass is the trim of every
node (the compiled Newton iteration of :mod:`perfbox.trim.kernel`, from the previous pass's
unknowns), the engine state of its thrust (the N1 that gives it, the fuel flow there, the
N1 of MCR and on a path the idle thrust: :func:`perfbox.aircraft.engine_kernel._level_points`,
the lookups of ``EngineModel.level_state``), the rates (in level flight dt/dx = 1/GS and
dm/dx = −W_f/GS; on a path those of a climb, per metre of altitude, at the path's γ), the
segment's quadrature and the convergence test, with the rules of
:mod:`perfbox.flight.compiled_climb`:

- a scenario with a strategy chooses its nodes' twist in the sweep's twist pass (the
  compiled search, each candidate's fuel flow that of its own thrust), then trims again
  at the chosen twist;
- a node is bad where a rate is not finite, no track can be held, or the level flight
  needs more thrust than the MCR rating gives (level flight's end test; a path has none);
  past the first bad node nothing is integrated;
- the trapezoidal rule in distance, or Euler, in the operations' order of
  :func:`perfbox.flight.sweep._integrate` (on a path its climb steps).

A scenario whose trim does not converge at some node in a pass, whose nodes leave the
engine tables' ratings, or (on a path) where idle thrust is more than the path needs (the
numpy pass then trims the speedbrakes), is handed back before that pass to the sweep's
numpy pass. A sweep of more than :data:`MAX_ROWS` unconverged scenarios, or of one node per
scenario, stays in numpy passes. The numpy passes stay the reference; the two agree to
rounding.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox import compiled
from perfbox.aircraft import engine_kernel
from perfbox.flight import compiled_accel, compiled_climb
from perfbox.flight.compiled_climb import (
    Passes,
    Rules,
    _flat,
    _layout,
    _outputs,
    _run_rows,
    _search_args,
)
from perfbox.flight.model import CompiledTrims
from perfbox.flight.segments import Climb, Level, NodeStates
from perfbox.flight.state import NodeConditions, Scenarios, TrimmedNodes
from perfbox.trim import kernel
from perfbox.trim.kernel import GAMMA, MACH, MASS, WEIGHT
from perfbox.units import G0

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

END_TESTS = {"above MCR": 0, "path": 1}
"""The segments' ``compiled_end`` this module runs: level flight's
(:attr:`perfbox.flight.segments.Level.compiled_end`: the thrust needs an N1 above the MCR
rating's, or more than the table gives) and a given path's (``"path"``: none)."""


MAX_ROWS = 128
"""The most unconverged scenarios of a sweep whose passes run compiled; in a larger sweep,
and in a sweep of one node per scenario (a cruise of no extent), numpy's vectorised passes
are as fast. Measured, the cruise of a climb and 900 km cruise on one thread, compiled
against numpy: 0.43x the time at 1 scenario, 0.69x at 16, 0.86x at 64, 1.02x at 128,
1.14x at 512; a cruise of one node 1.2x at 1 scenario, 1.4x at 64."""


def applies(segment: object, scenarios: Scenarios, limited: bool) -> bool:
    """Whether a sweep's passes may run compiled: level flight (a
    :class:`~perfbox.flight.segments.Level` with its rates and end test) or a given path (a
    :class:`~perfbox.flight.segments.Climb` with a climb's rates whose ``compiled_end`` is
    ``"path"``) in a wind that does not depend on the course, without a twist actuator
    limit, with the compiled kernels in use."""
    kind = type(segment)
    end = getattr(kind, "compiled_end", None)
    level = (isinstance(segment, Level) and kind.rates is Level.rates
             and kind.stops is Level.stops and end == "above MCR")
    path = isinstance(segment, Climb) and kind.rates is Climb.rates and end == "path"
    return ((level or path) and not limited and compiled.kernel_name() == "numba"
            and (scenarios.wind_model is None or not scenarios.wind_model.needs_course))


def run(segment: Level | Climb, trims: CompiledTrims, engine: tuple[Any, ...],
        nodes: NodeConditions, rows: IntArray, at: IntArray, scenario_rows: IntArray,
        s: FloatArray, y: NodeStates, start: FloatArray, exempt: BoolArray | None,
        first_moved: FloatArray, rho: FloatArray, passes: int, rules: Rules,
        trimmed_at: Callable[..., TrimmedNodes]) -> Passes | None:
    """Run the passes of the scenarios ``scenario_rows`` of a level flight's or a given
    path's sweep to convergence.

    Arguments as :func:`perfbox.flight.compiled_climb.run` (``s``: the ground distances
    [m] of level flight, a path's altitudes [m]); ``engine`` is the engine count and the
    engine's level-flight lookups as the compiled passes read them
    (:meth:`perfbox.aircraft.engine.EngineModel.compiled_level`).
    """
    path = END_TESTS[str(type(segment).compiled_end)] == 1
    offsets, cols = _layout(rows, at, scenario_rows, s.shape[0])
    c = nodes.condition
    n = at.size
    tail, cross = _flat(nodes.wind.tail, n), _flat(nodes.wind.cross, n)
    points = np.ascontiguousarray(np.stack([np.broadcast_to(a, (n,)) for a in (
        c.altitude, c.mach, c.isa_dev)]), dtype=float)
    ex = np.zeros(n, dtype=bool) if exempt is None else np.ascontiguousarray(exempt[at])
    p = trims.prepared
    x0 = trims.start.copy()
    out = _outputs(x0, y, rows[at], cols, trims.twist_deg, passes, scenario_rows.size)
    sweep = _compiled()
    arrays = (y.t, y.x, y.mass, y.h)
    ratio = atm.rate_ratio_unchecked(c.altitude, c.isa_dev)
    choose_row, per_search, constants, search_engine = _search_args(
        trims.search, offsets, n, c.altitude, c.isa_dev)
    count, level_tables = engine[0], engine[1:]

    def part(first_row: int, stop_row: int) -> None:
        sweep(first_row, stop_row, scenario_rows, offsets, s, *arrays, start, x0, p.data,
              p.unknown, p.max_step, p.tol, p.max_iter, p.constants, p.tables, p.twist, p.g,
              p.alpha_lo_deg, p.alpha_hi_deg, p.configured, p.config,
              np.ascontiguousarray(c.tas, dtype=float), ratio, tail, cross, points,
              float(count), level_tables, path, ex, first_moved, rho, passes,
              rules.max_passes, rules.mass_tolerance_kg, rules.altitude_tolerance_m,
              rules.predicted_stop, rules.max_contraction, rules.predictable, rules.euler,
              choose_row, per_search, rules.twist_pass, constants, search_engine, *out)

    _run_rows(part, offsets, n)
    if not (out.passes > passes).any():
        return None
    final = nodes.with_mass(out.state_at[2], out.state_at[1] if path else s[rows[at], cols],
                            None, None)
    trimmed = trimmed_at(trims, final, out.x, out.residual, out.converged, out.iterations,
                         out.in_range, out.twist)
    return Passes(rows=scenario_rows, at=at, nodes=final, trimmed=trimmed, state=out.state,
                  passes=out.passes, rho=rho)


_per_row = compiled.PerPoint()
_driver: Callable[..., Any] | None = None


def _compiled() -> Callable[..., Any]:
    """The compiled :func:`_level_rows`, compiled (or loaded from numba's cache) once, with
    the trim kernel's Newton iteration, the engine's level-flight lookups and the climb's
    shared pieces of a pass."""
    global _driver
    if _driver is None:
        compiled_climb._compiled()
        compiled_accel._compiled()
        compiled.jit_functions(globals(), _per_row.names, (), imported={
            "_newton_points": kernel._compiled(),
            "_level_points": engine_kernel._compiled("_level_points"),
            "_twist_pass": compiled_climb._twist_pass, "_converged": compiled_climb._converged,
            "_commit": compiled_climb._commit,
            "_integrate_row": compiled_accel._integrate_row,
            "_climb_steps": compiled_climb._integrate_row})
        _driver = globals()["_level_rows"]
    return _driver


def _unbound(*args: Any) -> Any:  # bound to the compiled functions on compiling
    raise NotImplementedError


_newton_points = _level_points = _unbound
_twist_pass = _converged = _commit = _integrate_row = _climb_steps = _unbound


@_per_row
def _level_rows(first_row: int, stop_row: int, order: IntArray, offsets: IntArray,
                s: FloatArray, yt: FloatArray, yx: FloatArray, ym: FloatArray, yh: FloatArray,
                start: FloatArray, warm: FloatArray, data: FloatArray, unknown: int,
                max_step: FloatArray, tol: float, max_iter: int, constants: FloatArray,
                tables: FloatArray, twist: bool, g: FloatArray, alpha_lo_deg: float,
                alpha_hi_deg: float, configured: bool, config: Any, tas: FloatArray,
                ratio: FloatArray, tail: FloatArray, cross: FloatArray, points: FloatArray,
                engines: float, level: tuple[Any, ...], path: bool, exempt: BoolArray,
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
    ``order[i]`` are the flat nodes ``offsets[i]:offsets[i + 1]`` (its columns from 0),
    ``points`` their (h [m], M, ΔISA [K]) and ``level`` the engine's lookups
    (:func:`perfbox.aircraft.engine_kernel._level_points` after the points and the
    thrusts); ``path``: the nodes are a given path's (its γ in ``data``), swept in
    altitude. A row with ``choose_row`` chooses its nodes' twist in pass ``twist_pass`` as
    :func:`perfbox.flight.compiled_climb._climb_rows` does."""
    grids, sizes, n1_nodes, values, mcr, idle, pair = level
    k = s.shape[1]
    f = np.zeros((4, k))
    new = np.empty((4, k))
    good = np.zeros(k, dtype=np.bool_)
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
        row_points = points[:, a:b].copy()
        per_engine = np.empty(nn)
        while True:
            if p >= max_passes:
                state[i] = 3
                break
            d = data[:, a:b].copy()
            for j in range(nn):
                mass = ym[r, j]
                d[WEIGHT, j] = mass * G0
                d[MASS, j] = mass
            xs, rs, cv, it, ins, jac = _newton_points(
                warm[:, a:b].copy(), d, unknown, max_step, tol, max_iter, constants, tables,
                flown, gg, a_lo, a_hi, configured, config)
            if not cv.all():
                state[i] = 2  # the numpy pass, with its fallback, flies this one
                break
            # (``search`` None, a call without strategies: the choice is not compiled)
            if search is not None and not chosen and p + 1 == twist_pass:
                # (a candidate's fuel flow is that of its own thrust: none given)
                chosen = choose_row[i]
                best, gg, xs, rs, cv, it, ins, jac = _twist_pass(
                    xs, rs, jac, d[GAMMA], d, unknown, max_step, tol, max_iter, constants,
                    tables, configured, config, tas[a:b], ratio[a:b], tail[a:b], cross[a:b],
                    np.zeros(nn), per_search[:, a:b], d[MACH], search, engine, chosen,
                    np.empty(nn))
                if not cv.all():
                    state[i] = 2
                    break
                flown = chosen
                a_lo, a_hi = search[11], search[12]  # (the fit's α range)
                row_twist[:] = best
            # the engine state of each node's thrust (outside a rating's table: numpy's error)
            for j in range(nn):
                per_engine[j] = xs[2, j] / engines
            found, n1, achieved, fuel_engine, n1_mcr, idle_thrust = _level_points(
                row_points, per_engine, grids, sizes, n1_nodes, values, mcr, idle, path, pair)
            if not found:
                state[i] = 2
                break
            if path:  # idle thrust more than the path needs: the numpy pass's speedbrakes
                below = False
                for j in range(nn):
                    if xs[2, j] < engines * idle_thrust[j]:
                        below = True
                if below:
                    state[i] = 2
                    break
            p += 1
            # the rates at the nodes and the first that ends the level flight
            first = k
            f[:, :] = 0.0
            for j in range(nn):
                q = a + j
                gamma = d[GAMMA, j]
                along = tas[q] * math.cos(gamma)
                square = along**2 - cross[q]**2
                gs = (math.sqrt(square) if square > 0.0 else math.nan) + tail[q]
                with_fuel = engines * fuel_engine[j]
                if path:  # per metre of altitude, as a climb's
                    per = 1.0 / (tas[q] * math.sin(gamma) * ratio[q])
                    f1, f3 = gs * per, 1.0
                    stop = False
                else:  # per metre of ground distance
                    per = 1.0 / gs
                    f1, f3 = 1.0, 0.0
                    stop = ((n1[j] > n1_mcr[j] + 1e-9)
                            or (per_engine[j] > achieved[j] * (1 + 1e-9) + 1e-6))
                f2 = -with_fuel * per
                usable = np.isfinite(per) and np.isfinite(f1) and np.isfinite(f2)
                if (not usable or not np.isfinite(gs) or (stop and not exempt[q])) \
                        and first == k:
                    first = j
                good[j] = usable
                if usable:
                    f[0, j], f[1, j], f[2, j], f[3, j] = per, f1, f2, f3
            for j in range(first + 1, k):
                f[0, j] = f[1, j] = f[2, j] = f[3, j] = 0.0
            if path:
                _climb_steps(s, r, f, start, euler, new)
            else:
                _integrate_row(s, r, f, start, euler, new)
            converged = _converged(new, ym, yh, r, min(nn, first + 1), good, p, first_moved,
                                   rho, mass_tol, alt_tol, predictable, predicted_stop,
                                   max_contraction, p < twist_pass and not chosen)
            _commit(a, nn, r, xs, rs, cv, it, ins, row_twist, new, yt, yx, ym, yh, warm, out_x,
                    out_r, out_conv, out_iter, out_inside, state_at, out_twist)
            done_passes[i] = p
            if converged:
                state[i] = 1
                break
