"""The definition of a study: its constants and frozen dataclasses.

:class:`Study` is a validated study (:func:`perfbox.studies.sampling.parse_study` builds
one from a study file); its parts are :class:`FieldSpec` (one scenario field:
a constant, a grid or a distribution), :class:`RunOptions`,
:class:`ReportOptions` and the operating envelope it was checked against.
The file schema is in studies/README.md.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any

from perfbox.aircraft.envelope import Bound, OperatingEnvelope
from perfbox.errors import FileAccessError, StudyError
from perfbox.files import read_bytes, resolve_inside
from perfbox.flight import inputs as flight_inputs
from perfbox.flight.sweep import Integrator
from perfbox.resources import data_dir
from perfbox.trim.twist import Strategy
from perfbox.units import LB

STRATEGIES = tuple(s.value for s in Strategy)
"""Winglet strategy names understood by ``fly_batch`` (:class:`perfbox.trim.twist.Strategy`)."""

PROFILE_FIELDS = tuple(name for name in flight_inputs.PROFILE_FIELDS if name != "step_climbs")
"""The profile fields a scenario can give (the number-valued ones of ``FlightProfile``)."""
FLIGHT_FIELDS = (*PROFILE_FIELDS,
                 *(name for name in flight_inputs.SCENARIO_DEFAULTS if name != "strategy"))
"""Scenario columns passed to ``fly_batch`` (besides ``strategy``)."""
WIND_UNCERTAINTY_FIELDS = ("wind_scale", "wind_direction_deg")
"""Fields that scale and turn the study's wind columns (:func:`apply_wind_uncertainty`)."""
SCENARIO_FIELDS = (*FLIGHT_FIELDS, "mass_lb", *WIND_UNCERTAINTY_FIELDS)
"""Fields a study's ``[scenario]`` section may give."""

INTEGRATORS = tuple(i.value for i in Integrator)
"""Quadratures of the segment sweeps (:class:`perfbox.flight.sweep.Integrator`)."""
MAX_SCENARIOS = 1_000_000
"""Largest number of scenarios a study may define (checked from the grid sizes and
``n_scenarios`` before anything is allocated; a million scenarios' statistics hold ~0.2 GB)."""

TOP_KEYS = ("study", "run", "report", "scenario", "sampling", "wind_error")
"""Sections of a study file."""
STUDY_KEYS = ("name", "description", "aircraft", "kind", "seed", "n_scenarios",
               "strategies", "reference")
DISTRIBUTION_KEYS = {
    "uniform": ("distribution", "low", "high"),
    "normal": ("distribution", "mean", "std", "low", "high"),
    "choice": ("distribution", "values", "p"),
    "triangular": ("distribution", "low", "mode", "high"),
    "lognormal": ("distribution", "mu", "sigma"),
    "empirical": ("distribution", "values", "weights", "file", "column", "weight_column"),
}
SAMPLING_METHODS = ("random", "lhs", "sobol", "halton")
"""``sampling.method``: plain Monte Carlo, Latin hypercube, Sobol or Halton (scrambled)."""
SAMPLING_KEYS = ("method", "sobol_indices", "correlated", "correlation")
WIND_ERROR_KEYS = ("altitude_ft", "std_kt", "correlation_length_ft")
WIND_ERROR_COLUMNS = ("wind_error_low_kt", "wind_error_high_kt")
"""The sampled forecast errors of the tailwind at the two levels of ``[wind_error]``."""


class StudyKind(StrEnum):
    """What a study compares."""

    CLIMB = "climb"
    CRUISE = "cruise"
    CLIMB_CRUISE = "climb_cruise"


ENVELOPE_QUANTITIES = {
    "start_alt_ft": "altitude_ft", "accel_alt_ft": "altitude_ft", "cruise_alt_ft": "altitude_ft",
    "cas1_kt": "cas_kt", "cas2_kt": "cas_kt", "mach": "mach", "mass_kg": "mass_kg",
    "descent_cas_kt": "cas_kt", "descent_cas1_kt": "cas_kt", "descent_decel_alt_ft": "altitude_ft",
    "isa_dev_K": "isa_dev_K", "cg_pct_mac": "cg_pct_mac", "wind_tail_kt": "wind_kt",
    "wind_cross_kt": "wind_kt", "wind_gradient_kt_per_ft": "wind_gradient_kt_per_ft",
}
"""Scenario fields limited by the aircraft's operating envelope, and the quantity each is."""
_SANITY = {
    "accel_vs_fpm": Bound(0.0, math.inf, "ft/min", low_open=True),
    "accel_dvdt_kt_per_s": Bound(0.0, math.inf, "kt/s", low_open=True),
    "cruise_distance_km": Bound(0.0, math.inf, "km"),
    "total_distance_km": Bound(0.0, math.inf, "km", low_open=True),
    "cost_index_kg_min": Bound(0.0, math.inf, "kg/min"),
    "wind_scale": Bound(0.0, 5.0, "-"),
    "wind_direction_deg": Bound(-360.0, 360.0, "deg"),
    "twist_rate_deg_per_s": Bound(0.0, math.inf, "deg/s", low_open=True),
    "twist_min_deg": Bound(-math.inf, math.inf, "deg"),
    "twist_max_deg": Bound(-math.inf, math.inf, "deg"),
    "pilot_delay_s": Bound(0.0, flight_inputs.MAX_DELAY_S, "s"),
    "destination_elevation_ft": Bound(-2000.0, 20000.0, "ft"),
    "descent_decel_vs_fpm": Bound(-6000.0, 0.0, "ft/min"),
    "approach_alt_agl_ft": Bound(0.0, 10000.0, "ft"),
    "approach_path_deg": Bound(1.0, 6.0, "deg"),
}


def field_bounds(envelope: OperatingEnvelope) -> dict[str, Bound]:
    """The allowed range of every scenario field: the envelope's, or a physical one."""
    limits = envelope.bounds()
    out = {name: limits[quantity] for name, quantity in ENVELOPE_QUANTITIES.items()}
    mass = limits["mass_kg"]
    out["mass_lb"] = Bound(mass.low / LB, mass.high / LB, "lb")
    out.update(_SANITY)
    return out


def bound_message(envelope: OperatingEnvelope, name: str, value: float) -> str:
    """Why ``value`` of scenario field ``name`` is refused (the envelope's own words)."""
    if name in ENVELOPE_QUANTITIES:
        return envelope.message(name, value, ENVELOPE_QUANTITIES[name])
    if name == "mass_lb":
        return envelope.message("mass_kg", value * LB) + f" (mass_lb = {value:g} lb)"
    return f"{name} = {value:g} is outside {_SANITY[name].text()}"


@dataclass(frozen=True)
class FieldSpec:
    """How one scenario field is given: constant, grid or distribution."""

    name: str
    kind: str  # "constant" | "grid" | one of DISTRIBUTION_KEYS
    values: tuple[float, ...] = ()
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None
    p: tuple[float, ...] | None = None
    mode: float | None = None  # triangular
    mu: float | None = None  # lognormal: mean of ln x
    sigma: float | None = None  # lognormal: standard deviation of ln x
    range_form: bool = False  # grid given as {start, stop, step}

    @property
    def is_grid(self) -> bool:
        return self.kind == "grid"

    @property
    def is_random(self) -> bool:
        return self.kind in DISTRIBUTION_KEYS

    def extremes(self) -> list[tuple[str, float]]:
        """Return ``(dotted key, value)`` pairs that bound what this spec can produce."""
        key = f"scenario.{self.name}"
        if self.kind == "constant":
            return [(key, self.values[0])]
        if self.kind == "grid":
            if self.range_form:
                return [(f"{key}.start", self.values[0]), (f"{key}.stop", self.values[-1])]
            return [(f"{key}[{i}]", v) for i, v in enumerate(self.values)]
        if self.kind in ("choice", "empirical"):
            return [(f"{key}.values[{i}]", v) for i, v in enumerate(self.values)]
        if self.kind == "lognormal":
            return [(f"{key}.median", math.exp(float(self.mu)))]  # type: ignore[arg-type]
        pairs = [(f"{key}.{side}", v) for side, v in (("low", self.low), ("high", self.high))
                 if v is not None]
        if self.kind == "normal":
            pairs.append((f"{key}.mean", float(self.mean)))  # type: ignore[arg-type]
        return pairs

    def definition(self) -> dict[str, Any]:
        """Return the spec as plain data (used for the content hash)."""
        return {k: v for k, v in asdict(self).items() if k != "name" and v is not None}


@dataclass(frozen=True)
class RunOptions:
    """Options passed to ``fly_batch`` and the chunk size of a run.

    ``route`` is a shipped route's name (``studies/routes/<name>.csv``) or a
    route file, ``wind_file`` a shipped wind's name (``studies/winds/<name>.csv``)
    or a wind file (:func:`perfbox.flight.wind.load_wind`); paths are relative to the
    study file and must lie inside its folder (:meth:`Study.file`). ``""``
    means none.
    """

    integrator: str = "trapezoidal"
    climb_step_ft: float = 1000.0
    accel_step_s: float = 2.0
    cruise_step_nmi: float = 25.0
    chunk_size: int = 100
    route: str = ""
    wind_file: str = ""


@dataclass(frozen=True)
class SamplingOptions:
    """How the random fields are drawn (:mod:`perfbox.studies.uncertainty`).

    ``correlated`` names fields whose uniforms are coupled by a Gaussian copula
    with the correlation matrix ``correlation`` (rows in the order of
    ``correlated``); ``sobol_indices`` (method ``"sobol"`` only) lays the
    scenarios out as a Saltelli design, ``n_scenarios × (d + 2)`` of them for
    ``d`` random fields, so that Sobol indices can be estimated.
    """

    method: str = "random"
    sobol_indices: bool = False
    correlated: tuple[str, ...] = ()
    correlation: tuple[tuple[float, ...], ...] = ()

    @property
    def is_default(self) -> bool:
        return self == SamplingOptions()


@dataclass(frozen=True)
class WindError:
    """The forecast error of the tailwind, a Gaussian profile in altitude.

    The error ``e(h)`` [kt] added to each scenario's forecast tailwind is zero-mean
    normal with standard deviation ``std_kt[k]`` at the two levels
    ``altitude_ft[k]`` and correlation ``ρ = exp(−|h₂ − h₁| / L)`` between them
    (an exponential vertical correlation of length ``L`` =
    ``correlation_length_ft``); between and beyond the levels it is linear in
    altitude, as the per-scenario wind of ``fly_batch`` is (tail + gradient · h).
    """

    altitude_ft: tuple[float, float]
    std_kt: tuple[float, float]
    correlation_length_ft: float

    @property
    def correlation(self) -> float:
        """``ρ`` between the errors at the two levels [-]."""
        low, high = self.altitude_ft
        return math.exp(-(high - low) / self.correlation_length_ft)

    def weight(self, altitude_ft: Any) -> Any:
        """The weight ``w = (h − h₁) / (h₂ − h₁)`` of the upper level's error at ``h`` [-]."""
        low, high = self.altitude_ft
        return (altitude_ft - low) / (high - low)

    def variance(self, altitude_ft: Any) -> Any:
        """The closed-form variance of ``e(h)`` [kt²]:
        ``(1 − w)² σ₁² + w² σ₂² + 2 w (1 − w) ρ σ₁ σ₂``."""
        w = self.weight(altitude_ft)
        s1, s2 = self.std_kt
        return ((1 - w) ** 2 * s1 ** 2 + w ** 2 * s2 ** 2
                + 2 * w * (1 - w) * self.correlation * s1 * s2)


@dataclass(frozen=True)
class ReportOptions:
    """Presentation options of a study report."""

    example_scenario: int = 0
    max_bar_scenarios: int = 100
    dpi: int = 110
    uncertainty: bool = False  # intervals, convergence, sensitivity (perfbox.studies.analysis)


@dataclass(frozen=True)
class Study:
    """A validated study definition (see the module docstring for the file schema)."""

    name: str
    description: str
    aircraft: str
    kind: StudyKind
    seed: int
    n_scenarios: int
    strategies: tuple[str, ...]
    reference: str
    run: RunOptions
    report: ReportOptions
    fields: tuple[FieldSpec, ...]
    limits: OperatingEnvelope | None
    source: Path | None = None
    sampling: SamplingOptions = SamplingOptions()
    wind_error: WindError | None = None

    @property
    def grid_size(self) -> int:
        """Number of grid points (product of the grid fields' sizes)."""
        return math.prod(len(f.values) for f in self.fields if f.is_grid)

    @property
    def random_fields(self) -> tuple[FieldSpec, ...]:
        """The random fields in alphabetical order (the columns of the design)."""
        return tuple(sorted((f for f in self.fields if f.is_random), key=lambda f: f.name))

    @property
    def design_dimensions(self) -> int:
        """Columns of the design: a random field each, and two for a ``wind_error``."""
        return len(self.random_fields) + (0 if self.wind_error is None else 2)

    @property
    def design_blocks(self) -> int:
        """Scenarios per draw: ``d + 2`` in a Saltelli design, else 1."""
        if self.sampling.sobol_indices:
            return len(self.random_fields) + 2
        return 1

    @property
    def total_scenarios(self) -> int:
        """Number of scenarios the study defines (before ``max_scenarios``)."""
        return self.grid_size * self.n_scenarios * self.design_blocks

    def field(self, name: str) -> FieldSpec | None:
        """Return the spec of a scenario field, or None when it is not given."""
        return next((f for f in self.fields if f.name == name), None)

    def file(self, option: str) -> Path | None:
        """The file of ``run.route`` or ``run.wind_file`` (None when not given).

        A bare name (no ``/``, no ``.csv``) is a shipped file
        (``studies/routes/<name>.csv``, ``studies/winds/<name>.csv``); other
        values are paths relative to the study file's folder and must stay
        inside it. A study given as data (no file) takes its paths as given,
        as :meth:`perfbox.Route.from_csv` does; either way the file is read
        safely (:mod:`perfbox.files`).

        Raises
        ------
        StudyError
            If the path resolves outside that folder (``..``, an absolute path
            elsewhere, a symbolic link pointing out).
        """
        value = getattr(self.run, option)
        if not value:
            return None
        if "/" not in value and "\\" not in value and not value.endswith(".csv"):
            folder = "routes" if option == "route" else "winds"
            return data_dir("studies") / folder / f"{value}.csv"
        if self.source is None:  # given as data: no folder to hold it to
            return Path(value)
        base = self.source.parent
        try:
            return resolve_inside(value, base, what=f"run.{option} file")
        except FileAccessError as exc:
            raise StudyError(f"run.{option}: {exc}") from None

    def definition(self) -> dict[str, Any]:
        """Return what determines the flights, as plain data (hashed for resume).

        The route and wind files enter by their content (SHA-256), not their name.
        """
        run = self.run
        files = {}
        for option in ("route", "wind_file"):
            path = self.file(option)
            if path is not None:
                data = read_bytes(path, what=f"run.{option} file")
                files[option] = hashlib.sha256(data).hexdigest()
        extra: dict[str, Any] = ({} if self.sampling.is_default
                                 else {"sampling": asdict(self.sampling)})
        if self.wind_error is not None:
            extra["wind_error"] = asdict(self.wind_error)
        return {
            **extra,
            "aircraft": self.aircraft, "seed": self.seed, "n_scenarios": self.n_scenarios,
            "strategies": list(self.strategies),
            "run": {"integrator": run.integrator, "climb_step_ft": run.climb_step_ft,
                    "accel_step_s": run.accel_step_s, "cruise_step_nmi": run.cruise_step_nmi,
                    **files},
            "scenario": {f.name: f.definition() for f in self.fields},
        }

    @property
    def content_hash(self) -> str:
        """SHA-256 of :meth:`definition` (name, description, kind, reference,
        chunk size and report options change no flight and are left out)."""
        text = json.dumps(self.definition(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()
