"""The fitted winglet correction, :class:`WingletFit`: increments of the wing-body C_L, C_D and
C_M in Mach, twist and angle of attack, exact (zero) at the reference twist; and its TOML file.
"""

from __future__ import annotations

import hashlib
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from perfbox import compiled
from perfbox.aircraft.winglet import kernel
from perfbox.aircraft.winglet.data import (
    COEFFICIENTS,
    POLICIES,
    TWIST_TOLERANCE_DEG,
    WingletData,
    format_values,
)
from perfbox.errors import TableError
from perfbox.files import atomic_write_text, read_bytes, read_text
from perfbox.units import DEG

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class TwistTerms:
    """The coefficients of a winglet correction's polynomial in α at fixed Mach and twist
    (:meth:`WingletFit.twist_terms`): ``g[l, c]`` multiplies α^l [deg] for coefficient
    ``c``; ``nan`` marks the points whose twist is outside the fit under ``policy="nan"``."""

    g: FloatArray
    nan: npt.NDArray[np.bool_] | None = None

    def take(self, idx: npt.NDArray[np.intp]) -> TwistTerms:
        """The terms of the flat points ``idx``."""
        return TwistTerms(g=self.g[..., idx], nan=None if self.nan is None else self.nan[idx])

    def flat(self) -> TwistTerms:
        """The terms of every point in one flat (row-major) axis."""
        nan = None if self.nan is None else np.broadcast_to(self.nan, self.g.shape[2:]).ravel()
        return TwistTerms(g=self.g.reshape(self.g.shape[:2] + (-1,)), nan=nan)


@dataclass(frozen=True, eq=False)
class WingletFit:
    """A fitted winglet correction (build with :func:`fit_winglet` or :meth:`load`).

    Parameters
    ----------
    coefficients : array_like, shape (3, m + 1, n, p + 1)
        ``coefficients[c, i, j - 1, l]`` multiplies M^i (ξ - ξ_ref)^j α^l for
        coefficient ``c`` of :data:`COEFFICIENTS` (ξ, α in degrees).
    mach_range : (float, float)
        Fitted Mach range; Mach outside is clamped to it.
    alpha_range_deg : (float, float)
        Fitted angle-of-attack range [deg]; outside, the correction continues
        along its tangent.
    twist_range_deg : (float, float)
        Fitted twist range [deg].
    twist_ref_deg : float
        Reference twist [deg]; the correction is zero there.
    statistics : pandas.DataFrame or None
        Goodness of fit per coefficient (see :meth:`report`).
    reference : pandas.DataFrame or None
        The fitted reference coefficients C_0 per condition and α (columns
        ``altitude_ft, mach, alpha_deg, CL, CD, CM``), for figures and residuals.
    source : str
        Where the samples came from.
    method : {"relative", "absolute"}
        How it was fitted (see :func:`fit_winglet`).
    near_weight, width_deg : float or None
        The optimum weighting W [-] and σ [deg] of a relative fit.
    """

    coefficients: FloatArray
    mach_range: tuple[float, float]
    alpha_range_deg: tuple[float, float]
    twist_range_deg: tuple[float, float]
    twist_ref_deg: float
    statistics: pd.DataFrame | None = None
    reference: pd.DataFrame | None = None
    source: str = ""
    method: str = "absolute"
    near_weight: float | None = None
    width_deg: float | None = None
    _horner: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        coef = np.array(self.coefficients, dtype=float)
        if coef.ndim != 4 or coef.shape[0] != len(COEFFICIENTS) or min(coef.shape) < 1:
            raise TableError(f"winglet fit {self.source!r}: coefficients must have the shape "
                             f"(3, m + 1, n, p + 1), got {coef.shape}")
        if not np.all(np.isfinite(coef)):
            raise TableError(f"winglet fit {self.source!r}: non-finite coefficients")
        for name in ("mach_range", "alpha_range_deg", "twist_range_deg"):
            lo, hi = (float(v) for v in getattr(self, name))
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise TableError(f"winglet fit {self.source!r}: {name} must be finite and "
                                 f"increasing, got ({lo}, {hi})")
            object.__setattr__(self, name, (lo, hi))
        ref = float(self.twist_ref_deg)
        lo, hi = self.twist_range_deg
        if not lo - TWIST_TOLERANCE_DEG <= ref <= hi + TWIST_TOLERANCE_DEG:
            raise TableError(f"winglet fit {self.source!r}: twist_ref_deg = {ref:g} outside the "
                             f"fitted twist range {lo:g} ... {hi:g}")
        object.__setattr__(self, "twist_ref_deg", ref)
        if self.method not in ("relative", "absolute"):
            raise TableError(f"winglet fit {self.source!r}: method must be 'relative' or "
                             f"'absolute', got {self.method!r}")
        coef.setflags(write=False)
        object.__setattr__(self, "coefficients", coef)
        # (coefficient x twist power x alpha power, mach power) matrix of delta()
        horner = np.ascontiguousarray(np.moveaxis(coef, 1, 3).reshape(-1, coef.shape[1]))
        horner.setflags(write=False)
        object.__setattr__(self, "_horner", horner)

    def __repr__(self) -> str:
        return (f"WingletFit(source={self.source!r}, orders (mach, twist, alpha) = "
                f"({self.order_mach}, {self.order_twist}, {self.order_alpha}), mach "
                f"{self.mach_range[0]:g}...{self.mach_range[1]:g}, twist_deg "
                f"{self.twist_range_deg[0]:g}...{self.twist_range_deg[1]:g}, "
                f"twist_ref_deg={self.twist_ref_deg:g})")

    @property
    def order_mach(self) -> int:
        """Order m of the Mach polynomial."""
        return self.coefficients.shape[1] - 1

    @property
    def order_twist(self) -> int:
        """Order n of the twist polynomial."""
        return self.coefficients.shape[2]

    @property
    def order_alpha(self) -> int:
        """Order p of the angle-of-attack polynomial."""
        return self.coefficients.shape[3] - 1

    def delta(self, alpha: npt.ArrayLike, mach: npt.ArrayLike, twist_deg: npt.ArrayLike, *,
              policy: str = "raise") -> tuple[FloatArray, ...]:
        """Winglet increments of the wing-body coefficients and their α-derivatives.

        Parameters
        ----------
        alpha : array_like
            Wing-body angle of attack [rad].
        mach : array_like
            Mach number [-]; clamped to :attr:`mach_range`.
        twist_deg : array_like
            Winglet twist ξ [deg]. All three arguments broadcast, so twist may
            carry extra candidate axes (alpha ``(n,)``, twist ``(k, 1)`` gives
            ``(k, n)``).
        policy : {"raise", "clip", "nan"}
            Twist outside :attr:`twist_range_deg`: TableError, clamp, or NaN
            results. A NaN twist raises unless ``"nan"``.

        Returns
        -------
        tuple of ndarray
            ``(dCL, dCD, dCM, dCL_dalpha, dCD_dalpha, dCM_dalpha)`` of the
            broadcast shape; the derivatives are per radian. All are exactly
            zero at ``twist_deg == twist_ref_deg``. NaN in alpha or mach gives
            NaN.
        """
        return self.delta_at(self.twist_terms(mach, twist_deg, policy=policy), alpha)

    def compiled_terms(self) -> tuple[FloatArray, int, int, float, float]:
        """What the compiled :meth:`twist_terms` (:mod:`perfbox.aircraft.winglet.kernel`)
        reads: the Mach-polynomial matrix, the twist and α orders and the Mach range."""
        return (np.ascontiguousarray(self._horner, dtype=float), self.order_twist,
                self.order_alpha, float(self.mach_range[0]), float(self.mach_range[1]))

    def twist_terms(self, mach: npt.ArrayLike, twist_deg: npt.ArrayLike, *,
                    policy: str = "raise") -> TwistTerms:
        """The part of :meth:`delta` that does not depend on α: its polynomial in α at
        each Mach and twist, for :meth:`delta_at` (a trim evaluates many α at one Mach
        and twist). Arguments as :meth:`delta`."""
        if policy not in POLICIES:
            raise TableError(f"winglet policy must be one of {POLICIES}, got {policy!r}")
        mach = np.asarray(mach, dtype=float)
        twist = np.asarray(twist_deg, dtype=float)
        shape = np.broadcast_shapes(mach.shape, twist.shape)
        lo, hi = self.twist_range_deg
        outside = ~((twist >= lo - TWIST_TOLERANCE_DEG) & (twist <= hi + TWIST_TOLERANCE_DEG))
        if policy != "nan" and outside.any():
            if policy == "raise" or np.isnan(twist).any():
                bad = twist[outside | np.isnan(twist)].flat[0]
                raise TableError(f"winglet: twist_deg = {bad:g} outside the fitted range "
                                 f"{lo:g} ... {hi:g} deg ({int(outside.sum())} value(s))")
            twist = np.clip(twist, lo, hi)
        x = twist - self.twist_ref_deg
        n, p = self.order_twist, self.order_alpha
        nan = outside if policy == "nan" and outside.any() else None
        if mach.ndim == 1 and x.shape == mach.shape and compiled.kernel_name() == "numba":
            g = kernel.twist_terms(self._horner, mach, x, n, p, self.mach_range)
            return TwistTerms(g=g, nan=nan)
        # Mach polynomials of every (coefficient, twist power, alpha power) as one matrix
        # product, then laid out as (3, n, p + 1, *mach) with mach padded to ndim
        m = np.clip(mach, *self.mach_range).reshape(1, -1)
        mshape = (1,) * (len(shape) - mach.ndim) + mach.shape
        # sum_k H[:, k] m^k term by term: a handful of elementwise products, no BLAS call
        # (a threaded matrix product is slow and erratic on a busy machine)
        h = self._horner
        q = h[:, :1] * np.ones_like(m)
        power = np.ones_like(m)
        for k in range(1, self.order_mach + 1):
            power = power * m
            q += h[:, k:k + 1] * power
        q = q.reshape((3, n, p + 1, *mshape))
        # Horner in the twist offset for each alpha power (in place: no temporaries)
        g = np.empty((p + 1, 3, *shape))
        for l in range(p + 1):
            acc = g[l]
            np.multiply(q[:, n - 1, l], x, out=acc)
            for j in range(n - 2, -1, -1):
                acc += q[:, j, l]
                acc *= x
        return TwistTerms(g=g, nan=nan)

    def delta_at(self, terms: TwistTerms, alpha: npt.ArrayLike,
                 idx: npt.NDArray[np.intp] | None = None) -> tuple[FloatArray, ...]:
        """:meth:`delta` at angles of attack ``alpha`` [rad] from :meth:`twist_terms` (of flat
        points: those ``idx``, when given, one α each)."""
        alpha = np.asarray(alpha, dtype=float)
        g, nan = terms.g, terms.nan
        if idx is not None:
            g = g[..., idx]
            nan = None if nan is None else nan[..., idx]
        p = self.order_alpha
        shape = np.broadcast_shapes(g.shape[2:], alpha.shape)
        extra = len(shape) - (g.ndim - 2)
        if extra:  # α carries more axes: line the terms up with its trailing ones
            g = g.reshape(g.shape[:2] + (1,) * extra + g.shape[2:])
        alpha_deg = alpha * (1.0 / DEG)
        a = np.clip(alpha_deg, *self.alpha_range_deg)
        value = np.array(np.broadcast_to(g[p], (3, *shape)))
        slope = g[p] * float(p)
        if slope.shape[1:] != shape:
            slope = np.array(np.broadcast_to(slope, (3, *shape)))
        for l in range(p - 1, -1, -1):
            value *= a
            value += g[l]
            if l > 0:
                slope *= a
                slope += g[l] * float(l)
        ext = alpha_deg - a
        if np.any(ext):
            value += slope * ext
        slope *= 1.0 / DEG
        if nan is not None:
            mask = np.broadcast_to(nan, shape)
            value[:, mask] = np.nan
            slope[:, mask] = np.nan
        return (value[0], value[1], value[2], slope[0], slope[1], slope[2])

    def reference_coefficients(self, alpha_deg: float, mach: float) -> tuple[float, float, float]:
        """Fitted (CL, CD, CM) of the reference twist at a data condition (Mach) and α [deg]."""
        ref = self.reference
        if ref is None:
            raise TableError(f"winglet fit {self.source!r} carries no reference coefficients")
        hit = ref[np.isclose(ref["mach"], mach, rtol=0, atol=1e-9)
                  & np.isclose(ref["alpha_deg"], alpha_deg, rtol=0, atol=1e-9)]
        if hit.empty:
            raise TableError(
                f"winglet fit {self.source!r}: no reference at mach={mach:g}, "
                f"alpha_deg={alpha_deg:g}; conditions "
                f"mach = {format_values(np.unique(ref['mach']))}, "
                f"alpha_deg = {format_values(np.unique(ref['alpha_deg']))}")
        row = hit.iloc[0]
        return (float(row["CL"]), float(row["CD"]), float(row["CM"]))

    def predict(self, data: WingletData) -> pd.DataFrame:
        """The samples of ``data`` with ``CL_fit``, ``CL_residual`` = data - fit (and CD, CM)."""
        if self.reference is None:
            raise TableError(f"winglet fit {self.source!r} carries no reference coefficients")
        keys = ["altitude_ft", "mach", "alpha_deg"]
        frame = data.frame.merge(self.reference, on=keys, how="left", suffixes=("", "_0"))
        if frame["CL_0"].isna().any():
            row = frame[frame["CL_0"].isna()].iloc[0]
            raise TableError(f"{data.source}: condition altitude_ft={row['altitude_ft']:g}, "
                             f"mach={row['mach']:g}, alpha_deg={row['alpha_deg']:g} is not "
                             f"one of the fit {self.source!r}")
        deltas = self.delta(frame["alpha_deg"].to_numpy() * DEG, frame["mach"].to_numpy(),
                            frame["twist_deg"].to_numpy(), policy="clip")
        out = data.frame.copy()
        for k, name in enumerate(COEFFICIENTS):
            out[f"{name}_fit"] = frame[f"{name}_0"].to_numpy() + deltas[k]
            out[f"{name}_residual"] = out[name] - out[f"{name}_fit"]
        return out

    def report(self) -> pd.DataFrame:
        """Goodness of fit per coefficient.

        Returns
        -------
        pandas.DataFrame
            Indexed by coefficient (``CL, CD, CM``) with the columns
            ``r2`` (of the coefficient about its mean), ``r2_twist`` (of the
            twist-induced variation: about the mean of each condition and α),
            ``rms_residual``, ``max_abs_residual``, ``n_points``,
            ``n_parameters``.
        """
        if self.statistics is None:
            raise TableError(f"winglet fit {self.source!r} carries no fit statistics")
        return self.statistics.copy()

    def save(self, path: str | Path) -> Path:
        """Write the fit as TOML (floats written to round-trip exactly)."""
        path = Path(path)
        return atomic_write_text(path, _fit_to_toml(self, path))

    @classmethod
    def load(cls, path: str | Path) -> WingletFit:
        """Read a fit written by :meth:`save`."""
        return _fit_from_toml(Path(path))


# --------------------------------------------------------------------------- files


def _toml_value(value: object) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if isinstance(value, list | tuple | np.ndarray):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _fit_to_toml(fit: WingletFit, path: Path) -> str:
    lines = [
        "# Adaptive-winglet correction of the wing-body coefficients (perfbox.aircraft.winglet).",
        "# dC = sum_{i,j,l} a[i][j-1][l] * mach**i * (twist_deg - twist_ref_deg)**j * alpha_deg**l",
        "# for i = 0..order_mach, j = 1..order_twist, l = 0..order_alpha; zero at twist_ref_deg.",
        "# Mach outside mach_range is clamped; alpha outside alpha_range_deg continues",
        "# along the tangent; [reference] holds the coefficients at twist_ref_deg.",
        "# method: 'relative' (increments relative to twist_ref_deg, residuals scaled by the",
        "# reference value, drag samples near each minimum weighted by",
        "# 1 + near_weight exp(-((twist - twist_best)/width_deg)**2)) or 'absolute' (plain).",
        "",
        "[winglet]",
    ]
    src = Path(fit.source)
    if src.is_file():  # written relative to the fit file when beside it, with its hash
        rel = Path(os.path.relpath(src.resolve(), path.resolve().parent))
        name = rel.as_posix() if not rel.as_posix().startswith("..") else str(src)
        lines.append(f"source = {_toml_value(name)}")
        lines.append(f"source_sha256 = {_toml_value(_sha256(src))}")
    else:
        lines.append(f"source = {_toml_value(fit.source)}")
    lines += [
        f"twist_ref_deg = {_toml_value(fit.twist_ref_deg)}",
        f"mach_range = {_toml_value(fit.mach_range)}",
        f"alpha_range_deg = {_toml_value(fit.alpha_range_deg)}",
        f"twist_range_deg = {_toml_value(fit.twist_range_deg)}",
        f"order_mach = {fit.order_mach}",
        f"order_twist = {fit.order_twist}",
        f"order_alpha = {fit.order_alpha}",
        f"method = {_toml_value(fit.method)}",
    ]
    if fit.near_weight is not None and fit.width_deg is not None:
        lines += [f"near_weight = {_toml_value(fit.near_weight)}",
                  f"width_deg = {_toml_value(fit.width_deg)}"]
    for k, name in enumerate(COEFFICIENTS):
        lines += ["", f"[coefficients.{name}]", "a = ["]
        for block in fit.coefficients[k]:
            lines.append("    [" + ", ".join(_toml_value(row) for row in block) + "],")
        lines.append("]")
        if fit.statistics is not None:
            for col, value in fit.statistics.loc[name].items():
                typed = int(value) if str(col).startswith("n_") else float(value)
                lines.append(f"{col} = {_toml_value(typed)}")
    if fit.reference is not None:
        lines += ["", "[reference]"]
        for col in fit.reference.columns:
            lines.append(f"{col} = {_toml_value(fit.reference[col].to_numpy(dtype=float))}")
    return "\n".join(lines) + "\n"


def _fit_from_toml(path: Path) -> WingletFit:
    source = str(path)
    try:
        doc = tomllib.loads(read_text(path, what="winglet fit"))
    except tomllib.TOMLDecodeError as exc:
        raise TableError(f"{source}: cannot read winglet fit ({exc})") from exc
    try:
        head = doc["winglet"]
        coef = np.array([doc["coefficients"][name]["a"] for name in COEFFICIENTS], dtype=float)
        shape = (head["order_mach"] + 1, head["order_twist"], head["order_alpha"] + 1)
        if coef.shape[1:] != shape:
            raise TableError(f"{source}: coefficient arrays of shape {coef.shape[1:]} do not "
                             f"match the orders {shape}")
        stats = pd.DataFrame({name: {k: v for k, v in doc["coefficients"][name].items()
                                     if k != "a"} for name in COEFFICIENTS}).T
        stats.index.name = "coefficient"
        stats = stats.astype({c: int for c in stats.columns if str(c).startswith("n_")})
        return WingletFit(
            coefficients=coef, mach_range=tuple(head["mach_range"]),
            alpha_range_deg=tuple(head["alpha_range_deg"]),
            twist_range_deg=tuple(head["twist_range_deg"]),
            twist_ref_deg=float(head["twist_ref_deg"]),
            statistics=stats if stats.shape[1] else None,
            reference=pd.DataFrame(doc["reference"]) if "reference" in doc else None,
            source=str(head.get("source", source)),
            method=str(head.get("method", "absolute")),
            near_weight=_optional_float(head.get("near_weight")),
            width_deg=_optional_float(head.get("width_deg")))
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, TableError):
            raise
        raise TableError(f"{source}: malformed winglet fit ({exc!r})") from exc


def _optional_float(value: object) -> float | None:
    return None if value is None else float(value)  # type: ignore[arg-type]


def _sha256(path: Path) -> str:
    return hashlib.sha256(read_bytes(path, what="winglet data file")).hexdigest()
