"""Engine model: thrust, fuel flow and N1 ratings from tables (docs/physics.md §4).

Per engine, thrust F_N and fuel flow W_f are tables over (pressure altitude,
Mach, ΔISA, N1), interpolated multilinearly; the thrust ratings MCL (maximum
climb), MCR (maximum cruise) and IDLE are N1 schedules over (altitude, Mach,
ΔISA). The totals of the aircraft are ``EngineSpec.count`` times the values
here.

Thrust acts along the engine axis, inclined φ_T = ``EngineSpec.inclination_deg``
to the body x axis, a distance d_T = ``EngineSpec.thrust_offset_m`` above the
CG: its components along the wind axes (F cos(α + φ_T), F sin(α + φ_T)) are
the trim's business; its moment about the CG is −F d_T
(:meth:`EngineModel.thrust_moment`).

:meth:`EngineModel.n1_for_thrust` inverts the thrust table exactly: at fixed
(h, M, ΔISA) the multilinear interpolant is piecewise linear in N1 with knots
at the N1 nodes, so the thrust at every N1 node is interpolated over the other
three axes and that piecewise-linear function is inverted. The thrust table
must therefore increase strictly with N1 at every node (checked at load).

Arguments are SI (altitude [m], ΔISA [K]) except N1, in percent.
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import StrEnum
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox import compiled
from perfbox.aircraft import aviation, engine_kernel
from perfbox.aircraft.airframe import EngineSpec
from perfbox.errors import EnvelopeError, PerfboxError, TableError
from perfbox.tables import POLICIES, Policy, Table
from perfbox.tables.grid import GridGroup
from perfbox.units import FT

FloatArray = npt.NDArray[np.float64]

_MAP_AXES = ("altitude", "mach", "isa_dev", "n1_pct")
_RATING_AXES = ("altitude", "mach", "isa_dev")


class Rating(StrEnum):
    """Thrust ratings (N1 schedules); accepts the strings case-insensitively."""

    MCL = "MCL"
    MCR = "MCR"
    IDLE = "IDLE"

    @classmethod
    def _missing_(cls, value: object) -> Rating | None:
        if isinstance(value, str):
            for member in cls:
                if member.value == value.upper():
                    return member
        return None


_RATING_TABLE = {Rating.MCL: "n1_mcl", Rating.MCR: "n1_mcr", Rating.IDLE: "n1_idle"}


def _rating(rating: Rating | str) -> Rating:
    try:
        return Rating(rating)
    except ValueError:
        allowed = ", ".join(r.value for r in Rating)
        raise PerfboxError(f"rating {rating!r} is not one of {allowed}") from None


class EngineModel:
    """Thrust, fuel flow and ratings of one engine, from its tables.

    Parameters
    ----------
    spec : EngineSpec
        Installation data (count, inclination, thrust offset).
    tables : mapping of str to Table
        ``thrust`` [N] and ``fuel_flow`` [kg/s] over (altitude, mach, isa_dev,
        n1_pct); ``n1_mcl``, ``n1_mcr``, ``n1_idle`` [%] over (altitude,
        mach, isa_dev).

    Raises
    ------
    TableError
        Wrong axes, negative thrust or fuel flow, or a thrust that does not
        increase strictly with N1 (naming the table file and the node).
    """

    TABLES = ("thrust", "fuel_flow", "n1_mcl", "n1_mcr", "n1_idle")

    def __init__(self, spec: EngineSpec, tables: Mapping[str, Table]) -> None:
        missing = [t for t in self.TABLES if t not in tables]
        if missing:
            raise TableError(f"engine model needs the tables {missing}")
        for name in self.TABLES:
            expected = _MAP_AXES if name in ("thrust", "fuel_flow") else _RATING_AXES
            if tables[name].axes != expected:
                raise TableError(
                    f"table {name!r} ({tables[name].source or 'in memory'}) must have the axes "
                    f"{expected}, has {tables[name].axes}"
                )
        thrust = tables["thrust"]
        for name in ("thrust", "fuel_flow"):
            values = tables[name].values
            if np.any(values < 0.0):
                node = np.unravel_index(int(np.argmax(values < 0.0)), values.shape)
                raise TableError(
                    f"table {name!r} ({tables[name].source}) has a negative value "
                    f"{values[node]:.6g} at {self._node_text(tables[name], node)}"
                )
        steps = np.diff(thrust.values, axis=3)
        if np.any(steps <= 0.0):
            node = np.unravel_index(int(np.argmax(steps <= 0.0)), steps.shape)
            raise TableError(
                f"table 'thrust' ({thrust.source}) does not increase strictly with N1 at "
                f"{self._node_text(thrust, node)}: the thrust-to-N1 inverse would not be unique"
            )
        self.spec = spec
        self.tables = {name: tables[name] for name in self.TABLES}
        self._thrust = thrust
        self._n1_nodes = thrust.grids[3]
        # the lookups: one group per table, and thrust with fuel flow together when they
        # share a grid (one cell search for both)
        self._single = {name: GridGroup([name], [self.tables[name]]) for name in self.TABLES}
        fuel = self.tables["fuel_flow"]
        shared = all(np.array_equal(a, b) for a, b in zip(thrust.grids, fuel.grids, strict=True))
        self._pair = GridGroup(["thrust", "fuel_flow"], [thrust, fuel]) if shared else None

    @staticmethod
    def _node_text(table: Table, node: tuple[Any, ...]) -> str:
        parts = []
        for label, grid, factor, i in zip(table.labels, table.grids, table.factors, node,
                                          strict=True):
            parts.append(f"{label} = {grid[i] / factor:.6g}")
        return ", ".join(parts)

    # ---------------------------------------------------------- envelope
    @property
    def altitude_range_m(self) -> tuple[float, float]:
        """Pressure-altitude range of the thrust table [m]."""
        return self._thrust.bounds["altitude"]

    @property
    def mach_range(self) -> tuple[float, float]:
        """Mach range of the thrust table [-]."""
        return self._thrust.bounds["mach"]

    @property
    def isa_dev_range_K(self) -> tuple[float, float]:
        """ΔISA range of the thrust table [K]."""
        return self._thrust.bounds["isa_dev"]

    @property
    def n1_range_pct(self) -> tuple[float, float]:
        """N1 range of the thrust table [%]."""
        return self._thrust.bounds["n1_pct"]

    # --------------------------------------------------------- lookups
    def _lookup(self, group: GridGroup, coords: tuple[Any, ...], policy: Policy | None
                ) -> list[Any]:
        """The group's tables at broadcast coordinates (as :meth:`Table.__call__` each)."""
        policy = self.tables[group.names[0]].policy if policy is None else policy
        if policy not in POLICIES:
            raise TableError(f"policy {policy!r} is not one of {POLICIES}")
        arrays = [np.asarray(x, dtype=float) for x in coords]
        shape = arrays[0].shape
        if any(a.shape != shape for a in arrays):
            arrays = np.broadcast_arrays(*arrays)
            shape = arrays[0].shape
        values, _, _ = group.evaluate([a.reshape(-1) for a in arrays], policy, False)
        return [v.reshape(shape)[()] for v in values]

    def thrust(
        self, altitude: Any, mach: Any, isa_dev: Any, n1_pct: Any, policy: Policy = "raise"
    ) -> Any:
        """Net thrust per engine [N] at altitude [m], Mach, ΔISA [K] and N1 [%]."""
        return self._lookup(self._single["thrust"], (altitude, mach, isa_dev, n1_pct), policy)[0]

    def fuel_flow(
        self, altitude: Any, mach: Any, isa_dev: Any, n1_pct: Any, policy: Policy = "raise"
    ) -> Any:
        """Fuel flow per engine [kg/s] at altitude [m], Mach, ΔISA [K] and N1 [%]."""
        coords = (altitude, mach, isa_dev, n1_pct)
        return self._lookup(self._single["fuel_flow"], coords, policy)[0]

    def thrust_and_fuel_flow(
        self, altitude: Any, mach: Any, isa_dev: Any, n1_pct: Any, policy: Policy = "raise"
    ) -> tuple[Any, Any]:
        """Thrust [N] and fuel flow [kg/s] per engine, as :meth:`thrust` and :meth:`fuel_flow`.

        When the two tables share their grid, the cells are found once for both.
        """
        coords = (altitude, mach, isa_dev, n1_pct)
        if self._pair is None:
            return self.thrust(*coords, policy), self.fuel_flow(*coords, policy)
        thrust, fuel = self._lookup(self._pair, coords, policy)
        return thrust, fuel

    def rated_thrust_and_fuel_flow(self, rating: Rating | str, altitude: Any, mach: Any,
                                   isa_dev: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """N1 of a rating [%], and the thrust [N] and fuel flow [kg/s] per engine there.

        :meth:`n1_rating` (``policy="raise"``), then :meth:`thrust_and_fuel_flow` at that
        N1 (``policy="clip"``); at flat arrays of one shape, with the compiled kernels in
        use, in one compiled call (the same values, bit for bit).
        """
        group = self._single[_RATING_TABLE[_rating(rating)]]
        altitude, mach, isa_dev = (np.asarray(x, dtype=float) for x in (altitude, mach,
                                                                        isa_dev))
        if (self._pair is not None and compiled.kernel_name() == "numba"
                and altitude.ndim == 1 and altitude.shape == mach.shape == isa_dev.shape):
            found = engine_kernel.rated_thrust_and_fuel_flow(group, self._pair, altitude, mach,
                                                             isa_dev)
            if found is not None:
                return found
        n1 = np.asarray(self.n1_rating(rating, altitude, mach, isa_dev), dtype=float)
        thrust, fuel = self.thrust_and_fuel_flow(altitude, mach, isa_dev, n1, policy="clip")
        return n1, np.asarray(thrust, dtype=float), np.asarray(fuel, dtype=float)

    def compiled_rating(self, rating: Rating | str) -> tuple[Any, Any] | None:
        """The tables of :meth:`rated_thrust_and_fuel_flow` as its compiled lookup
        (:func:`perfbox.aircraft.engine_kernel._rated_points`) reads them: the rating's
        group and the thrust and fuel-flow pair; None where it has no compiled lookup."""
        if self._pair is None:
            return None
        group = self._single[_RATING_TABLE[_rating(rating)]]
        return engine_kernel._arrays(group), engine_kernel._arrays(self._pair)

    def compiled_level(self) -> tuple[Any, ...] | None:
        """The tables of :meth:`level_state` as its compiled lookup
        (:func:`perfbox.aircraft.engine_kernel._level_points`) reads them: the packed
        thrust table's grids, sizes, N1 nodes and values, the MCR and idle ratings' groups
        and the thrust and fuel-flow pair; None where it has no compiled lookup."""
        if self._pair is None:
            return None
        pack = engine_kernel.ThrustPack.of(self)
        return (pack.grids, pack.sizes, pack.n1, pack.values,
                engine_kernel._arrays(self._single["n1_mcr"]),
                engine_kernel._arrays(self._single["n1_idle"]), engine_kernel._arrays(self._pair))

    def level_state(self, altitude: Any, mach: Any, isa_dev: Any, thrust: Any, *,
                    idle: bool = False
                    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray,
                               FloatArray | None]:
        """The engine state at a thrust per engine [N] (a trim with the thrust unknown).

        Returns the N1 giving the thrust (:meth:`n1_for_thrust`, ``policy="clip"``), the
        thrust [N] and fuel flow [kg/s] per engine at that N1
        (:meth:`thrust_and_fuel_flow`, ``"clip"``), the N1 of MCR (:meth:`n1_rating`,
        ``"raise"``) and with ``idle`` the idle thrust per engine [N] (:meth:`thrust` at
        the idle rating's N1; else None), at flat arrays of one shape; with the compiled
        kernels in use, in one compiled call (the same values, bit for bit).
        """
        altitude, mach, isa_dev, thrust = (np.asarray(x, dtype=float) for x in (
            altitude, mach, isa_dev, thrust))
        if (self._pair is not None and compiled.kernel_name() == "numba"
                and altitude.ndim == 1
                and altitude.shape == mach.shape == isa_dev.shape == thrust.shape):
            found = engine_kernel.level_state(
                engine_kernel.ThrustPack.of(self), self._single["n1_mcr"],
                self._single["n1_idle"] if idle else None, self._pair, altitude, mach,
                isa_dev, thrust)
            if found is not None:
                return found
        return level_lookups(self, altitude, mach, isa_dev, thrust, idle=idle)

    def fuel_flow_kg_h(self, altitude_ft: Any, mach: Any, n1_pct: Any, *,
                       isa_dev_K: Any = 0.0) -> Any:
        """Fuel flow per engine [kg/h] at altitude [ft] (:meth:`fuel_flow` in aviation units)."""
        return aviation.fuel_flow_kg_h(self, altitude_ft, mach, n1_pct, isa_dev_K=isa_dev_K)

    def thrust_kN(self, altitude_ft: Any, mach: Any, n1_pct: Any, *,
                  isa_dev_K: Any = 0.0) -> Any:
        """Net thrust per engine [kN] at altitude [ft] (:meth:`thrust` in aviation units)."""
        return aviation.thrust_kN(self, altitude_ft, mach, n1_pct, isa_dev_K=isa_dev_K)

    def n1_rating_pct(self, rating: Rating | str, altitude_ft: Any, mach: Any, *,
                      isa_dev_K: Any = 0.0) -> Any:
        """N1 of a rating [%] at altitude [ft] (:meth:`n1_rating` in aviation units)."""
        return aviation.n1_rating_pct(self, rating, altitude_ft, mach, isa_dev_K=isa_dev_K)

    def tsfc(
        self, altitude: Any, mach: Any, isa_dev: Any, n1_pct: Any, policy: Policy = "raise"
    ) -> Any:
        """Thrust-specific fuel consumption W_f/F_N [kg/(N s)]."""
        return self.fuel_flow(altitude, mach, isa_dev, n1_pct, policy) / self.thrust(
            altitude, mach, isa_dev, n1_pct, policy
        )

    def n1_rating(
        self, rating: Rating | str, altitude: Any, mach: Any, isa_dev: Any,
        policy: Policy = "raise",
    ) -> Any:
        """N1 of a thrust rating [%].

        Parameters
        ----------
        rating : Rating or {"MCL", "MCR", "IDLE"}
            Maximum climb, maximum cruise or flight idle.
        altitude : array_like
            Pressure altitude [m].
        mach : array_like
            Mach number [-].
        isa_dev : array_like
            ΔISA [K].
        policy : {"raise", "clip", "nan"}
            Out-of-range policy.
        """
        group = self._single[_RATING_TABLE[_rating(rating)]]
        return self._lookup(group, (altitude, mach, isa_dev), policy)[0]

    def thrust_rating(
        self, rating: Rating | str, altitude: Any, mach: Any, isa_dev: Any,
        policy: Policy = "raise",
    ) -> Any:
        """Thrust per engine at a rating [N] (the thrust table at the rating's N1)."""
        n1 = self.n1_rating(rating, altitude, mach, isa_dev, policy)
        return self.thrust(altitude, mach, isa_dev, n1, policy)

    def thrust_moment(self, thrust_total: Any) -> Any:
        """Pitching moment of the total thrust about the CG, −F d_T [N m]."""
        return self.spec.thrust_moment(thrust_total)

    # ---------------------------------------------------------- inverse
    def _cells(
        self, altitude: Any, mach: Any, isa_dev: Any, policy: Policy
    ) -> tuple[list[npt.NDArray[np.intp]], list[FloatArray], FloatArray, tuple[int, ...]]:
        """Flat row offsets and weights of the 8 (h, M, ΔISA) corners of each point."""
        if policy not in POLICIES:
            raise PerfboxError(f"policy {policy!r} is not one of {POLICIES}")
        arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in
                                       (altitude, mach, isa_dev)))
        shape = arrays[0].shape
        table = self._thrust
        inside = np.ones(arrays[0].size, dtype=bool)
        index, frac = [], []
        for k in range(3):
            grid, x = table.grids[k], np.ravel(arrays[k])
            tol = 1e-9 * (grid[-1] - grid[0])
            ok = (x >= grid[0] - tol) & (x <= grid[-1] + tol)
            if policy == "raise" and not np.all(ok):
                f = table.factors[k]
                raise TableError(
                    f"table 'thrust': {table.labels[k]} = {x[np.argmin(ok)] / f:.6g} is outside "
                    f"the table's range [{grid[0] / f:.6g}, {grid[-1] / f:.6g}] ({table.source})"
                )
            inside &= ok
            xc = np.clip(x, grid[0], grid[-1])
            i = np.clip(np.searchsorted(grid, xc, side="right") - 1, 0, grid.size - 2)
            index.append(i)
            frac.append((xc - grid[i]) / (grid[i + 1] - grid[i]))
        n_n1 = table.values.shape[3]
        strides = (table.values.shape[1] * table.values.shape[2] * n_n1,
                   table.values.shape[2] * n_n1, n_n1)
        rows, weights = [], []
        for corner in range(8):
            bits = ((corner >> 2) & 1, (corner >> 1) & 1, corner & 1)
            offset = sum((index[k] + bits[k]) * strides[k] for k in range(3))
            weight = np.ones(inside.size)
            for k, bit in enumerate(bits):
                weight = weight * (frac[k] if bit else 1.0 - frac[k])
            rows.append(offset)
            weights.append(weight)
        return rows, weights, inside, shape

    def _at_column(
        self, rows: list[npt.NDArray[np.intp]], weights: list[FloatArray], column: Any
    ) -> FloatArray:
        """Thrust at N1 node index ``column`` (per point) interpolated over (h, M, ΔISA)."""
        flat = self._thrust.values.reshape(-1)
        total = np.zeros(weights[0].size)
        for row, weight in zip(rows, weights, strict=True):
            total += weight * flat[row + column]
        return total

    def thrust_at_n1_nodes(
        self, altitude: Any, mach: Any, isa_dev: Any, policy: Policy = "raise"
    ) -> tuple[FloatArray, tuple[int, ...]]:
        """Thrust at every N1 node, interpolated over the other three axes.

        Returns
        -------
        thrust : ndarray, shape (n, n_nodes)
            Per engine [N], one row per (flattened, broadcast) point; NaN
            outside the (h, M, ΔISA) range under ``policy="nan"``.
        shape : tuple of int
            Broadcast shape of the inputs.
        """
        rows, weights, inside, shape = self._cells(altitude, mach, isa_dev, policy)
        nodes = np.stack(
            [self._at_column(rows, weights, j) for j in range(self._n1_nodes.size)], axis=1
        )
        if policy == "nan":
            nodes[~inside] = np.nan
        return nodes, shape

    def thrust_limits(
        self, altitude: Any, mach: Any, isa_dev: Any, policy: Policy = "raise"
    ) -> tuple[Any, Any]:
        """Thrust per engine at the lowest and the highest N1 of the table [N]."""
        nodes, shape = self.thrust_at_n1_nodes(altitude, mach, isa_dev, policy)
        return nodes[:, 0].reshape(shape)[()], nodes[:, -1].reshape(shape)[()]

    def n1_for_thrust(
        self, altitude: Any, mach: Any, isa_dev: Any, thrust: Any, *, policy: Policy = "raise"
    ) -> Any:
        """N1 giving a thrust per engine: the exact inverse of :meth:`thrust` [%].

        Parameters
        ----------
        altitude : array_like
            Pressure altitude [m].
        mach : array_like
            Mach number [-].
        isa_dev : array_like
            ΔISA [K].
        thrust : array_like
            Thrust per engine [N].
        policy : {"raise", "clip", "nan"}
            For (h, M, ΔISA) outside the table and for a thrust outside
            [F(N1_min), F(N1_max)] at that point: raise (TableError for the
            axes, :class:`~perfbox.errors.EnvelopeError` for the thrust, naming
            the thrust and its range), clip (to the bounds: N1_min or N1_max),
            or NaN.

        Returns
        -------
        ndarray or float
            N1 [%], of the broadcast shape of the arguments.
        """
        thrust_arr = np.asarray(thrust, dtype=float)
        shape = np.broadcast_shapes(
            *(np.shape(x) for x in (altitude, mach, isa_dev)), thrust_arr.shape
        )
        if compiled.kernel_name() == "numba" and policy in POLICIES:
            # the same steps point by point (bit for bit); a raise goes to numpy's message
            n1_c, outside = engine_kernel.n1_for_thrust(self, altitude, mach, isa_dev,
                                                        thrust_arr, shape)
            if policy != "raise" or not outside.any():
                if policy == "nan":
                    n1_c[outside] = np.nan
                return n1_c.reshape(shape)[()]
        rows, weights, inside, _ = self._cells(
            np.broadcast_to(altitude, shape), np.broadcast_to(mach, shape),
            np.broadcast_to(isa_dev, shape), policy,
        )
        f = np.broadcast_to(thrust_arr, shape).ravel()
        n1 = self._n1_nodes
        top = n1.size - 1
        low = self._at_column(rows, weights, 0)
        high = self._at_column(rows, weights, top)
        outside = ~((f >= low) & (f <= high)) | ~inside
        if policy == "raise" and np.any(outside):
            k = int(np.argmax(outside))
            alt = np.broadcast_to(altitude, shape).ravel()[k]
            mch = np.broadcast_to(mach, shape).ravel()[k]
            dev = np.broadcast_to(isa_dev, shape).ravel()[k]
            raise EnvelopeError(
                f"thrust {f[k]:.6g} N per engine is outside the engine's range "
                f"[{low[k]:.6g}, {high[k]:.6g}] N (N1 {n1[0]:g} to {n1[-1]:g} %) at "
                f"{alt / FT:.0f} ft, Mach {mch:.4g}, ISA{dev:+g} K"
            )
        fc = np.clip(f, low, high)
        # bisection over the N1 columns: thrust increases strictly with N1, so the
        # bracket [lo, hi] with F(lo) <= fc <= F(hi) shrinks to one cell
        lo = np.zeros(f.size, dtype=np.intp)
        hi = np.full(f.size, top, dtype=np.intp)
        f_lo, f_hi = low, high
        while np.any(hi - lo > 1):
            mid = (lo + hi) // 2
            f_mid = self._at_column(rows, weights, mid)
            below = f_mid <= fc
            lo = np.where(below, mid, lo)
            f_lo = np.where(below, f_mid, f_lo)
            hi = np.where(below, hi, mid)
            f_hi = np.where(below, f_hi, f_mid)
        result = n1[lo] + (fc - f_lo) / (f_hi - f_lo) * (n1[hi] - n1[lo])
        if policy == "nan":
            result = np.where(outside, np.nan, result)
        return result.reshape(shape)[()]


def level_lookups(engine: Any, altitude: Any, mach: Any, isa_dev: Any, thrust: Any, *,
                  idle: bool = False
                  ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray | None]:
    """:meth:`EngineModel.level_state` by the lookups of any engine model (the methods
    ``n1_for_thrust``, ``n1_rating``, ``thrust`` and ``fuel_flow``, or
    ``thrust_and_fuel_flow`` where it has both in one), one after the other."""
    n1 = np.asarray(engine.n1_for_thrust(altitude, mach, isa_dev, thrust, policy="clip"),
                    dtype=float)
    n1_mcr = np.asarray(engine.n1_rating("MCR", altitude, mach, isa_dev), dtype=float)
    both = getattr(engine, "thrust_and_fuel_flow", None)
    if both is None:
        achieved = engine.thrust(altitude, mach, isa_dev, n1, policy="clip")
        fuel = engine.fuel_flow(altitude, mach, isa_dev, n1, policy="clip")
    else:
        achieved, fuel = both(altitude, mach, isa_dev, n1, policy="clip")
    idle_thrust = None
    if idle:
        idle_thrust = np.asarray(engine.thrust(
            altitude, mach, isa_dev, engine.n1_rating("IDLE", altitude, mach, isa_dev),
            policy="clip"), dtype=float)
    return (n1, np.asarray(achieved, dtype=float), np.asarray(fuel, dtype=float), n1_mcr,
            idle_thrust)
