"""The trim equations and their batched solution (SI, flat arrays).

Point-mass equations in the vertical plane, wind axes, V the true airspeed
and γ the flight-path angle relative to the air mass (docs/physics.md §5.1)::

    (1) T cos(α + φ_T) − D − m g sin γ − m dV/dt − m (dW/dt) cos γ = 0
    (2) T sin(α + φ_T) + L − m g cos γ = 0
    (3) M_aero,cg − T d_T = 0

Three unknowns are solved for; which three depends on the problem
(:class:`Unknown`): always α and δ_stab, and one of γ (climb or descent at a
thrust rating, or acceleration at a given dV/dt), dV/dt (acceleration at a
given vertical speed), the thrust T (level flight, or a given path) or the
speedbrake deflection δ_sb (a given path at a thrust rating).

With a configuration (flaps, gear, speedbrakes: :mod:`perfbox.aircraft.configuration`)
its increments ΔC_L, ΔC_D and ΔC_M (carried to the CG) are added to the clean
coefficients before the balance; the clean problem is unchanged.

Along a speed schedule the speed changes with altitude, dV/dt = (dV/dh) ḣ,
and a wind gradient gives dW/dt = (dW/dh) ḣ, with ḣ = V sin γ the geometric
climb rate. The schedules are defined in pressure altitude, whose rate is
ḣ_p = ḣ T_std/T with a temperature deviation (perfbox.atmosphere).

Equations (1) and (2) are scaled by the weight m g and (3) by q S c̄; a point
has converged when each scaled residual is below 1e-10.

:class:`Problem` evaluates the residuals and their Jacobian for the inputs
of a batch of trims (:class:`perfbox.trim.assembly.TrimInputs`), which
:func:`perfbox.trim.assembly.assemble` builds and
:func:`perfbox.trim.assembly.solve_trim` solves.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import StrEnum
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from perfbox import atmosphere as atm
from perfbox.units import DEG, G0

if TYPE_CHECKING:
    from perfbox.aircraft.model import Aircraft

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

TOLERANCE = 1e-10
"""Convergence tolerance on each scaled residual."""


class Unknown(StrEnum):
    """The third unknown of a trim, beside α and δ_stab."""

    GAMMA = "gamma"
    DVDT = "dvdt"
    THRUST = "thrust"
    SPEEDBRAKE = "speedbrake"


class Schedule(StrEnum):
    """The speed schedule a climb or descent follows."""

    CAS = "cas"
    MACH = "mach"
    NONE = "none"


class Method(StrEnum):
    """Trim solver: batched Newton (scipy fallback) or scipy per point."""

    NEWTON = "newton"
    SCIPY = "scipy"



@dataclass(frozen=True)
class TrimInputs:
    """The inputs of a batch of trims: flat SI arrays of one length.

    Built by :func:`perfbox.trim.assembly.assemble`; which third unknown is
    solved for is ``unknown``, and the inputs of the other two (``thrust``,
    ``gamma``, ``dvdt``) are given values (their entry for the unknown is
    only the solver's starting hint).

    Attributes
    ----------
    altitude, isa_dev, tas, mach, cas, mass, cg_pct_mac : ndarray
        Pressure altitude [m], ΔISA [K], true airspeed [m/s], Mach [-],
        CAS [m/s], mass [kg], centre of gravity [% MAC].
    twist_deg : ndarray or None
        Winglet twist [deg]; None: the baseline tables.
    unknown : Unknown
        The third unknown.
    thrust : ndarray
        Total thrust at the rating [N] (zeros when it is the unknown).
    gamma : ndarray
        Flight-path angle [rad] (given for an acceleration at a vertical speed).
    dvdt : ndarray
        True-airspeed rate [m/s^2] (given for an acceleration at a dV/dt).
    speed_factor, wind_factor : ndarray
        (V/g) dV/dh along the speed schedule and (V/g) dW/dh, h geometric [-].
    n1_pct : ndarray
        N1 of the rating [%] (zeros in level flight, where it follows the thrust).
    fuel_flow : ndarray or None
        Total fuel flow at the rating [kg/s], None in level flight.
    config : Configuration or None
        Flaps, gear and speedbrakes (flat arrays); None: clean.
    density : ndarray or None
        Air density at the points [kg/m^3] (of ``altitude`` and ``isa_dev``), when the
        assembly has it; None: :class:`Problem` computes it.
    """

    altitude: FloatArray
    isa_dev: FloatArray
    tas: FloatArray
    mach: FloatArray
    cas: FloatArray
    mass: FloatArray
    cg_pct_mac: FloatArray
    twist_deg: FloatArray | None
    unknown: Unknown
    thrust: FloatArray
    gamma: FloatArray
    dvdt: FloatArray
    speed_factor: FloatArray
    wind_factor: FloatArray
    n1_pct: FloatArray
    fuel_flow: FloatArray | None
    config: Any = None
    density: FloatArray | None = None

    @property
    def size(self) -> int:
        return int(self.altitude.size)

    def take(self, idx: npt.NDArray[np.intp]) -> TrimInputs:
        """The inputs of the points ``idx`` (indices may repeat)."""
        values = {}
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            values[name] = v[idx] if isinstance(v, np.ndarray) else (
                v.take(idx) if name == "config" and v is not None else v)
        return TrimInputs(**values)

    def with_twist(self, twist_deg: FloatArray | None) -> TrimInputs:
        """The same conditions at another winglet twist (nothing else depends on it)."""
        return replace(self, twist_deg=twist_deg)


class Problem:
    """Residuals and Jacobian of the trim equations for a batch of points.

    ``twist_terms``: the winglet correction's terms at the points' Mach and twist
    (:meth:`perfbox.aircraft.winglet.correction.WingletFit.twist_terms`, flat), when the
    caller has them; else they are made from the inputs' twist.
    """

    def __init__(self, aircraft: Aircraft, state: TrimInputs, twist_terms: Any = None) -> None:
        self.ac = aircraft
        self.s = state
        af = aircraft.airframe
        es = aircraft.engine_spec
        rho = (atm.density_array(state.altitude, state.isa_dev) if state.density is None
               else state.density)
        self.q = 0.5 * rho * state.tas**2
        self.qs = self.q * af.s_ref_m2
        self.qsc = self.qs * af.mac_m
        self.weight = state.mass * G0
        self.phi = es.inclination_deg * DEG
        self.d_t = es.thrust_offset_m
        self.in_range = np.ones(state.size, dtype=bool)  # at each point's latest evaluation
        # the terms of the residuals that do not depend on the unknowns
        self.kv1 = 1.0 + state.speed_factor
        fixed_thrust = state.unknown is not Unknown.THRUST
        self.moment = state.thrust * self.d_t / self.qsc if fixed_thrust else None
        self.inertia = None if state.unknown is Unknown.DVDT else state.mass * state.dvdt
        # the winglet correction at each point's (fixed) Mach and twist, for every α (given,
        # or made here)
        winglet = getattr(aircraft.aero, "winglet", None)
        if twist_terms is None and state.twist_deg is not None and hasattr(winglet,
                                                                           "twist_terms"):
            twist_terms = winglet.twist_terms(state.mach, state.twist_deg, policy="clip")
        self.twist_terms = twist_terms
        self.configs = None if state.config is None else aircraft.configurations
        self._sb_slopes: tuple[FloatArray, ...] | None = None

    def _point_data(self, idx: npt.NDArray[np.intp]) -> tuple[Any, ...]:
        """Per-point inputs of :meth:`evaluate` at the points ``idx``.

        ``idx`` holds distinct indices in increasing order (as
        :func:`~perfbox.trim.solver.newton_batch` and :func:`solve` pass them), so
        that all the points are the arrays themselves, without a gather.
        """
        s = self.s
        data = (s.mach, s.cg_pct_mac, s.twist_deg, self.weight, self.qs, self.qsc, s.mass,
                self.kv1, s.wind_factor, s.thrust, s.gamma, self.moment, self.inertia)
        if idx.size == s.size:
            return data
        return tuple(None if a is None else a[idx] for a in data)

    def _with_config(self, coeffs: Any, alpha: FloatArray, u: FloatArray,
                     idx: npt.NDArray[np.intp], jacobian: bool) -> Any:
        """The coefficients with the configuration's increments added (and their slopes)."""
        s = self.s
        full = idx.size == s.size
        config = s.config if full else s.config.take(idx)
        mach = s.mach if full else s.mach[idx]
        cg = s.cg_pct_mac if full else s.cg_pct_mac[idx]
        sb = u if s.unknown is Unknown.SPEEDBRAKE else None
        inc = self.configs.coefficient_increments(alpha, mach, config, cg, speedbrake=sb,
                                                  derivatives=jacobian)
        values = {"CL": coeffs.CL + inc.CL, "CD": coeffs.CD + inc.CD, "CM": coeffs.CM + inc.CM,
                  "in_range": coeffs.in_range & inc.in_range}
        if jacobian:
            d_cl, d_cd, d_cm = inc.dalpha
            values.update(dCL_dalpha=coeffs.dCL_dalpha + d_cl, dCD_dalpha=coeffs.dCD_dalpha + d_cd,
                          dCM_dalpha=coeffs.dCM_dalpha + d_cm)
            self._sb_slopes = inc.dspeedbrake
        return replace(coeffs, **values)

    def evaluate(
        self, x: FloatArray, idx: npt.NDArray[np.intp], jacobian: bool
    ) -> tuple[FloatArray, FloatArray | None, BoolArray]:
        s = self.s
        alpha, dstab, u = x
        mach, cg, twist, w, qs, qsc, mass, kv1, kw, thrust, gamma, moment, inertia = (
            self._point_data(idx)
        )
        if self.twist_terms is not None:
            coeffs = self.ac.aero.coefficients(
                alpha, dstab, mach, cg_pct_mac=cg, policy="clip", derivatives=jacobian,
                twist_terms=(self.twist_terms, None if idx.size == s.size else idx))
        else:
            coeffs = self.ac.aero.coefficients(
                alpha,
                dstab,
                mach,
                cg_pct_mac=cg,
                twist_deg=twist,
                policy="clip",
                derivatives=jacobian,
            )
        if self.configs is not None:
            coeffs = self._with_config(coeffs, alpha, u, idx, jacobian)
        if s.unknown is Unknown.THRUST:
            thrust = u
            moment = thrust * self.d_t / qsc
        elif s.unknown is Unknown.GAMMA:
            gamma = u
        elif s.unknown is Unknown.DVDT:
            inertia = mass * u
        ta = alpha + self.phi
        cos_ta, sin_ta = np.cos(ta), np.sin(ta)
        sin_g, cos_g = np.sin(gamma), np.cos(gamma)
        lift = qs * coeffs.CL
        drag = qs * coeffs.CD
        r1 = thrust * cos_ta - drag - w * sin_g * (kv1 + kw * cos_g) - inertia
        r2 = thrust * sin_ta + lift - w * cos_g
        r3 = coeffs.CM - moment
        residual = np.empty((3, idx.size))
        residual[0] = r1 / w
        residual[1] = r2 / w
        residual[2] = r3
        self.in_range[idx] = coeffs.in_range
        if not jacobian:
            return residual, None, coeffs.in_range
        jac = np.empty((3, 3, idx.size))
        jac[0, 0] = (-thrust * sin_ta - qs * coeffs.dCD_dalpha) / w
        jac[1, 0] = (thrust * cos_ta + qs * coeffs.dCL_dalpha) / w
        jac[2, 0] = coeffs.dCM_dalpha
        jac[0, 1] = -qs * coeffs.dCD_ddstab / w
        jac[1, 1] = qs * coeffs.dCL_ddstab / w
        jac[2, 1] = coeffs.dCM_ddstab
        if s.unknown is Unknown.GAMMA:
            jac[0, 2] = -cos_g * kv1 - kw * (cos_g**2 - sin_g**2)
            jac[1, 2] = sin_g
            jac[2, 2] = 0.0
        elif s.unknown is Unknown.DVDT:
            jac[0, 2] = -mass / w
            jac[1, 2] = 0.0
            jac[2, 2] = 0.0
        elif s.unknown is Unknown.SPEEDBRAKE:
            assert self._sb_slopes is not None
            d_cl, d_cd, d_cm = self._sb_slopes
            jac[0, 2] = -qs * d_cd / w
            jac[1, 2] = qs * d_cl / w
            jac[2, 2] = d_cm
        else:
            jac[0, 2] = cos_ta / w
            jac[1, 2] = sin_ta / w
            jac[2, 2] = -self.d_t / qsc
        return residual, jac, coeffs.in_range

    def fun_jac(self, x: FloatArray, idx: npt.NDArray[np.intp]) -> tuple[FloatArray, FloatArray]:
        r, jac, _ = self.evaluate(x, idx, jacobian=True)
        assert jac is not None
        return r, jac

    def fun(self, x: FloatArray, idx: npt.NDArray[np.intp]) -> FloatArray:
        return self.evaluate(x, idx, jacobian=False)[0]

    def start(self, x0: FloatArray | None) -> FloatArray:
        """The Newton start: ``x0`` (3, n), its non-finite entries (all, when None) the
        built-in estimate :meth:`initial_guess`."""
        if x0 is None:
            return self.initial_guess()
        x0 = np.asarray(x0, dtype=float)
        if np.isfinite(x0).all():
            return x0
        return np.where(np.isfinite(x0), x0, self.initial_guess())

    def initial_guess(self) -> FloatArray:
        s = self.s
        n = s.size
        cl_required = self.weight / self.qs
        alpha0 = np.clip((cl_required - 0.15) / 5.0, -2 * DEG, 10 * DEG)
        dstab0 = np.full(n, -2.0 * DEG)
        if s.unknown is Unknown.GAMMA:
            u0 = np.clip((s.thrust - self.weight / 15.0) / self.weight / (1.0 + s.speed_factor),
                         -0.3, 0.3)
        elif s.unknown is Unknown.DVDT:
            u0 = np.zeros(n)
        elif s.unknown is Unknown.SPEEDBRAKE:
            u0 = np.full(n, 10.0 * DEG)
        else:
            u0 = self.weight / 15.0
        return np.stack((alpha0, dstab0, u0))

    def max_step(self) -> FloatArray:
        third = {Unknown.GAMMA: 5.0 * DEG, Unknown.DVDT: 2.0, Unknown.THRUST: 0.0,
                 Unknown.SPEEDBRAKE: 10.0 * DEG}
        # (the heaviest point's weight sets the thrust step; a NaN mass, which cannot be
        # trimmed, must not make every point's step NaN)
        finite = self.weight[np.isfinite(self.weight)]
        step3 = third[self.s.unknown] or 0.1 * float(finite.max() if finite.size else 1.0)
        return np.array([3.0 * DEG, 4.0 * DEG, step3])
