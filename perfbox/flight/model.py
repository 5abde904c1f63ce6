"""Node models: what trims the nodes of a segment sweep.

:class:`NodeModel` is the one call shape a flight needs; :class:`TrimModel`
implements it with perfbox's trim (:mod:`perfbox.trim.assembly`) and the
winglet optimiser (:mod:`perfbox.trim.twist`); the aero-propulsive database
(:class:`perfbox.apdb.APDB`) implements it from its lookups.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

from perfbox.aircraft.aero import AeroModel
from perfbox.aircraft.engine import EngineModel
from perfbox.aircraft.winglet.correction import WingletFit
from perfbox.flight import mass_newton
from perfbox.flight.state import (
    Attitude,
    NodeConditions,
    Scenarios,
    TrimmedNodes,
    ground_speed,
)
from perfbox.trim import kernel, twist_kernel
from perfbox.trim import twist as strat
from perfbox.trim.assembly import (
    SpeedLaw,
    TrimCondition,
    TrimKind,
    TrimSolution,
    assemble,
    solution,
    solve_trim,
)
from perfbox.trim.balance import TOLERANCE, Problem, TrimInputs, Unknown

if TYPE_CHECKING:
    from perfbox.aircraft.model import Aircraft

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

OBJECTIVE_KIND = {TrimKind.RATED: "climb", TrimKind.ACCEL_VS: "accel",
                  TrimKind.ACCEL_DVDT: "accel", TrimKind.LEVEL: "level",
                  TrimKind.PATH: "level", TrimKind.PATH_SPEEDBRAKE: "level"}
"""The strategy objective (:func:`perfbox.trim.twist.objective`) of each trim kind (an idle
descent, RATED at IDLE, has its own: ``"descent"``)."""
DESCENT_STRATEGIES = {"descent": (strat.Strategy.MAX_DISTANCE,),
                      "path": (strat.Strategy.MIN_FUEL, strat.Strategy.MIN_COST)}
"""The strategies that choose a twist in descent: the longest glide on an idle path; the
least fuel (and cost: the time is set by the path's speed) on a given path."""


class NodeModel(Protocol):
    """Trims a batch of nodes of a flight.

    Attributes
    ----------
    has_winglet : bool
        Whether the strategies can choose a twist.
    reference_twist_deg : float
        The twist the ``fixed`` strategy flies [deg].
    altitude_nodes : tuple of float
        Pressure altitudes [m] where the model's data change slope (its tables'
        altitude nodes): a climb puts a node on each, so that no kink of the data
        falls inside a step.
    """

    has_winglet: bool
    reference_twist_deg: float
    altitude_nodes: tuple[float, ...]

    def trim_nodes(self, nodes: NodeConditions, law: SpeedLaw, *, scenarios: Scenarios,
                   twist_deg: FloatArray | None, choose_twist: bool,
                   warm_start: FloatArray | None) -> TrimmedNodes:
        """Trim ``nodes`` under ``law``.

        Parameters
        ----------
        nodes : NodeConditions
        law : SpeedLaw
            Kind of trim and its speed schedule / vertical speed / dV/dt per node.
        scenarios : Scenarios
            The batch's inputs (strategies, cost indices).
        twist_deg : ndarray, optional
            Twist of each node [deg]; the reference twist when None.
        choose_twist : bool
            Whether each node's strategy chooses the twist (starting from ``twist_deg``).
        warm_start : ndarray, shape (3, n), optional
            Starting unknowns (NaN where none), e.g. the previous Picard pass.
        """
        ...


@dataclass(frozen=True)
class Reuse:
    """What :class:`TrimModel` made at a pass that a later pass of the same nodes at other
    masses reuses (:attr:`TrimmedNodes.inputs`): the assembled trim inputs (without the
    twist) and, when a twist was flown, the winglet correction's terms at the nodes'
    Mach and that twist."""

    inputs: TrimInputs
    twist_deg: FloatArray | None = None
    twist_terms: Any = None

    def take(self, idx: npt.NDArray[np.intp]) -> Reuse:
        """The nodes ``idx``."""
        return Reuse(self.inputs.take(idx),
                     None if self.twist_deg is None else self.twist_deg[idx],
                     None if self.twist_terms is None else self.twist_terms.take(idx))

    def with_mass(self, mass: FloatArray) -> Reuse:
        """The same at other masses [kg] (nothing else depends on them)."""
        return replace(self, inputs=replace(self.inputs, mass=mass))

    def same_twist(self, twist: FloatArray) -> bool:
        """Whether the winglet terms were made for exactly this twist."""
        return (self.twist_terms is not None and self.twist_deg is not None
                and self.twist_deg.shape == twist.shape and np.array_equal(self.twist_deg, twist))


class TrimModel:
    """The trim model of an aircraft as a :class:`NodeModel`."""

    def __init__(self, aircraft: Aircraft) -> None:
        self.aircraft = aircraft
        self.has_winglet = aircraft.aero.winglet is not None
        self.reference_twist_deg = strat.reference_twist_deg(aircraft)
        grids = [table.grid("altitude") for table in aircraft.engine.tables.values()
                 if "altitude" in table.axes]
        self.altitude_nodes = tuple(float(h) for h in np.unique(np.concatenate(grids))
                                    ) if grids else ()

    def trim_nodes(self, nodes: NodeConditions, law: SpeedLaw, *, scenarios: Scenarios,
                   twist_deg: FloatArray | None, choose_twist: bool,
                   warm_start: FloatArray | None) -> TrimmedNodes:
        ac = self.aircraft
        n = nodes.size
        ref = self.reference_twist_deg
        twist = np.full(n, ref) if twist_deg is None else np.asarray(twist_deg, dtype=float)
        # at the reference twist the winglet correction is exactly zero: skip it
        use_twist = self._flies_twist(twist)
        c = nodes.condition
        # a later Picard pass of a climb or level flight only moves the masses: the sweep
        # hands back what this model made then (see NodeConditions.with_mass)
        reuse = nodes.assembled
        if not isinstance(reuse, Reuse) or reuse.inputs.size != n:
            reuse = None
        base = assemble(ac, c, law) if reuse is None else reuse.inputs
        terms = None
        if use_twist:
            terms = (reuse.twist_terms if reuse is not None and reuse.same_twist(twist)
                     else self._twist_terms(c.mach, twist))
        inputs = base.with_twist(twist if use_twist else None)
        sol = solve_trim(ac, inputs, x0=warm_start, twist_terms=terms)
        codes = scenarios.strategy[nodes.scenario]
        choose = np.flatnonzero(codes != strat.FIXED_CODE)
        kind = OBJECTIVE_KIND[law.kind]
        phase = None
        if law.kind is TrimKind.RATED and law.rating == "IDLE":
            kind = phase = "descent"
        elif law.kind in (TrimKind.PATH, TrimKind.PATH_SPEEDBRAKE):
            phase = "path"
        elif law.rating == "IDLE":
            choose = choose[:0]  # an idle deceleration has no strategy objective
        if phase is not None:
            allowed = [strat.CODES[k] for k in DESCENT_STRATEGIES[phase]]
            choose = choose[np.isin(codes[choose], allowed)]
        if choose_twist and self.has_winglet and choose.size:
            gs = ground_speed(c.tas, sol.gamma, nodes.wind)
            best = strat.optimise_twist(
                ac, sol, choose, kind=kind, strategy=codes[choose],
                cost_index_kg_min=scenarios.cost_index_kg_min[nodes.scenario[choose]],
                ground_speed=gs[choose])
            twist = twist.copy()
            twist[choose] = best
            terms = self._twist_terms(c.mach, twist)
            sol = solve_trim(ac, inputs.with_twist(twist), x0=sol.unknowns, twist_terms=terms)
        sol, speedbrake, below = _idle_path(ac, c, law, inputs, sol, twist, use_twist)
        return _trimmed(nodes, sol, twist, speedbrake, below, Reuse(
            base, None if terms is None else twist, terms))

    def compiled_trims(self, nodes: NodeConditions, law: SpeedLaw, *, twist_deg: FloatArray,
                       warm_start: FloatArray, scenarios: Scenarios | None = None
                       ) -> CompiledTrims | None:
        """The trims of ``nodes`` (at the twist ``twist_deg`` [deg], from the unknowns
        ``warm_start`` (3, n), NaN where none) as the compiled trim solver reads them, for
        passes that move only the nodes' masses; None where that solver does not solve
        them (the numpy kernel, a model or law it does not cover).

        A climb's law (at a rating, γ unknown: its fuel flow is the rating's), level
        flight's and a given path's (the thrust unknown: its fuel flow that of the thrust,
        found in each pass) are offered: a new mass changes nothing of a node but the
        weight and the inertia terms of its trim equations
        (:func:`perfbox.trim.kernel.point_inputs`).
        The inputs are those an earlier pass assembled (``nodes.assembled``), or
        assembled now. With ``scenarios``, the nodes whose strategy chooses a twist in
        this law (as :meth:`trim_nodes` chooses) get the compiled search's inputs
        (:attr:`CompiledTrims.search`), for the compiled passes to choose it.
        """
        if law.kind not in (TrimKind.RATED, TrimKind.LEVEL, TrimKind.PATH):
            return None
        reuse = nodes.assembled
        if not isinstance(reuse, Reuse) or reuse.inputs.size != nodes.size:
            reuse = Reuse(assemble(self.aircraft, nodes.condition, law))
        unknown = reuse.inputs.unknown
        rated = law.kind is TrimKind.RATED
        if (rated and (reuse.inputs.fuel_flow is None or unknown is not Unknown.GAMMA)) or (
                not rated and unknown is not Unknown.THRUST):
            return None
        twist = np.asarray(twist_deg, dtype=float)
        use_twist = self._flies_twist(twist)
        terms = None
        if use_twist:
            terms = (reuse.twist_terms if reuse.same_twist(twist)
                     else self._twist_terms(nodes.condition.mach, twist))
        inputs = reuse.inputs.with_twist(twist if use_twist else None)
        problem = Problem(self.aircraft, inputs, terms)
        if not kernel.applies(problem):
            return None
        start = problem.start(warm_start)  # (as solve_trim starts)
        search = None
        if scenarios is not None:
            search = self._search(nodes, law, scenarios)
            if search is False:
                return None
        return CompiledTrims(
            prepared=kernel.prepare(problem, problem.max_step(), tol=TOLERANCE),
            inputs=inputs, reuse=Reuse(reuse.inputs, None if terms is None else twist, terms),
            twist_deg=twist, inertia=problem.inertia is not None,
            start=np.ascontiguousarray(start),
            search=search if isinstance(search, TwistSearch) else None)

    def compiled_level(self) -> tuple[Any, ...] | None:
        """The engine count and the engine's level-flight lookups as the compiled passes of
        level flight read them (:meth:`perfbox.aircraft.engine.EngineModel.compiled_level`);
        None for an engine model without them."""
        level = getattr(self.aircraft.engine, "compiled_level", None)
        tables = None if level is None else level()
        return None if tables is None else (float(self.aircraft.engine_spec.count), *tables)

    def _search(self, nodes: NodeConditions, law: SpeedLaw, scenarios: Scenarios
                ) -> TwistSearch | bool:
        """The compiled twist search's inputs for the nodes that choose a twist in a climb's
        law, an idle descent's (the longest glide) or an acceleration's at a vertical
        speed, as :meth:`trim_nodes` chooses (an idle deceleration has no objective); True
        where none chooses, False where the compiled search does not cover them."""
        codes = scenarios.strategy[nodes.scenario]
        kind = OBJECTIVE_KIND[law.kind]
        chooses = self.has_winglet & (codes != strat.FIXED_CODE)
        if law.rating == "IDLE":
            if law.kind is not TrimKind.RATED:
                return True
            kind = "descent"
            allowed = [strat.CODES[k] for k in DESCENT_STRATEGIES["descent"]]
            chooses &= np.isin(codes, allowed)
        elif law.kind is TrimKind.PATH:
            chooses &= np.isin(codes, [strat.CODES[k] for k in DESCENT_STRATEGIES["path"]])
        if not chooses.any():
            return True
        ac = self.aircraft
        fit = ac.aero.winglet
        if not (isinstance(fit, WingletFit) and isinstance(ac.aero, AeroModel)) or (
                nodes.condition.config is not None):  # (the compiled search is clean's)
            return False
        lo, hi = ac.aero.twist_range_deg
        horner, n_twist, p_alpha, mach_lo, mach_hi = fit.compiled_terms()
        twist_lo, twist_hi = fit.twist_range_deg
        # level flight's candidates find the fuel flow of their thrust in the engine tables
        level = kind == "level"
        if level and not isinstance(ac.engine, EngineModel):
            return False
        return TwistSearch(
            chooses=chooses, code=codes.astype(float),
            cost_index_kg_s=np.asarray(scenarios.cost_index_kg_min[nodes.scenario],
                                       dtype=float) / 60.0,
            constants=(horner, n_twist, p_alpha, mach_lo, mach_hi, float(fit.twist_ref_deg),
                       float(twist_lo), float(twist_hi),
                       np.ascontiguousarray(np.linspace(lo, hi, strat.GRID_POINTS)),
                       np.array(strat.REFINE_STENCILS_DEG, dtype=float),
                       twist_kernel.KINDS[kind], float(fit.alpha_range_deg[0]),
                       float(fit.alpha_range_deg[1])),
            engine=(twist_kernel._Engine.of(ac) if level else twist_kernel._Engine.empty()
                    ).arrays())

    def compiled_accel(self, nodes: NodeConditions, law: SpeedLaw, *, twist_deg: FloatArray,
                       warm_start: FloatArray, scenarios: Scenarios | None = None
                       ) -> AccelTrims | None:
        """What the compiled passes of an acceleration at a vertical speed
        (:mod:`perfbox.flight.compiled_accel`) read to trim ``nodes`` at the twist
        ``twist_deg`` [deg] from the unknowns ``warm_start`` (3, n; NaN where none); None
        where they do not cover them (the numpy kernel, a configuration, an engine or
        winglet model without compiled lookups). With ``scenarios``, the nodes whose
        strategy chooses a twist get the compiled search's inputs, as
        :meth:`compiled_trims`."""
        ac = self.aircraft
        rating = getattr(ac.engine, "compiled_rating", None)
        if (law.kind is not TrimKind.ACCEL_VS or law.n1_pct is not None or rating is None
                or nodes.condition.config is not None):
            return None
        found = rating(law.rating)
        twist = np.asarray(twist_deg, dtype=float)
        use_twist = self._flies_twist(twist)
        winglet = ac.aero.winglet
        if found is None or (use_twist and not hasattr(winglet, "compiled_terms")):
            return None
        reuse = nodes.assembled
        base = (reuse.inputs if isinstance(reuse, Reuse) and reuse.inputs.size == nodes.size
                else assemble(ac, nodes.condition, law))
        terms = self._twist_terms(nodes.condition.mach, twist) if use_twist else None
        problem = Problem(ac, base.with_twist(twist if use_twist else None), terms)
        if base.config is not None or not kernel.applies(problem):
            return None
        start = problem.start(warm_start)  # (as solve_trim starts)
        offset = np.zeros(nodes.size)
        terms_of: tuple[FloatArray, int, int, float, float] = (np.zeros((1, 1)), 1, 0, 0.0,
                                                                1.0)
        if use_twist:
            lo, hi = winglet.twist_range_deg
            offset = np.clip(twist, lo, hi) - winglet.twist_ref_deg  # (the "clip" policy)
            terms_of = winglet.compiled_terms()
        search = None
        if scenarios is not None:
            search = self._search(nodes, law, scenarios)
            if search is False:
                return None
            if isinstance(search, TwistSearch):
                terms_of = winglet.compiled_terms()
        af = ac.airframe
        return AccelTrims(prepared=kernel.prepare(problem, problem.max_step(), tol=TOLERANCE),
                          rating=found[0], pair=found[1], s_ref_m2=float(af.s_ref_m2),
                          mac_m=float(af.mac_m), engines=int(ac.engine_spec.count),
                          twist=use_twist, winglet=terms_of, offset_deg=offset,
                          twist_deg=twist, start=np.ascontiguousarray(start),
                          search=search if isinstance(search, TwistSearch) else None)

    def accel_trimmed(self, nodes: NodeConditions, law: SpeedLaw, twist_deg: FloatArray,
                      x: FloatArray, residual: FloatArray, converged: BoolArray,
                      iterations: npt.NDArray[np.int_], in_range: BoolArray) -> TrimmedNodes:
        """The trimmed nodes of unknowns ``x`` (3, n) that the compiled passes of an
        acceleration solved at ``nodes`` (as :meth:`trim_nodes` returns them)."""
        ac = self.aircraft
        twist = np.asarray(twist_deg, dtype=float)
        use_twist = self._flies_twist(twist)
        base = assemble(ac, nodes.condition, law)
        terms = self._twist_terms(nodes.condition.mach, twist) if use_twist else None
        sol = solution(ac, base.with_twist(twist if use_twist else None), x, residual,
                       converged, iterations, in_range)
        return _trimmed(nodes, sol, twist, sol.speedbrake_deg, sol.below_idle,
                        Reuse(base, None if terms is None else twist, terms))

    def compiled_trimmed(self, trims: CompiledTrims, nodes: NodeConditions, x: FloatArray,
                         residual: FloatArray, converged: BoolArray,
                         iterations: npt.NDArray[np.int_], in_range: BoolArray,
                         twist_deg: FloatArray | None = None) -> TrimmedNodes:
        """The trimmed nodes of unknowns ``x`` (3, n) that the compiled passes of
        ``trims`` solved at the masses of ``nodes`` and the twist ``twist_deg`` [deg]
        (None: ``trims``'), as :meth:`trim_nodes` returns them."""
        mass = nodes.condition.mass
        reuse = trims.reuse.with_mass(mass)
        inputs = replace(trims.inputs, mass=mass)
        twist = trims.twist_deg if twist_deg is None else twist_deg
        if not np.array_equal(twist, trims.twist_deg):  # (chosen in the compiled passes)
            use_twist = self._flies_twist(twist)
            terms = self._twist_terms(nodes.condition.mach, twist) if use_twist else None
            inputs = reuse.inputs.with_twist(twist if use_twist else None)
            reuse = Reuse(reuse.inputs, None if terms is None else twist, terms)
        sol = solution(self.aircraft, inputs, x, residual, converged, iterations, in_range)
        return _trimmed(nodes, sol, twist, sol.speedbrake_deg, sol.below_idle, reuse)

    def mass_slopes(self, trimmed: TrimmedNodes) -> FloatArray | None:
        """The derivatives of the unknowns (α, δ_stab, γ) in the mass [rad/kg], (3, n), at
        the solved trims of ``trimmed`` (a rated climb's or descent's, γ unknown), from the
        trim's Jacobian there (:func:`perfbox.flight.mass_newton.unknowns_slope`); None
        where ``trimmed`` does not hold what this model made them from."""
        reuse, attitude = trimmed.inputs, trimmed.attitude
        if not isinstance(reuse, Reuse) or attitude is None:
            return None
        inputs = reuse.inputs.with_twist(reuse.twist_deg)
        if inputs.unknown is not Unknown.GAMMA:
            return None
        problem = Problem(self.aircraft, inputs, reuse.twist_terms)
        x = attitude.warm_start
        _, jac = problem.fun_jac(x, np.arange(inputs.size))
        inertia = 0.0 if problem.inertia is None else problem.inertia
        return mass_newton.unknowns_slope(jac, x[2], problem.kv1, inputs.wind_factor, inertia,
                                          problem.weight, inputs.mass)

    def _flies_twist(self, twist: FloatArray) -> bool:
        """Whether trims at the twists ``twist`` [deg] need the winglet correction (at the
        reference twist it is exactly zero)."""
        return self.has_winglet and bool(np.count_nonzero(twist != self.reference_twist_deg))

    def _twist_terms(self, mach: FloatArray, twist: FloatArray) -> Any:
        """The winglet correction's α-independent terms at these Mach numbers and twists
        (None for a correction without ``twist_terms``)."""
        winglet = self.aircraft.aero.winglet
        if not hasattr(winglet, "twist_terms"):
            return None
        return winglet.twist_terms(mach, twist, policy="clip")


@dataclass(frozen=True)
class CompiledTrims:
    """A pass's trims as the compiled trim solver reads them
    (:meth:`TrimModel.compiled_trims`): ``prepared`` its arrays, ``inputs`` the trims'
    inputs (with the twist), ``reuse`` what a later pass reuses of them, ``twist_deg`` the
    twist [deg], ``inertia`` whether the inputs' inertia row is the mass times dV/dt,
    ``start`` the unknowns (3, n) the first compiled pass starts from, ``search`` the
    twist search's inputs where nodes choose their twist in the passes (None: none)."""

    prepared: kernel.Prepared
    inputs: TrimInputs
    reuse: Reuse
    twist_deg: FloatArray
    inertia: bool
    start: FloatArray
    search: TwistSearch | None = None


@dataclass(frozen=True)
class TwistSearch:
    """The compiled twist search's inputs (:func:`perfbox.trim.twist_kernel._search_points`)
    at the nodes of a sweep: which choose (their scenario's strategy does, in this law),
    the strategy codes and cost indices [kg/s], the search's constants (the winglet
    fit's Mach polynomials and orders, Mach range, reference twist and twist range
    [deg], the coarse grid and the refinement stencils [deg], the segment kind) and its
    engine tables (none: a rated law's fuel flow is the rating's)."""

    chooses: npt.NDArray[np.bool_]
    code: FloatArray
    cost_index_kg_s: FloatArray
    constants: tuple[Any, ...]
    engine: tuple[Any, ...]


@dataclass(frozen=True)
class AccelTrims:
    """What the compiled passes of an acceleration read (the node model's
    ``compiled_accel``): the trim solver's constants and tables (:class:`perfbox.trim.
    kernel.Prepared`, its per-point data formed in the passes), the rating's and the
    thrust and fuel-flow tables (:meth:`perfbox.aircraft.engine.EngineModel.
    compiled_rating`), the airframe's S [m^2], c [m] and engine count, the winglet's
    compiled terms and each node's twist offset [deg] (``twist`` False: the baseline), the
    unknowns (3, n) the first pass starts from, and the twist search's inputs where nodes
    choose their twist in the passes (None: none)."""

    prepared: kernel.Prepared
    rating: tuple[Any, ...]
    pair: tuple[Any, ...]
    s_ref_m2: float
    mac_m: float
    engines: int
    twist: bool
    winglet: tuple[FloatArray, int, int, float, float]
    offset_deg: FloatArray
    twist_deg: FloatArray
    start: FloatArray
    search: TwistSearch | None = None


def _trimmed(nodes: NodeConditions, sol: TrimSolution, twist: FloatArray,
             speedbrake: FloatArray | None, below: npt.NDArray[np.bool_] | None,
             reuse: Reuse) -> TrimmedNodes:
    """The trimmed nodes of a trim solution flown at the twist ``twist`` [deg]."""
    return TrimmedNodes(
        roc_p=sol.roc_p, dvdt=sol.dvdt, gamma=sol.gamma,
        gs=ground_speed(nodes.condition.tas, sol.gamma, nodes.wind), fuel_flow=sol.fuel_flow,
        thrust=sol.thrust, twist_deg=twist, converged=sol.converged,
        in_model=sol.in_tables, n1_limit=sol.n1_limit,
        attitude=Attitude(alpha=sol.alpha, dstab=sol.dstab, n1_pct=sol.n1_pct,
                          warm_start=sol.unknowns),
        speedbrake_deg=speedbrake, below_idle=below, inputs=reuse)


def _idle_path(ac: Aircraft, c: TrimCondition, law: SpeedLaw, inputs: TrimInputs,
               sol: TrimSolution, twist: FloatArray, use_twist: bool
               ) -> tuple[TrimSolution, FloatArray | None, npt.NDArray[np.bool_] | None]:
    """A path's nodes whose thrust falls below idle, trimmed again at idle with the
    speedbrake deflection unknown; returns the solution, the deflection [deg] and the
    below-idle flags (None, None for the other kinds)."""
    if law.kind is not TrimKind.PATH:
        return sol, sol.speedbrake_deg, sol.below_idle
    below = np.asarray(sol.below_idle, dtype=bool) & sol.converged
    speedbrake = np.asarray(sol.speedbrake_deg, dtype=float).copy()
    sel = np.flatnonzero(below)
    if sel.size == 0:
        return sol, speedbrake, below
    gamma = np.broadcast_to(np.asarray(law.gamma, dtype=float), (c.size,))[sel]
    dvdt = None if law.dvdt is None else np.broadcast_to(np.asarray(law.dvdt, dtype=float),
                                                         (c.size,))[sel]
    idle = SpeedLaw(TrimKind.PATH_SPEEDBRAKE, on_mach=law.on_mach, rating="IDLE", gamma=gamma,
                    dvdt=dvdt)
    sub = assemble(ac, c.take(sel), idle).with_twist(twist[sel] if use_twist else None)
    sb = solve_trim(ac, sub)
    merged = {}
    for name in ("alpha", "dstab", "thrust", "n1_pct", "fuel_flow", "converged", "n1_limit"):
        whole = np.array(getattr(sol, name), copy=True)
        whole[sel] = getattr(sb, name)
        merged[name] = whole
    in_tables = sol.in_tables.copy()
    in_tables[sel] = sb.in_tables
    speedbrake[sel] = sb.speedbrake_deg
    # (the next pass starts the path trim again from these α, δ_stab and the idle thrust)
    return replace(sol, in_tables=in_tables, **merged), speedbrake, below
