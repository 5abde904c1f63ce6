"""The one assembly of a trim problem: condition + speed law -> inputs -> solution.

Every trim of the toolbox, whatever asks for it (the public ``trim_*``
functions, a flight's segment sweeps, the solve_ivp reference, the APDB
builder), goes through the same three steps:

1. a :class:`TrimCondition` (frozen): where and how heavy the aircraft is,
   at which speed, CG and twist, with the along-track wind gradient;
2. a :class:`SpeedLaw` (frozen): what kind of trim it is (:class:`TrimKind`:
   at a thrust rating with γ unknown — a climb or descent —, an acceleration
   at a given vertical speed or at a given dV/dt, level flight or a given
   path with the thrust unknown, a given path at a thrust rating with the
   speedbrake deflection unknown), the speed schedule it follows and the
   thrust rating;
3. :func:`assemble` turns both into the equations' inputs
   (:class:`perfbox.trim.balance.TrimInputs`) and :func:`solve_trim` solves
   them into a frozen :class:`TrimSolution` that carries α, δ_stab, γ, dV/dt,
   thrust, N1, fuel flow, residuals, convergence and the MCR-limit flag.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields, replace
from enum import StrEnum
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox.aircraft.configuration import Configuration
from perfbox.aircraft.engine import level_lookups
from perfbox.errors import EnvelopeError
from perfbox.trim import kernel
from perfbox.trim.balance import TOLERANCE, Method, Problem, TrimInputs, Unknown
from perfbox.trim.configured import trim_configuration
from perfbox.trim.solver import newton_batch, scipy_solve
from perfbox.units import DEG, FT, G0, KT

if TYPE_CHECKING:
    from perfbox.aircraft.model import Aircraft

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


class TrimKind(StrEnum):
    """The kind of trim problem."""

    RATED = "rated"  # thrust rating, unknown γ: climb or descent along a speed schedule
    ACCEL_VS = "accel_vs"  # thrust rating, given vertical speed, unknown dV/dt
    ACCEL_DVDT = "accel_dvdt"  # thrust rating, given dV/dt, unknown γ
    LEVEL = "level"  # γ = 0, dV/dt = 0, unknown thrust
    PATH = "path"  # given γ, a speed schedule or dV/dt, unknown thrust
    PATH_SPEEDBRAKE = "path_speedbrake"  # given γ at a thrust rating, unknown speedbrake


@dataclass(frozen=True)
class TrimCondition:
    """A flight condition of a batch of points: flat SI arrays of one length.

    Attributes
    ----------
    altitude : ndarray
        Pressure altitude [m].
    isa_dev : ndarray
        Temperature deviation from ISA [K].
    tas, mach, cas : ndarray
        True airspeed [m/s], Mach number [-], calibrated airspeed [m/s].
    mass : ndarray
        Mass [kg].
    cg_pct_mac : ndarray
        Centre of gravity [% MAC].
    twist_deg : ndarray or None
        Winglet twist [deg]; None flies the baseline tables.
    wind_gradient_kt_per_ft : ndarray
        Along-track tailwind gradient per foot of pressure altitude [kt/ft].
    config : Configuration or None
        Flaps, gear and speedbrakes (:mod:`perfbox.aircraft.configuration`);
        None: clean.
    """

    altitude: FloatArray
    isa_dev: FloatArray
    tas: FloatArray
    mach: FloatArray
    cas: FloatArray
    mass: FloatArray
    cg_pct_mac: FloatArray
    twist_deg: FloatArray | None = None
    wind_gradient_kt_per_ft: FloatArray | float = 0.0
    config: Configuration | None = None

    @classmethod
    def at_speed(
        cls,
        altitude: FloatArray,
        isa_dev: FloatArray,
        mass: FloatArray,
        cg_pct_mac: FloatArray,
        *,
        cas: FloatArray | None = None,
        mach: FloatArray | None = None,
        tas: FloatArray | None = None,
        twist_deg: FloatArray | None = None,
        wind_gradient_kt_per_ft: FloatArray | float = 0.0,
        config: Configuration | None = None,
    ) -> TrimCondition:
        """A condition at one given speed (exactly one of CAS [m/s], Mach, TAS [m/s]).

        The atmosphere is evaluated by its unchecked array kernels: the
        caller has checked the ranges.
        """
        if tas is not None:
            mach, cas = atm.tas_to_mach_cas_array(tas, altitude, isa_dev)
        elif mach is not None:
            cas, tas = atm.mach_to_cas_tas_array(mach, altitude, isa_dev)
        else:
            assert cas is not None
            mach, tas = atm.cas_to_mach_tas_array(cas, altitude, isa_dev)
        return cls(altitude=altitude, isa_dev=isa_dev, tas=tas, mach=mach, cas=cas, mass=mass,
                   cg_pct_mac=cg_pct_mac, twist_deg=twist_deg,
                   wind_gradient_kt_per_ft=wind_gradient_kt_per_ft, config=config)

    @property
    def size(self) -> int:
        return int(self.altitude.size)

    def take(self, idx: npt.NDArray[np.intp]) -> TrimCondition:
        """The condition at the points ``idx``, its configuration too."""
        values = {f.name: (v[idx] if isinstance(v, np.ndarray) and v.ndim else v)
                  for f in fields(self) if f.name != "config"
                  for v in (getattr(self, f.name),)}
        config = None if self.config is None else self.config.broadcast(self.size).take(idx)
        return replace(self, **values, config=config)


@dataclass(frozen=True)
class SpeedLaw:
    """What the trim holds: its kind, speed schedule and thrust.

    Attributes
    ----------
    kind : TrimKind
    on_mach : ndarray of bool or bool or None
        Along which schedule a ``RATED`` (or ``PATH``) trim moves: per point
        True for constant Mach, False for constant CAS; None for no schedule
        (dV/dh = 0).
    rating : str
        Thrust rating of the rated kinds ("MCL", "MCR", "IDLE").
    n1_pct : ndarray, optional
        A given N1 [%] instead of the rating.
    vs : ndarray, optional
        Pressure-altitude rate of ``ACCEL_VS`` [m/s].
    dvdt : ndarray, optional
        True-airspeed rate of ``ACCEL_DVDT`` (or of a path instead of a
        schedule) [m/s^2].
    gamma : ndarray, optional
        Air-relative flight-path angle of ``PATH`` and ``PATH_SPEEDBRAKE`` [rad].
    """

    kind: TrimKind
    on_mach: BoolArray | bool | None = None
    rating: str = "MCL"
    n1_pct: FloatArray | None = None
    vs: FloatArray | None = None
    dvdt: FloatArray | None = None
    gamma: FloatArray | None = None


def schedule_factor(c: TrimCondition, on_mach: BoolArray | bool | None) -> FloatArray:
    """(V/g) dV/dh along a constant-CAS or constant-Mach schedule, h geometric [-]."""
    if on_mach is None:
        return np.zeros(c.size)
    flags = np.broadcast_to(np.asarray(on_mach, dtype=bool), (c.size,))
    ratio = atm.rate_ratio_unchecked(c.altitude, c.isa_dev)
    if flags.all():
        dvdhp = atm.dtas_dh_constant_mach_unchecked(c.mach, c.altitude, c.isa_dev)
    elif not flags.any():
        dvdhp = atm.dtas_dh_constant_cas_unchecked(c.cas, c.altitude, c.isa_dev)
    else:
        dvdhp = np.where(flags,
                         atm.dtas_dh_constant_mach_unchecked(c.mach, c.altitude, c.isa_dev),
                         atm.dtas_dh_constant_cas_unchecked(c.cas, c.altitude, c.isa_dev))
    return c.tas / G0 * dvdhp * ratio


def wind_factor(c: TrimCondition) -> FloatArray:
    """(V/g) dW/dh of the condition's wind gradient, h geometric [-]."""
    ratio = atm.rate_ratio_unchecked(c.altitude, c.isa_dev)
    return c.tas / G0 * np.asarray(c.wind_gradient_kt_per_ft, dtype=float) * KT / FT * ratio


def _rated_thrust(aircraft: Aircraft, c: TrimCondition, law: SpeedLaw
                  ) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """N1, total thrust [N] and total fuel flow [kg/s] at the law's rating or N1."""
    engine = aircraft.engine
    count = aircraft.engine_spec.count
    rated = getattr(engine, "rated_thrust_and_fuel_flow", None)
    if law.n1_pct is None and rated is not None:
        n1, per_engine, fuel = rated(law.rating, c.altitude, c.mach, c.isa_dev)
        return n1, count * per_engine, count * fuel
    if law.n1_pct is None:
        n1 = engine.n1_rating(law.rating, c.altitude, c.mach, c.isa_dev)
    else:
        n1 = np.broadcast_to(np.asarray(law.n1_pct, dtype=float), (c.size,)).astype(float)
    both = getattr(engine, "thrust_and_fuel_flow", None)
    if both is None:
        per_engine, fuel = engine.thrust(c.altitude, c.mach, c.isa_dev, n1, policy="clip"), None
    else:
        per_engine, fuel = both(c.altitude, c.mach, c.isa_dev, n1, policy="clip")
    total_fuel = None if fuel is None else count * np.asarray(fuel, dtype=float)
    return n1, count * np.asarray(per_engine, dtype=float), total_fuel


def assemble(aircraft: Aircraft, c: TrimCondition, law: SpeedLaw) -> TrimInputs:
    """The inputs of the trim equations for a condition and a speed law.

    Parameters
    ----------
    aircraft : Aircraft
    c : TrimCondition
    law : SpeedLaw

    Returns
    -------
    TrimInputs
    """
    n = c.size
    zeros = np.zeros(n)
    gamma = dvdt = speed = zeros
    config = trim_configuration(aircraft, c.config, c.size,
                                speedbrakes=law.kind is TrimKind.PATH_SPEEDBRAKE)
    if law.kind is TrimKind.LEVEL:
        unknown = Unknown.THRUST
        n1, thrust, fuel = zeros, zeros, None
    elif law.kind in (TrimKind.PATH, TrimKind.PATH_SPEEDBRAKE):
        if law.gamma is None:
            raise EnvelopeError(f"a {law.kind.value} trim needs the flight-path angle gamma")
        if law.dvdt is not None and law.on_mach is not None:
            raise EnvelopeError("a path follows a speed schedule or a dV/dt, not both")
        gamma = np.broadcast_to(np.asarray(law.gamma, dtype=float), (n,)).astype(float)
        if law.dvdt is not None:
            dvdt = np.broadcast_to(np.asarray(law.dvdt, dtype=float), (n,)).astype(float)
        else:
            speed = schedule_factor(c, law.on_mach)
        if law.kind is TrimKind.PATH:
            unknown = Unknown.THRUST
            n1, thrust, fuel = zeros, zeros, None
        else:
            unknown = Unknown.SPEEDBRAKE
            n1, thrust, fuel = _rated_thrust(aircraft, c, law)
    else:
        n1, thrust, fuel = _rated_thrust(aircraft, c, law)
        if law.kind is TrimKind.RATED:
            unknown = Unknown.GAMMA
            speed = schedule_factor(c, law.on_mach)
        elif law.kind is TrimKind.ACCEL_VS:
            unknown = Unknown.DVDT
            assert law.vs is not None
            ratio = atm.rate_ratio_unchecked(c.altitude, c.isa_dev)
            gamma = np.arcsin(np.clip(law.vs / (ratio * c.tas), -1.0, 1.0))
        else:
            unknown = Unknown.GAMMA
            assert law.dvdt is not None
            dvdt = np.broadcast_to(np.asarray(law.dvdt, dtype=float), (n,)).astype(float)
    return TrimInputs(
        altitude=c.altitude, isa_dev=c.isa_dev, tas=c.tas, mach=c.mach, cas=c.cas,
        mass=np.asarray(c.mass, dtype=float), cg_pct_mac=c.cg_pct_mac, twist_deg=c.twist_deg,
        unknown=unknown, thrust=thrust, gamma=gamma, dvdt=dvdt, speed_factor=speed,
        wind_factor=wind_factor(c), n1_pct=n1, fuel_flow=fuel, config=config,
        density=atm.density_array(c.altitude, c.isa_dev))



@dataclass(frozen=True)
class TrimSolution:
    """The solution of a batch of trims (flat SI arrays).

    Attributes
    ----------
    inputs : TrimInputs
        What was solved.
    alpha, dstab, gamma : ndarray
        Angle of attack, stabiliser deflection, flight-path angle [rad].
    dvdt : ndarray
        True-airspeed rate [m/s^2].
    thrust : ndarray
        Total thrust [N].
    n1_pct : ndarray
        N1 [%].
    fuel_flow : ndarray
        Total fuel flow [kg/s].
    residual : ndarray, shape (3, n)
        Scaled residuals of the three equations.
    converged, in_tables, n1_limit : ndarray of bool
        Converged; inside the tables at the solution; level flight above the
        MCR rating.
    iterations : ndarray of int
        Newton iterations.
    speedbrake_deg : ndarray
        Speedbrake deflection [deg]: the solved one of a ``PATH_SPEEDBRAKE``
        trim (beyond [0, maximum] when the path needs more, or less, drag than
        the speedbrakes give at the rating), else the condition's.
    below_idle : ndarray of bool
        A ``PATH`` trim whose thrust is below the idle rating's (then a
        ``PATH_SPEEDBRAKE`` trim at idle holds the path); False otherwise.
    """

    inputs: TrimInputs
    alpha: FloatArray
    dstab: FloatArray
    gamma: FloatArray
    dvdt: FloatArray
    thrust: FloatArray
    n1_pct: FloatArray
    fuel_flow: FloatArray
    residual: FloatArray
    converged: BoolArray
    iterations: npt.NDArray[np.int_]
    in_tables: BoolArray
    n1_limit: BoolArray
    speedbrake_deg: FloatArray | None = None
    below_idle: BoolArray | None = None

    @property
    def size(self) -> int:
        return self.inputs.size

    @property
    def unknowns(self) -> FloatArray:
        """The solved (α, δ_stab, third unknown), shape (3, n)."""
        u = self.inputs.unknown
        third = (self.gamma if u is Unknown.GAMMA else self.dvdt if u is Unknown.DVDT
                 else self.speedbrake_deg * DEG if u is Unknown.SPEEDBRAKE else self.thrust)
        return np.stack((self.alpha, self.dstab, third))

    @property
    def roc(self) -> FloatArray:
        """Geometric rate of climb V sin γ [m/s]."""
        return self.inputs.tas * np.sin(self.gamma)

    @property
    def roc_p(self) -> FloatArray:
        """Rate of change of pressure altitude V sin γ T_std/T [m/s]."""
        s = self.inputs
        return self.roc * atm.rate_ratio_unchecked(s.altitude, s.isa_dev)

    def take(self, idx: npt.NDArray[np.intp]) -> TrimSolution:
        """The solution at the points ``idx``."""
        values: dict[str, Any] = {"inputs": self.inputs.take(idx)}
        for name in self.__dataclass_fields__:
            if name != "inputs":
                v = getattr(self, name)
                values[name] = None if v is None else v[..., idx]
        return TrimSolution(**values)


def _newton(problem: Problem, x0: FloatArray, method: Method, fallback: bool
            ) -> tuple[FloatArray, FloatArray, BoolArray, npt.NDArray[np.int_]]:
    n = x0.shape[1]
    if method is Method.SCIPY:
        points = np.arange(n)
        x, residual, converged = scipy_solve(problem.fun, x0, points, tol=TOLERANCE)
        problem.evaluate(x, points, jacobian=False)
        return x, residual, converged, np.zeros(n, dtype=int)
    if kernel.applies(problem):  # the compiled kernel (the ``fast`` extra)
        sol = kernel.newton(problem, x0, problem.max_step(), tol=TOLERANCE)
    else:
        sol = newton_batch(problem.fun_jac, x0, max_step=problem.max_step(), tol=TOLERANCE,
                           fun=problem.fun)
    x, residual, converged = sol.x, sol.residual, sol.converged
    failed = np.flatnonzero(~converged)
    if fallback and failed.size:
        xf, rf, cf = scipy_solve(problem.fun, x0[:, failed], failed, tol=TOLERANCE)
        x[:, failed], residual[:, failed], converged[failed] = xf, rf, cf
    if failed.size:
        problem.evaluate(x[:, failed], failed, jacobian=False)
    return x, residual, converged, sol.iterations


def _level_engine(aircraft: Aircraft, s: TrimInputs, thrust: FloatArray, idle: bool
                  ) -> tuple[FloatArray, FloatArray, BoolArray, FloatArray | None]:
    """N1, fuel flow and the above-MCR flag of trims at a total thrust, and with ``idle``
    the total idle thrust (else None)."""
    count = aircraft.engine_spec.count
    engine = aircraft.engine
    per_engine = thrust / count
    state = getattr(engine, "level_state", None)
    if state is None:  # another engine model: its lookups one after the other
        state = functools.partial(level_lookups, engine)
    n1, achieved, fuel, n1_mcr, idle_thrust = state(s.altitude, s.mach, s.isa_dev, per_engine,
                                                    idle=idle)
    limit = (n1 > n1_mcr + 1e-9) | (per_engine > achieved * (1 + 1e-9) + 1e-6)
    total_idle = None if idle_thrust is None else count * np.asarray(idle_thrust, dtype=float)
    return n1, count * np.asarray(fuel, dtype=float), limit, total_idle


def solve_trim(
    aircraft: Aircraft,
    inputs: TrimInputs,
    *,
    method: Method | str = "newton",
    x0: FloatArray | None = None,
    fallback: bool = True,
    twist_terms: Any = None,
) -> TrimSolution:
    """Solve a batch of trims.

    Parameters
    ----------
    aircraft : Aircraft
    inputs : TrimInputs
        From :func:`assemble`.
    method : {"newton", "scipy"}
        Batched damped Newton (with a per-point scipy fallback for points that
        do not converge, unless ``fallback`` is False) or scipy per point.
    x0 : ndarray, shape (3, n), optional
        Starting (α, δ_stab, third unknown), e.g. a previous solution;
        non-finite entries take the built-in estimate.
    fallback : bool
        Whether the Newton method retries its non-converged points with scipy.
    twist_terms : TwistTerms, optional
        The winglet correction's terms at the inputs' Mach and twist
        (``WingletFit.twist_terms``), when the caller has them from an earlier solve;
        otherwise they are made from the inputs.

    Returns
    -------
    TrimSolution
    """
    method = Method(method)
    problem = Problem(aircraft, inputs, twist_terms)
    x, residual, converged, iterations = _newton(problem, problem.start(x0), method, fallback)
    return solution(aircraft, inputs, x, residual, converged, iterations,
                    problem.in_range.copy())


def solution(aircraft: Aircraft, inputs: TrimInputs, x: FloatArray, residual: FloatArray,
             converged: BoolArray, iterations: npt.NDArray[np.int_], in_tables: BoolArray
             ) -> TrimSolution:
    """The trim solution of solved unknowns ``x`` (3, n) of ``inputs``: the third unknown
    in its place, the engine state (N1 and fuel flow at the rating, or of the thrust in
    level flight and on a path).

    Parameters
    ----------
    aircraft : Aircraft
    inputs : TrimInputs
    x, residual : ndarray, shape (3, n)
        The unknowns (α [rad], δ_stab [rad], the third) and the scaled residuals there.
    converged : ndarray of bool
    iterations : ndarray of int
    in_tables : ndarray of bool
        Inside the tables at ``x``.
    """
    s = inputs
    alpha, dstab, third = x
    gamma, dvdt, thrust = s.gamma, s.dvdt, s.thrust
    n1_limit = np.zeros(s.size, dtype=bool)
    below_idle = np.zeros(s.size, dtype=bool)
    speedbrake = (np.zeros(s.size) if s.config is None else
                  np.broadcast_to(s.config.speedbrake_deg, (s.size,)).astype(float))
    if s.unknown is Unknown.GAMMA:
        gamma = third
    elif s.unknown is Unknown.DVDT:
        dvdt = third
    elif s.unknown is Unknown.SPEEDBRAKE:
        speedbrake = third / DEG
    else:
        thrust = third
    if s.unknown is Unknown.THRUST:
        path = bool(np.any(gamma != 0.0))  # a path: is the thrust below idle?
        n1, fuel, n1_limit, idle = _level_engine(aircraft, s, thrust, path)
        if idle is not None:
            below_idle = thrust < idle
    else:
        n1 = s.n1_pct
        fuel = s.fuel_flow if s.fuel_flow is not None else aircraft.engine_spec.count * (
            aircraft.engine.fuel_flow(s.altitude, s.mach, s.isa_dev, n1, policy="clip"))
    return TrimSolution(inputs=s, alpha=alpha, dstab=dstab, gamma=gamma, dvdt=dvdt,
                        thrust=thrust, n1_pct=n1, fuel_flow=fuel, residual=residual,
                        converged=converged, iterations=iterations,
                        in_tables=in_tables, n1_limit=n1_limit,
                        speedbrake_deg=speedbrake, below_idle=below_idle)
