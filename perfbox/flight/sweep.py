"""Segment-wide sweeps: every node of a segment, for every scenario, in one trim per pass.

A segment (:mod:`perfbox.flight.segments`) knows its nodes in advance. A
sweep trims all of them, for all scenarios of the batch, in one batched solve
(the node model's :meth:`~perfbox.flight.model.NodeModel.trim_nodes`), then
integrates time, distance, mass (and altitude, in an acceleration) over the
segment's variable by

- the **trapezoidal rule** (default, second order, no extra trims), or
- **Euler** (``integrator="euler"``): the rates at each step's start node,
  the first-order algorithm of the published model.

The masses (and altitudes) along the segment enter the trims, so the sweep
repeats — Picard iteration, each pass warm-started from the previous one —
until no node's mass moves by more than :data:`MASS_TOLERANCE_KG` (nor its
altitude by :data:`ALTITUDE_TOLERANCE_M`); a scenario that has converged is
frozen. Where the wind does not depend on the course, a sweep whose twist is
settled also stops when its last change is small (:data:`PREDICTED_STOP`) and
the contraction its first two passes measured predicts the next change within
the tolerance. A climb's (or idle descent's) next pass starts from a Newton step
on the masses (:mod:`perfbox.flight.mass_newton`), not from the masses the pass
integrated, and an acceleration's from a secant step on its altitudes
(:mod:`perfbox.flight.altitude_secant`): the same fixed point, a pass fewer.
Typically 2–4 passes. The strategies choose each node's twist in pass
:data:`TWIST_PASS`, at the masses the passes before integrated (those fly the
reference twist: the first pass's masses are the start's, too far off for a
choice worth its search), and keep it after; a scenario with a strategy runs that
pass at least. With a twist
actuator limit (:mod:`perfbox.flight.actuator`) the later passes fly the twist
the actuator can follow of that choice, at the latest pass's node times, and a
scenario has converged when that twist, too, has stopped moving (by
:data:`TWIST_TOLERANCE_DEG`).

Events found at the nodes are located between them and the segment is cut
there: a climb whose rate of climb falls below the residual rate ends where
it equals it (regula falsi on trims, to :data:`EVENT_TOLERANCE_M`); an
acceleration that cannot gain speed, or level flight needing more than MCR,
ends at the last good node. The cut segment is swept again.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, is_dataclass, replace
from enum import StrEnum
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox.flight import (
    actuator,
    altitude_secant,
    compiled_accel,
    compiled_climb,
    compiled_level,
    mass_newton,
)
from perfbox.flight.model import NodeModel
from perfbox.flight.segments import Accel, Climb, Level, NodeStates, Segment, node_conditions
from perfbox.flight.state import NodeConditions, Scenarios, TrimmedNodes
from perfbox.trim.twist import FIXED_CODE
from perfbox.units import FT, KT

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

MASS_TOLERANCE_KG = 1e-3
"""Picard convergence: largest change of a node's mass between passes [kg]."""
ALTITUDE_TOLERANCE_M = 1e-3
"""Picard convergence: largest change of a node's altitude between passes [m]."""
MAX_PASSES = 25
"""Passes after which a sweep stops iterating."""
TWIST_PASS = 2
"""The pass in which the strategies choose the twist (the passes before fly the reference
twist; the later ones keep the choice)."""
PREDICTED_STOP = 50.0
"""A sweep also stops when its last pass moved no node's mass (or altitude) by more than
this many tolerances (50 g, 5 cm) and its measured contraction predicts the next pass to
move none by more than one (not where the wind depends on the course)."""
MAX_CONTRACTION = 0.5
"""The largest contraction rate (change of a pass over the change of the one before) at
which a sweep stops on its predicted next change rather than on its last one."""
TWIST_TOLERANCE_DEG = 1e-7
"""Picard convergence with a twist actuator limit: largest change of a node's twist [deg]."""
EVENT_TOLERANCE_M = 0.01 * FT
"""Bracket width at which a located ceiling stops [m]."""


class Integrator(StrEnum):
    """Quadrature over a segment's nodes."""

    TRAPEZOIDAL = "trapezoidal"
    EULER = "euler"


@dataclass(frozen=True)
class SweptSegment:
    """A segment flown by every scenario ``idx``.

    ``s`` and ``y`` are (m, K): the segment variable and the state at each
    node (the row's nodes past ``last`` repeat its end); ``trimmed`` and
    ``nodes`` are flat over the valid nodes (row-major, rows ``rows`` and
    columns ``cols``). ``stopped`` holds '' for a completed segment, else
    ``"ceiling"`` or ``"failed"``, with the reason in ``reason``.
    """

    segment: Segment
    idx: IntArray
    s: FloatArray
    y: NodeStates
    last: IntArray
    rows: IntArray
    cols: IntArray
    nodes: NodeConditions
    trimmed: TrimmedNodes
    stopped: npt.NDArray[np.object_]
    reason: npt.NDArray[np.object_]
    passes: int

    def truncated(self, last: IntArray) -> SweptSegment:
        """The segment cut at the nodes ``last`` (m,), no later than its own last nodes."""
        last = np.minimum(last, self.last)
        keep = self.cols <= last[self.rows]
        return replace(self, last=last, rows=self.rows[keep], cols=self.cols[keep],
                       nodes=_take(self.nodes, keep), trimmed=_take(self.trimmed, keep))

    def end(self) -> NodeStates:
        """The state at each row's last node, (m,)."""
        r = np.arange(self.idx.size)
        return NodeStates(*(a[r, self.last] for a in (self.y.t, self.y.x, self.y.mass, self.y.h)))


def _integrate(s: FloatArray, f: FloatArray, y0: FloatArray, euler: bool,
               climb: bool = False) -> FloatArray:
    """Cumulative quadrature of rates ``f`` (q, m, K) over ``s`` (m, K) from ``y0`` (q, m).

    In a climb (``f`` = 1/RoC, GS/RoC, −W_f/RoC, 1 per metre of altitude) the
    second-order rule takes each step's time for a rate of climb linear in
    altitude across the step, Δt = Δh ln(RoC₁/RoC₀)/(RoC₁ − RoC₀) (exact then; the
    rate of climb of a climb is nearly linear in altitude, 1/RoC is not), and the
    distance and fuel by the trapezoidal rule in time over it.
    """
    ds = np.diff(s, axis=1)
    inc = ds * f[:, :, :-1] if euler else 0.5 * ds * (f[:, :, :-1] + f[:, :, 1:])
    if climb and not euler:
        inc = _climb_steps(ds, f, inc)
    out = np.empty_like(f)
    out[:, :, 0] = y0
    np.cumsum(inc, axis=2, out=out[:, :, 1:])
    out[:, :, 1:] += y0[:, :, None]
    return out


def _climb_steps(ds: FloatArray, f: FloatArray, trapezoid: FloatArray) -> FloatArray:
    """Climb steps for a rate of climb linear in altitude (see :func:`_integrate`); the
    trapezoid where a node has no rate (a zeroed or failed node)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        roc = 1.0 / f[0]
        r0, r1 = roc[:, :-1], roc[:, 1:]
        ratio = r1 / r0
        dt = np.where(np.abs(ratio - 1.0) > 1e-9, ds * np.log(ratio) / (r1 - r0),
                      2.0 * ds / (r0 + r1))
        mean = 0.5 * (f[1:3, :, :-1] * r0 + f[1:3, :, 1:] * r1)  # GS and -W_f at the ends
        steps = np.concatenate((dt[None], dt[None] * mean, ds[None]), axis=0)
    # the same rule for a rate of descent (both rates negative: a descent swept upwards)
    usable = np.isfinite(steps).all(axis=0) & (r0 * r1 > 0.0)
    return np.where(usable[None], steps, trapezoid)

def _pass(segment: Segment, model: NodeModel, scenarios: Scenarios, idx: IntArray,
          s: FloatArray, y: NodeStates, rows: IntArray, cols: IntArray,
          twist: FloatArray | None, warm: FloatArray | None, choose: bool,
          exempt: BoolArray | None = None,
          prior: tuple[NodeConditions, TrimmedNodes, IntArray | None] | None = None
          ) -> tuple[NodeConditions, TrimmedNodes, FloatArray, BoolArray]:
    """Trim every valid node once; return its conditions, trims, rates (4, n) and bad mask.

    ``exempt`` marks nodes placed on a located event (a ceiling): they sit on the
    stop condition by construction, so only a failed trim makes them bad. ``prior`` is
    the previous pass's conditions and trims of every node and the nodes picked now
    (None: all), where only the masses moved since (:func:`_mass_only`).
    """
    flat = NodeStates(*(a[rows, cols] for a in (y.t, y.x, y.mass, y.h)))
    if prior is None:
        nodes = node_conditions(segment, scenarios, idx[rows], rows, s[rows, cols], flat)
    else:
        before, done, picked = prior
        inputs = done.inputs
        if inputs is not None and picked is not None:
            inputs = inputs.take(picked)
        nodes = before.with_mass(flat.mass, s[rows, cols] if isinstance(segment, Level)
                                 else flat.x, picked, inputs)
    # a segment whose law depends on the nodes' conditions (a planned path in a wind) has
    # law_at
    law_at = getattr(segment, "law_at", None)
    law = segment.law(rows) if law_at is None else law_at(rows, nodes)
    trimmed = model.trim_nodes(nodes, law, scenarios=scenarios, twist_deg=twist,
                               choose_twist=choose, warm_start=warm)
    return (nodes, trimmed, *_rates_bad(segment, nodes, trimmed, rows, exempt))


def _rates_bad(segment: Segment, nodes: NodeConditions, trimmed: TrimmedNodes, rows: IntArray,
               exempt: BoolArray | None) -> tuple[FloatArray, BoolArray]:
    """The rates (4, n) of trimmed nodes and which are bad: a failed trim, a rate that is
    not finite, no track held, or the segment's end test (``exempt`` nodes excepted)."""
    rates = np.stack(segment.rates(trimmed, nodes, rows))
    bad = ~trimmed.converged | ~np.all(np.isfinite(rates), axis=0) | ~np.isfinite(trimmed.gs)
    stops = segment.stops(trimmed, rows)
    bad |= stops if exempt is None else stops & ~exempt
    return rates, bad


def _mass_only(segment: Segment, scenarios: Scenarios) -> bool:
    """Whether between Picard passes only the nodes' masses (and distances) move, nothing
    their conditions are made of: a climb's nodes are altitudes, level flight's distances
    at a fixed altitude, a level acceleration's (or deceleration's) speeds at a fixed
    altitude, with a wind that does not depend on the course. (The altitudes of an
    acceleration at a vertical speed or a dV/dt move.)"""
    level_speeds = (isinstance(segment, Accel) and not segment.by_dvdt
                    and not np.any(segment.vs))
    return (isinstance(segment, Climb | Level) or level_speeds) and _course_free(scenarios)


def _course_free(scenarios: Scenarios) -> bool:
    """Whether the scenarios' wind does not depend on the course (a wind along the course
    moves the nodes' conditions with their distances)."""
    return scenarios.wind_model is None or not scenarios.wind_model.needs_course


def _steps_altitudes(segment: Segment, scenarios: Scenarios) -> bool:
    """Whether a sweep's passes take the secant step on its altitudes
    (:mod:`perfbox.flight.altitude_secant`): an acceleration whose altitudes move between
    passes, where the wind does not depend on the course."""
    return (isinstance(segment, Accel) and not _mass_only(segment, scenarios)
            and _course_free(scenarios))


def _first_bad(bad: FloatArray, rows: IntArray, cols: IntArray, shape: tuple[int, int]
               ) -> IntArray:
    grid = np.zeros(shape, dtype=bool)
    grid[rows, cols] = bad
    return np.where(grid.any(axis=1), np.argmax(grid, axis=1), shape[1])


def _picard(segment: Segment, model: NodeModel, scenarios: Scenarios, idx: IntArray,
            s: FloatArray, y0: NodeStates, last: IntArray, euler: bool,
            on_event: BoolArray | None = None, guess: NodeStates | None = None,
            twist0: FloatArray | None = None, max_passes: int = MAX_PASSES,
            unknowns: FloatArray | None = None
            ) -> tuple[NodeStates, NodeConditions, TrimmedNodes, IntArray, BoolArray, int]:
    """Iterate the sweep of one segment to its Picard tolerance (or ``max_passes``).

    ``on_event`` (m,) marks the rows whose last node was placed on a located event;
    ``guess`` (m, K), the states of a sweep of the same nodes from a nearby start,
    seeds the masses (shifted to this start); ``twist0`` (m,), the twist each row
    starts with under a twist actuator limit (NaN: free); ``unknowns`` (3, n), the
    solved trim unknowns of such a sweep at the same n valid nodes, the first pass's
    Newton start.
    """
    m, k = s.shape
    valid = np.arange(k)[None, :] <= last[:, None]
    rows, cols = np.nonzero(valid)
    exempt = None if on_event is None else on_event[rows] & (cols == last[rows])
    y = NodeStates(*(np.repeat(a[:, None], k, axis=1) for a in (y0.t, y0.x, y0.mass, y0.h)))
    if isinstance(segment, Climb):
        y = replace(y, h=s.copy())
    elif isinstance(segment, Level):
        y = replace(y, x=s.copy())
    if guess is not None and guess.mass.shape == (m, k):
        y = replace(y, mass=guess.mass - guess.mass[:, :1] + y0.mass[:, None])
    start = np.stack((y0.t, y0.x, y0.mass, y0.h))
    done = np.zeros(m, dtype=bool)
    twist = flown = None
    warm = unknowns if unknowns is not None and unknowns.shape[-1] == rows.size else None
    nodes = trimmed = rates = bad = None
    # once some scenarios have converged, each pass trims the others' nodes only: their
    # conditions and trims are kept per pass, (positions, nodes, trims), and laid over the
    # last pass of every node once, at the end
    layers: list[tuple[IntArray, NodeConditions, TrimmedNodes]] = []
    f = np.zeros((4, m, k))
    reuse = _mass_only(segment, scenarios)
    # (a wind along the course moves the conditions with the distances: no prediction)
    predictable = _course_free(scenarios)
    limit = actuator.Limits.of(model.has_winglet, scenarios, idx, twist0)
    # a climb's (or idle descent's) next masses by the Newton step (mass_newton)
    steps = (_MassSteps.of(m, k, rows.size) if reuse and isinstance(segment, Climb)
             and hasattr(model, "mass_slopes") else None)
    # an acceleration's next states by the secant step on its altitudes (altitude_secant),
    # from its last numpy pass: the rates, altitudes, integrated nodes and twists flown
    secant = _steps_altitudes(segment, scenarios)
    before: tuple[FloatArray, FloatArray, BoolArray, FloatArray] | None = None
    strategic = model.has_winglet & (scenarios.strategy[idx] != FIXED_CODE)
    commanded = None
    first_moved = rho = None
    # a sweep's passes may run compiled, row by row, from the start (the strategies
    # choosing their twist in them)
    choosing = (compiled_climb.applies(segment, scenarios, limit is not None)
                or compiled_accel.applies(segment, scenarios, limit is not None)
                or compiled_level.applies(segment, scenarios, limit is not None))
    fast = choosing and hasattr(model, "compiled_trims")
    count = 0  # the passes run, the compiled ones included
    for passes in range(1, max_passes + 1):
        if fast and (passes > TWIST_PASS or (passes == 1 and choosing)
                     or not strategic[~done].any()):
            fast = False  # (once: a row handed back is flown by the numpy passes)
            if first_moved is None:
                first_moved = np.zeros(m)
            ran = _compiled_passes(segment, model, scenarios, idx, s, y, start, rows, cols,
                                   done, nodes, trimmed, layers, twist, warm, exempt,
                                   first_moved, rho, passes - 1, max_passes, euler,
                                   predictable)
            if ran is not None:
                before = None
                if steps is not None:
                    steps.recorded = False  # (the compiled passes ran on from them)
                ran_warm = ran.trimmed.attitude.warm_start  # type: ignore[union-attr]
                part_rates, part_bad = _rates_bad(
                    segment, ran.nodes, ran.trimmed, rows[ran.at],
                    None if exempt is None else exempt[ran.at])
                if nodes is None:  # the sweep's first passes: every node
                    nodes, trimmed, rates, bad = ran.nodes, ran.trimmed, part_rates, part_bad
                    flown = twist = trimmed.twist_deg
                    warm = np.array(ran_warm)
                else:
                    assert rates is not None and bad is not None and warm is not None
                    layers.append((ran.at, ran.nodes, ran.trimmed))
                    rates[:, ran.at] = part_rates
                    bad[ran.at] = part_bad
                    warm = _put(warm, ran_warm, ran.at)
                first = _first_bad(bad, rows, cols, (m, k))
                done[ran.rows[(ran.state == compiled_climb.CONVERGED)
                              | (ran.state == compiled_climb.EXHAUSTED)]] = True
                count = max(count, int(ran.passes.max()))
                rho = ran.rho
                if done.all():
                    break
        count = max(count, passes)
        sel = None if nodes is None else ~done[rows]
        whole = sel is None or sel.all()
        prior = None
        if reuse and nodes is not None and trimmed is not None:
            if layers:  # the nodes trimmed now are among those of the last pass
                at, last_nodes, last_trimmed = layers[-1]
                picked = np.flatnonzero(sel[at])
                prior = (last_nodes, last_trimmed, None if picked.size == at.size else picked)
            else:
                prior = (nodes, trimmed, None if whole else np.flatnonzero(sel))
        if steps is not None and warm is not None:
            warm = steps.start(warm, y.mass[rows, cols])
        if whole:
            nodes, trimmed, rates, bad = _pass(segment, model, scenarios, idx, s, y, rows, cols,
                                               twist, warm, passes == TWIST_PASS, exempt,
                                               prior)
            assert trimmed is not None
            flown = twist = trimmed.twist_deg
            warm = None if trimmed.attitude is None else trimmed.attitude.warm_start
            layers.clear()  # (older partial passes are behind this one)
            if steps is not None:
                steps = steps.record(model, nodes, trimmed, np.arange(rows.size), rows, cols)
        else:
            # a converged scenario is frozen: trim only the nodes of the others
            assert sel is not None and rates is not None and bad is not None
            at = np.flatnonzero(sel)
            part_nodes, part_trimmed, part_rates, part_bad = _pass(
                segment, model, scenarios, idx, s, y, rows[sel], cols[sel],
                None if twist is None else twist[sel], None if warm is None else warm[:, sel],
                passes == TWIST_PASS, None if exempt is None else exempt[sel], prior)
            layers.append((at, part_nodes, part_trimmed))
            rates[:, at] = part_rates
            bad[at] = part_bad
            if steps is not None:
                steps = steps.record(model, part_nodes, part_trimmed, at, rows[sel], cols[sel])
            flown = twist = _put(flown, part_trimmed.twist_deg, at)
            if warm is not None and part_trimmed.attitude is not None:
                warm = _put(warm, part_trimmed.attitude.warm_start, at)
            else:
                warm = None
        assert rates is not None and bad is not None
        first = _first_bad(bad, rows, cols, (m, k))
        # A node that stops the segment with a valid trim keeps its rates, so that its own
        # state (and so the stop decision) is integrated consistently; past it, nothing is.
        usable = np.all(np.isfinite(rates), axis=0)
        f[:, rows, cols] = np.where(usable, rates, 0.0)
        f[:, np.arange(k)[None, :] > first[:, None]] = 0.0
        new = _integrate(s, f, start, euler, isinstance(segment, Climb))
        good = np.zeros((m, k), dtype=bool)
        good[rows, cols] = usable
        used = valid & good & (np.arange(k)[None, :] <= first[:, None])
        moved = np.where(used, np.abs(new[2] - y.mass) / MASS_TOLERANCE_KG
                         + np.abs(new[3] - y.h) / ALTITUDE_TOLERANCE_M, 0.0).max(axis=1)
        if passes == 1:
            first_moved = moved.copy()
        elif passes == 2:
            # the contraction of the iteration, measured by its first two steps
            with np.errstate(divide="ignore", invalid="ignore"):
                rho = np.where(first_moved > 0.0, moved / first_moved, np.inf)
        steady = ~strategic  # whether the next pass flies this pass's twist
        if passes < TWIST_PASS:
            # the strategies have yet to choose (and a limit applies to their final choice)
            moved[strategic if limit is None else slice(None)] = np.inf
        elif limit is None:
            steady = np.ones(m, dtype=bool)
        else:
            if passes == TWIST_PASS:
                commanded = flown
            assert commanded is not None
            twist = limit.follow(commanded, new[0], rows, cols, last, (m, k))
            change = np.zeros((m, k))
            change[rows, cols] = np.abs(twist - flown)
            change = np.where(used, change, 0.0).max(axis=1)
            steady = change == 0.0
            moved = np.maximum(moved, change / TWIST_TOLERANCE_DEG)
        converged = moved <= 1.0
        if predictable and rho is not None:
            # or, the twist held, the next pass would move no node by more than the
            # tolerance (these masses are within rho / (1 - rho) times the change)
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                converged |= steady & ((moved <= PREDICTED_STOP) & (rho <= MAX_CONTRACTION)
                                       & (moved * rho / (1.0 - rho) <= 1.0))
        going = ~(converged | done)  # the rows that run another pass
        if steps is not None and going.any():
            # they start it from the Newton step's masses
            step = mass_newton.corrected(s, y.mass, new[2], np.where(used, steps.g, 0.0), euler)
            new[2] = np.where(going[:, None], step, new[2])
        if secant:
            # (a node whose twist changed between the passes has no secant in the altitude)
            held = np.full((m, k), np.nan)
            if flown is not None:
                held[rows, cols] = flown
            if before is not None and going.any():
                same = (held == before[3]) | (np.isnan(held) & np.isnan(before[3]))
                g = altitude_secant.slopes(f, before[0], y.h, before[1],
                                           used & before[2] & same)
                new = np.where(going[None, :, None],
                               altitude_secant.stepped(s, y.h, new, g, euler), new)
            before = (f.copy(), y.h.copy(), used, held)
        keep = done[:, None]
        y = NodeStates(*(np.where(keep, old, n) for old, n in
                         zip((y.t, y.x, y.mass, y.h), new, strict=True)))
        done |= converged
        if done.all():
            break
    assert nodes is not None and trimmed is not None and bad is not None
    if layers:
        nodes, trimmed = (_overlay(base, rows.size, [(a, layer[j]) for a, *layer in layers])
                          for j, base in enumerate((nodes, trimmed)))
    if commanded is not None:
        trimmed = replace(trimmed, twist_limited=np.abs(trimmed.twist_deg - commanded)
                          > actuator.HELD_TOLERANCE_DEG)
    return y, nodes, trimmed, first, bad, count


@dataclass
class _MassSteps:
    """What a climb's numpy passes keep for the Newton step on the masses
    (:mod:`perfbox.flight.mass_newton`): each node's G = ∂F/∂m [1/m] (m, K), and over the
    flat valid nodes the unknowns' derivatives in the mass [rad/kg] (3, n) and the masses
    they were trimmed at [kg]."""

    g: FloatArray
    dx_dm: FloatArray
    mass_at: FloatArray
    recorded: bool = False

    @classmethod
    def of(cls, m: int, k: int, n: int) -> _MassSteps:
        return cls(g=np.zeros((m, k)), dx_dm=np.zeros((3, n)), mass_at=np.zeros(n))

    def record(self, model: NodeModel, nodes: NodeConditions, trimmed: TrimmedNodes,
               at: IntArray, rows: IntArray, cols: IntArray) -> _MassSteps | None:
        """The derivatives at the trimmed nodes ``at`` (flat; at ``rows``, ``cols``) of a
        pass; None (Picard steps from now on) where the model gives none."""
        slope = model.mass_slopes(trimmed)  # type: ignore[attr-defined]
        if slope is None:
            return None
        c = nodes.condition
        ratio = atm.rate_ratio_unchecked(c.altitude, c.isa_dev)
        g = mass_newton.fuel_slope(slope[2], trimmed.gamma, c.tas, ratio, trimmed.fuel_flow)
        self.g[rows, cols] = np.where(np.isfinite(g), g, 0.0)
        self.dx_dm[:, at] = np.where(np.isfinite(slope), slope, 0.0)
        self.mass_at[at] = c.mass
        self.recorded = True
        return self

    def start(self, warm: FloatArray, mass: FloatArray) -> FloatArray:
        """The next pass's Newton starts (3, n): the last pass's unknowns ``warm`` moved
        along their derivatives to the nodes' masses ``mass`` [kg]."""
        if not self.recorded or warm.shape != self.dx_dm.shape:
            return warm
        return warm + self.dx_dm * (mass - self.mass_at)


def _compiled_passes(segment: Segment, model: NodeModel, scenarios: Scenarios, idx: IntArray,
                     s: FloatArray, y: NodeStates, start: FloatArray, rows: IntArray,
                     cols: IntArray, done: BoolArray, nodes: NodeConditions | None,
                     trimmed: TrimmedNodes | None,
                     layers: list[tuple[IntArray, NodeConditions, TrimmedNodes]],
                     twist: FloatArray | None, warm: FloatArray | None,
                     exempt: BoolArray | None, first_moved: FloatArray,
                     rho: FloatArray | None, passes: int, max_passes: int, euler: bool,
                     predictable: bool) -> compiled_climb.Passes | None:
    """The passes of a sweep's unconverged rows compiled: a climb's or an idle descent's
    (:mod:`perfbox.flight.compiled_climb`), an acceleration's
    (:mod:`perfbox.flight.compiled_accel`), level flight's or a given path's
    (:mod:`perfbox.flight.compiled_level`), after ``passes`` numpy passes (0: from the
    start, the rows' nodes at the start's masses, from ``warm``, the given Newton starts,
    or the trims' own; the strategies then choose their twist in them); None where they do
    not apply (the rows then go on in numpy passes). ``first_moved`` and ``y`` are
    updated in place; the result's ``rho`` is the contraction of every row."""
    at = np.flatnonzero(~done[rows])
    mass, distance = y.mass[rows[at], cols[at]], y.x[rows[at], cols[at]]
    rules = compiled_climb.Rules(
        mass_tolerance_kg=MASS_TOLERANCE_KG, altitude_tolerance_m=ALTITUDE_TOLERANCE_M,
        predicted_stop=PREDICTED_STOP, max_contraction=MAX_CONTRACTION,
        predictable=predictable, max_passes=max_passes, euler=euler, twist_pass=TWIST_PASS,
        altitude_secant=_steps_altitudes(segment, scenarios))
    rho_all = np.full(s.shape[0], np.nan) if rho is None else np.array(rho, dtype=float)
    twist_at = (np.full(at.size, model.reference_twist_deg) if twist is None else twist[at])
    if isinstance(segment, Accel):  # its nodes' conditions move with their altitudes
        if (nodes is not None and warm is None) or np.count_nonzero(
                ~done) > compiled_accel.MAX_ROWS:
            return None
        law = segment.law(rows[at])
        cut = rows[at], cols[at]
        trims_accel = model.compiled_accel(  # type: ignore[attr-defined]
            node_conditions(segment, scenarios, idx[rows[at]], rows[at], s[cut],
                            NodeStates(*(a[cut] for a in (y.t, y.x, y.mass, y.h)))),
            law, twist_deg=twist_at,
            warm_start=np.full((3, at.size), np.nan) if warm is None else warm[:, at],
            scenarios=scenarios if passes < TWIST_PASS else None)
        if trims_accel is None:
            return None

        def finish(states: NodeStates, twist_deg: FloatArray, *solved: Any
                   ) -> tuple[NodeConditions, TrimmedNodes]:
            final = node_conditions(segment, scenarios, idx[rows[at]], rows[at], s[cut],
                                    states)
            return final, model.accel_trimmed(  # type: ignore[attr-defined]
                final, law, twist_deg, *solved)

        return compiled_accel.run(segment, trims_accel, rows, at, np.flatnonzero(~done), idx,
                                  s, y, start, exempt, first_moved, rho_all, passes, rules,
                                  scenarios, finish)
    assert isinstance(segment, Climb | Level)
    level = type(segment).compiled_end in compiled_level.END_TESTS  # level flight, a path
    if level and (s.shape[1] < 2 or np.count_nonzero(~done) > compiled_level.MAX_ROWS):
        return None  # (numpy's vectorised passes are as fast)
    if isinstance(segment, Level):  # (its nodes' distances are the grid's, as in _pass)
        distance = s[rows[at], cols[at]]
    if nodes is None or trimmed is None:
        current = node_conditions(segment, scenarios, idx[rows], rows, s[rows, cols],
                                  NodeStates(*(a[rows, cols] for a in (y.t, y.x, y.mass, y.h))))
        start_x = np.full((3, at.size), np.nan) if warm is None else warm
    else:
        if layers:  # the rows' nodes were all trimmed in the last (partial) pass
            last_at, last_nodes, last_trimmed = layers[-1]
            picked: IntArray | None = np.searchsorted(last_at, at)
        else:
            last_nodes, last_trimmed, picked = nodes, trimmed, at
        if picked is not None and picked.size == last_trimmed.twist_deg.size:
            picked = None
        inputs = last_trimmed.inputs
        if inputs is not None and picked is not None:
            inputs = inputs.take(picked)
        current = last_nodes.with_mass(mass, distance, picked, inputs)
        if warm is None:
            return None
        start_x = warm[:, at]
    trims = model.compiled_trims(  # type: ignore[attr-defined]
        current, segment.law(rows[at]), twist_deg=twist_at, warm_start=start_x,
        scenarios=scenarios if passes < TWIST_PASS else None)
    if trims is None:
        return None
    if level:
        engine = model.compiled_level()  # type: ignore[attr-defined]
        if engine is None:
            return None
        return compiled_level.run(
            segment, trims, engine, current, rows, at, np.flatnonzero(~done), s, y, start,
            exempt, first_moved, rho_all, passes, rules,
            model.compiled_trimmed)  # type: ignore[attr-defined]
    return compiled_climb.run(
        segment, trims, current, rows, at, np.flatnonzero(~done), s, y, start, exempt,
        first_moved, rho_all, passes, rules,
        model.compiled_trimmed)  # type: ignore[attr-defined]


def per_node(fn: Any, n: int, first: Any, *others: Any) -> Any:
    """``fn`` applied to the per-node arrays of a pass's (frozen) containers, field by field.

    A per-node array is one whose last axis runs over the ``n`` nodes; what is not (a
    scalar, an enum, None) is kept from ``first``.
    """
    if first is not None and any(o is None for o in others):
        return None  # what one side lacks (a reusable part) is dropped, not mixed
    if isinstance(first, np.ndarray):
        return fn(first, *others) if first.ndim and first.shape[-1] == n else first
    kind = type(first)
    names = _FIELDS.get(kind)
    if names is None:
        names = _FIELDS[kind] = (tuple(f.name for f in fields(first) if f.init)
                                 if is_dataclass(first) and not isinstance(first, type) else ())
    if not names:
        return first
    return replace(first, **{name: per_node(fn, n, getattr(first, name),
                                            *(getattr(o, name) for o in others))
                             for name in names})


_FIELDS: dict[type, tuple[str, ...]] = {}
"""The init fields of each dataclass :func:`per_node` has met (none for other types)."""


def _put(whole: Any, part: Any, at: IntArray) -> Any:
    """A copy of the per-node array ``whole`` with the nodes ``at`` (last axis) set to
    ``part`` (None where either is None)."""
    if whole is None or part is None:
        return None
    out = np.array(whole, dtype=np.result_type(whole, part))
    out[..., at] = part
    return out


def _overlay(base: Any, n: int, layers: list[tuple[IntArray, Any]]) -> Any:
    """``base`` (a pass's containers over all ``n`` nodes) with each layer's nodes ``at``
    (along the last axis) replaced by its values, layer after layer, field by field."""
    def put(o: FloatArray, *parts: FloatArray) -> FloatArray:
        out = np.array(o, dtype=np.result_type(o, *parts))
        for (at, _), part in zip(layers, parts, strict=True):
            out[..., at] = part
        return out
    return per_node(put, n, base, *(layer for _, layer in layers))


def _trim_at(segment: Climb, model: NodeModel, scenarios: Scenarios, idx: IntArray,
             base: NodeStates, rates: FloatArray, h: FloatArray, euler: bool,
             held: tuple[actuator.Limits, FloatArray] | None = None) -> TrimmedNodes:
    """The trim at altitude ``h`` above node ``base`` (rates ``rates`` per metre there), at the
    mass the segment's quadrature gives it: Euler from ``base``, or the trapezoidal rule with
    the rate at ``h`` itself (one fixed-point step on the mass). ``held``: the twist actuator
    limits of the rows and their twist at ``base`` [deg], which the strategies' choice at
    ``h`` is followed from."""
    r = np.arange(idx.size)
    dh = h - base.h

    def trim(mass: FloatArray) -> TrimmedNodes:
        at = NodeStates(t=base.t + rates[0] * dh, x=base.x + rates[1] * dh, mass=mass, h=h)
        nodes = node_conditions(segment, scenarios, idx, r, h, at)
        law = segment.law(r)
        trimmed = model.trim_nodes(nodes, law, scenarios=scenarios, twist_deg=None,
                                   choose_twist=True, warm_start=None)
        if held is None:
            return trimmed
        limits, twist_base = held
        twist = limits.step(twist_base, trimmed.twist_deg, rates[0] * dh)
        if np.array_equal(twist, trimmed.twist_deg):
            return trimmed
        warm = None if trimmed.attitude is None else trimmed.attitude.warm_start
        return model.trim_nodes(nodes, law, scenarios=scenarios, twist_deg=twist,
                                choose_twist=False, warm_start=warm)

    trimmed = trim(base.mass + rates[2] * dh)
    if euler:
        return trimmed
    # the climb's own second-order step (see _integrate) to the trial node
    f = np.stack((np.stack((rates[0], 1.0 / trimmed.roc_p)),
                  np.stack((rates[1], trimmed.gs / trimmed.roc_p)),
                  np.stack((rates[2], -trimmed.fuel_flow / trimmed.roc_p)),
                  np.ones((2, idx.size))))  # (4, 2, m): the two nodes
    f = np.moveaxis(f, 2, 1)  # (4, m, 2)
    step = _integrate(np.stack((base.h, h), axis=1), f, np.zeros((4, idx.size)), False, True)
    dm = np.where(np.isfinite(step[2, :, 1]), step[2, :, 1], rates[2] * dh)
    return trim(base.mass + dm)


def _take(container: Any, keep: BoolArray) -> Any:
    """The entries ``keep`` (along the last axis) of a pass's arrays, field by field."""
    return per_node(lambda a: a[..., keep], keep.size, container)


def _locate_ceiling(segment: Climb, model: NodeModel, scenarios: Scenarios, idx: IntArray,
                    s: FloatArray, y: NodeStates, rates: FloatArray, k: IntArray,
                    roc: FloatArray, euler: bool,
                    held: tuple[actuator.Limits, FloatArray] | None = None) -> FloatArray:
    """Altitude where the rate of climb equals the residual rate, between nodes k-1 and k
    (``held``: see :func:`_trim_at`)."""
    r = np.arange(idx.size)
    lo, hi = s[r, k - 1], s[r, k]
    f_lo = roc[0] - segment.residual_roc
    f_hi = np.where(np.isfinite(roc[1]), roc[1] - segment.residual_roc, -np.inf)
    base = NodeStates(*(a[r, k - 1] for a in (y.t, y.x, y.mass, y.h)))
    for _ in range(40):
        if np.all(hi - lo <= EVENT_TOLERANCE_M):
            break
        secant = lo - f_lo * (hi - lo) / (f_hi - f_lo)
        ok = np.isfinite(secant) & (secant > lo) & (secant < hi)
        h = np.where(ok, secant, 0.5 * (lo + hi))
        # keep the brackets shrinking: bisect when the secant hugs an end
        h = np.where((h - lo < 0.05 * (hi - lo)) | (hi - h < 0.05 * (hi - lo)),
                     0.5 * (lo + hi), h)
        trimmed = _trim_at(segment, model, scenarios, idx, base, rates, h, euler, held)
        fh = np.where(trimmed.converged, trimmed.roc_p - segment.residual_roc, -np.inf)
        above = fh >= 0.0
        lo, f_lo = np.where(above, h, lo), np.where(above, fh, f_lo)
        hi, f_hi = np.where(above, hi, h), np.where(above, f_hi, fh)
    return np.where(np.isfinite(f_hi) & (f_lo - f_hi > 0),
                    lo - f_lo * (hi - lo) / (f_hi - f_lo), lo)


def _describe(segment: Segment, nodes: NodeConditions, trimmed: TrimmedNodes,
              j: int, stops: bool) -> str:
    c = nodes.condition
    where = (f"at {c.altitude[j] / FT:.0f} ft, {c.cas[j] / KT:.1f} KCAS, Mach {c.mach[j]:.3f}, "
             f"mass {c.mass[j]:.0f} kg, {nodes.distance[j] / 1000.0:.3f} km")
    if not trimmed.converged[j] or not stops:
        what = "outside the model's data" if not trimmed.in_model[j] else "no trim"
        if trimmed.converged[j] and not np.isfinite(trimmed.gs[j]):
            what = "ground speed not positive: the crosswind is at least the airspeed"
        return f"{segment.label}: {what} {where}"
    reason = getattr(segment, "stop_reason", None)
    if reason is not None:
        return f"{segment.label}: {reason} {where}"
    if isinstance(segment, Climb):
        return f"{segment.label}: rate of climb below the residual rate {where}"
    if isinstance(segment, Level):
        return f"{segment.label}: level flight needs more thrust than the MCR rating {where}"
    return f"{segment.label}: cannot accelerate at the climb rating {where}"


def sweep(segment: Segment, model: NodeModel, scenarios: Scenarios, idx: IntArray,
          start: NodeStates, s0: FloatArray, *, integrator: Integrator,
          guess: NodeStates | None = None, twist0: FloatArray | None = None,
          max_passes: int | None = None, unknowns: FloatArray | None = None,
          grid: FloatArray | None = None) -> SweptSegment:
    """Fly ``segment`` for the scenarios ``idx`` from ``start`` (s0: the variable there);
    ``guess``: the node states of an earlier sweep of the same nodes (a warm start);
    ``twist0``: the twist each scenario starts with under a twist actuator limit (NaN:
    free); ``max_passes``: the most Picard passes (None: :data:`MAX_PASSES`; fewer give
    an estimate, not converged to the tolerance); ``unknowns``: that earlier sweep's
    solved trim unknowns at the same valid nodes (the first pass's Newton start);
    ``grid``: the segment's nodes ``segment.grid(s0, start.x)`` where the caller has
    them."""
    most = MAX_PASSES if max_passes is None else max_passes
    euler = Integrator(integrator) is Integrator.EULER
    s = segment.grid(s0, start.x) if grid is None else grid
    m = idx.size
    last = (np.diff(s, axis=1) > 0.0).sum(axis=1) if s.shape[1] > 1 else np.zeros(m, np.intp)
    y, nodes, trimmed, first, bad, passes = _picard(segment, model, scenarios, idx, s, start,
                                                    last, euler, guess=guess, twist0=twist0,
                                                    max_passes=most, unknowns=unknowns)
    stopped = np.full(m, "", dtype=object)
    reason = np.full(m, "", dtype=object)
    hit = np.flatnonzero(first <= last)
    if hit.size:
        offset = np.cumsum(last + 1) - (last + 1)  # flat position of each row's node 0
        stops = segment.stops(trimmed, _rows(last))
        s = s.copy()
        for r in hit:
            j = int(offset[r] + first[r])
            is_stop = bool(stops[j] & trimmed.converged[j] & np.isfinite(trimmed.gs[j]))
            ceiling = getattr(segment, "ceiling", not isinstance(segment, Level))
            stopped[r] = "ceiling" if is_stop and ceiling else "failed"
            reason[r] = _describe(segment, nodes, trimmed, j, is_stop)
        cut = hit[(first[hit] >= 1)]
        climb_cut = np.array([r for r in cut if isinstance(segment, Climb)
                              and stopped[r] == "ceiling"], dtype=np.intp)
        if climb_cut.size:
            assert isinstance(segment, Climb)
            k = first[climb_cut]
            jprev = offset[climb_cut] + k - 1
            jbad = offset[climb_cut] + k
            roc = np.stack((trimmed.roc_p[jprev], np.where(trimmed.converged[jbad],
                                                           trimmed.roc_p[jbad], np.nan)))
            rates = np.stack(segment.rates(trimmed, nodes, _rows(last)))[:, jprev][:3]
            sub = replace(segment, speed=segment.speed[climb_cut], end=segment.end[climb_cut])
            limits = actuator.Limits.of(model.has_winglet, scenarios, idx[climb_cut], None)
            held = None if limits is None else (limits, trimmed.twist_deg[jprev])
            h_cut = _locate_ceiling(sub, model, scenarios, idx[climb_cut], s[climb_cut],
                                    NodeStates(*(a[climb_cut] for a in (y.t, y.x, y.mass, y.h))),
                                    rates, k, roc, euler, held)
            for r, kk, h in zip(climb_cut, k, h_cut, strict=True):
                s[r, kk:] = h
        for r in cut:
            if r not in climb_cut:
                s[r, first[r]:] = s[r, first[r] - 1]
        last = np.where(first <= last, np.where(np.isin(np.arange(m), climb_cut), first,
                                                np.maximum(first - 1, 0)), last)
        on_event = np.isin(np.arange(m), climb_cut)
        y, nodes, trimmed, first2, _, more = _picard(segment, model, scenarios, idx, s, start,
                                                     last, euler, on_event, twist0=twist0,
                                                     max_passes=most)
        passes = max(passes, more)
        again = (first2 <= last) & (stopped == "")
        for r in np.flatnonzero(again):
            stopped[r], reason[r] = "failed", f"{segment.label}: no trim after the cut"
    # what the node model made for a later pass of these nodes serves no one after the
    # sweep: dropped, it is neither held nor carried through the cuts and reorderings
    return SweptSegment(segment=segment, idx=idx, s=s, y=y, last=last, rows=_rows(last),
                        cols=_cols(last), nodes=nodes, trimmed=replace(trimmed, inputs=None),
                        stopped=stopped, reason=reason, passes=passes)


def _rows(last: IntArray) -> IntArray:
    return np.repeat(np.arange(last.size), last + 1)


def _cols(last: IntArray) -> IntArray:
    """0 … last[r] for every row r in turn (the columns of :func:`_rows`)."""
    counts = np.asarray(last, dtype=np.intp) + 1
    starts = np.cumsum(counts) - counts
    return np.arange(int(counts.sum()), dtype=np.intp) - np.repeat(starts, counts)
