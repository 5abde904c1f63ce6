"""Study files: their parsing and validation, and the scenario sampler.

The definition they produce (:class:`Study` and its parts) is in
:mod:`perfbox.studies.spec`.

A study (TOML file or the same structure as a dict; studies/README.md has the
full description) has the sections ``[study]`` (``name, description, aircraft,
kind = "climb"|"cruise"|"climb_cruise", seed, n_scenarios, strategies,
reference``), ``[run]`` (``integrator, climb_step_ft, accel_step_s,
cruise_step_nmi, chunk_size`` and the flight plan's ``route, wind_file``),
``[report]`` (``example_scenario, max_bar_scenarios, dpi``) and
``[scenario]``, which gives each scenario field (:data:`SCENARIO_FIELDS`: the
``FlightProfile`` fields, ``mass_kg`` or ``mass_lb``, ``isa_dev_K, cg_pct_mac,
cost_index_kg_min`` and the wind) as

- a constant: ``start_alt_ft = 5000``;
- a grid: ``mach = [0.72, 0.75]`` or ``cruise_alt_ft = {start = 30000, stop =
  35000, step = 1000}`` (``stop`` included when on the grid);
- a distribution: ``{distribution = "uniform", low, high}``, ``{distribution =
  "normal", mean, std}`` optionally truncated with ``low``/``high``,
  ``{distribution = "triangular", low, mode, high}``, ``{distribution =
  "lognormal", mu, sigma}`` (of ``ln x``), ``{distribution = "choice", values,
  p}`` or ``{distribution = "empirical", values, weights}`` (or ``file, column,
  weight_column``: a CSV file inside the study's folder).

An optional ``[sampling]`` section (``method = "random"|"lhs"|"sobol"|"halton"``,
``correlated = [fields]``, ``correlation = [[...]]``, ``sobol_indices``) chooses
the design and couples fields (:mod:`perfbox.studies.uncertainty`); an optional
``[wind_error]`` (``altitude_ft = [h1, h2], std_kt, correlation_length_ft``) adds
a forecast error profile to each scenario's tailwind
(:class:`perfbox.studies.spec.WindError`).

Grid fields combine as a Cartesian product in file order (the first varies
slowest), repeated ``n_scenarios`` times per grid point; random fields are drawn
per scenario from one ``numpy.random.Generator(PCG64(seed))``, one vectorised
call per field in alphabetical order (reordering the file changes no draw), or
from the design of ``[sampling]`` (:func:`perfbox.studies.uncertainty.draw_random_fields`).
Fields not given take the ``fly_batch`` defaults. Errors are
:class:`perfbox.errors.StudyError` naming the dotted key
(``scenario.mass_kg.high``), the value and the allowed range; the envelope comes
from the aircraft's ``Airframe`` (CRJ700 public figures by default) and ΔISA is
limited to ±30 K. TOML files are parsed as data only.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from perfbox.aircraft.envelope import Bound, OperatingEnvelope
from perfbox.errors import StudyError
from perfbox.flight.route import Route
from perfbox.flight.wind import load_wind
from perfbox.studies.fields import (
    boolean,
    check_keys,
    dpi,
    fail,
    field_spec,
    integer,
    mapping,
    sampling_options,
    step,
    string,
    wind_error_options,
)
from perfbox.studies.spec import (
    FLIGHT_FIELDS,
    INTEGRATORS,
    MAX_SCENARIOS,
    PROFILE_FIELDS,
    SCENARIO_FIELDS,
    STRATEGIES,
    STUDY_KEYS,
    TOP_KEYS,
    WIND_ERROR_COLUMNS,
    WIND_UNCERTAINTY_FIELDS,
    FieldSpec,
    ReportOptions,
    RunOptions,
    Study,
    StudyKind,
    bound_message,
    field_bounds,
)
from perfbox.studies.uncertainty import (
    LatinHypercube,
    apply_wind_error,
    apply_wind_uncertainty,
    draw_random_fields,
    lhs_design,
)
from perfbox.units import LB

__all__ = ["FLIGHT_FIELDS", "PROFILE_FIELDS", "SCENARIO_FIELDS", "STRATEGIES",
           "FieldSpec", "ReportOptions", "RunOptions", "ScenarioSampler", "Study", "StudyKind",
           "check_envelope", "parse_study", "sample_scenarios"]

CHECK_BLOCK = 100_000
"""Scenarios drawn at a time when a study's drawn values are checked on loading."""


# ----------------------------------------------------------------------------- parsing

def _parse(raw: Mapping[str, Any], *, default_name: str, source: Path | None,
           limits: OperatingEnvelope | None, envelope: bool = True) -> Study:
    check_keys(mapping(raw, "(top level)"), "", TOP_KEYS, ("study", "scenario"))
    head = mapping(raw["study"], "study")
    check_keys(head, "study", STUDY_KEYS, ("kind", "strategies"))
    name = string(head.get("name", default_name), "study.name")
    description = string(head.get("description", ""), "study.description")
    aircraft = string(head.get("aircraft", "crj700"), "study.aircraft")
    kind = StudyKind(string(head["kind"], "study.kind", tuple(StudyKind)))
    seed = integer(head.get("seed", 0), "study.seed", minimum=0)
    n_scenarios = integer(head.get("n_scenarios", 1), "study.n_scenarios", minimum=1)
    strategies = _strategies(head["strategies"])
    reference = string(head.get("reference", "fixed"), "study.reference", STRATEGIES)
    if reference not in strategies:
        raise fail("study.reference", f"{reference!r} is not among study.strategies = "
                    f"{list(strategies)}")

    run = _options(raw, "run", RunOptions(), {
        "integrator": lambda v, k: string(v, k, INTEGRATORS),
        "climb_step_ft": step, "accel_step_s": step, "cruise_step_nmi": step,
        "chunk_size": lambda v, k: integer(v, k, minimum=1),
        "route": lambda v, k: string(v, k), "wind_file": lambda v, k: string(v, k)})
    report = _options(raw, "report", ReportOptions(), {
        "example_scenario": lambda v, k: integer(v, k, minimum=0),
        "max_bar_scenarios": lambda v, k: integer(v, k, minimum=1),
        "dpi": dpi, "uncertainty": boolean})
    scenario = mapping(raw["scenario"], "scenario")
    check_keys(scenario, "scenario", SCENARIO_FIELDS)
    fields = tuple(field_spec(field, value, source) for field, value in scenario.items())
    study = Study(name=name, description=description, aircraft=aircraft, kind=kind,
                  seed=seed, n_scenarios=n_scenarios, strategies=strategies,
                  reference=reference, run=run, report=report, fields=fields,
                  limits=limits, source=source, sampling=sampling_options(raw, fields),
                  wind_error=wind_error_options(raw))
    _check_structure(study)
    if envelope:
        check_envelope(study)
    return study


def _options(raw: Mapping[str, Any], section: str, defaults: Any,
             parsers: Mapping[str, Callable[[Any, str], Any]]) -> Any:
    table = mapping(raw.get(section, {}), section)
    check_keys(table, section, tuple(parsers))
    given = {name: parse(table[name], f"{section}.{name}")
             for name, parse in parsers.items() if name in table}
    return replace(defaults, **given)


def _strategies(value: Any) -> tuple[str, ...]:
    if not isinstance(value, list):
        raise fail("study.strategies", f"expected a list of strategy names, got {value!r}")
    names = tuple(string(v, f"study.strategies[{i}]", STRATEGIES)
                  for i, v in enumerate(value))
    for i, name in enumerate(names):
        if name in names[:i]:
            raise fail(f"study.strategies[{i}]", f"{name!r} is listed twice")
    if len(names) < 2:
        raise fail("study.strategies", f"{list(names)} needs the reference and at least one "
                    "other strategy to compare")
    return names


def _check_structure(study: Study) -> None:
    names = [f.name for f in study.fields]
    if ("mass_kg" in names) == ("mass_lb" in names):
        raise fail("scenario.mass_kg", "give exactly one of scenario.mass_kg and "
                    "scenario.mass_lb")
    if study.total_scenarios > MAX_SCENARIOS:
        raise fail("study.n_scenarios", f"{study.grid_size} grid points × "
                    f"{study.n_scenarios} = {study.total_scenarios} scenarios (at most "
                    f"{MAX_SCENARIOS})")
    if study.n_scenarios > 1 and not any(f.is_random for f in study.fields):
        raise fail("study.n_scenarios", f"{study.n_scenarios} draws per grid point but no "
                    "scenario field is random: every draw would repeat the same scenario")
    if any(study.field(name) is not None for name in WIND_UNCERTAINTY_FIELDS):
        if study.run.wind_file:
            raise fail("scenario.wind_scale", "wind_scale and wind_direction_deg act on the "
                        "wind columns; fly_batch takes one wind file for all scenarios")
        if study.field("wind_tail_kt") is None and study.field("wind_cross_kt") is None:
            raise fail("scenario.wind_scale", "wind_scale and wind_direction_deg need a "
                        "wind_tail_kt or wind_cross_kt to act on")
    if study.wind_error is not None:
        if study.run.wind_file:
            raise fail("wind_error", "acts on the wind columns; fly_batch takes one wind "
                        "file for all scenarios")
        if study.sampling.sobol_indices:
            raise fail("wind_error", "its two correlated errors break the independent inputs "
                        "of a Saltelli design (sampling.sobol_indices)")
    cruise = study.field("cruise_distance_km")
    total = study.field("total_distance_km")
    if study.kind is StudyKind.CLIMB:
        if cruise is not None and any(v != 0.0 for _, v in cruise.extremes()):
            raise fail("scenario.cruise_distance_km", "must be 0 in a study of kind "
                        "'climb' (use kind 'climb_cruise' to fly a cruise)")
        if total is not None:
            raise fail("scenario.total_distance_km", "is not allowed in a study of kind "
                        "'climb' (use kind 'climb_cruise')")
    if study.run.route:
        if study.kind is StudyKind.CLIMB:
            raise fail("run.route", "needs a study of kind 'cruise' or 'climb_cruise' (the "
                        "cruise ends at the route's last waypoint)")
        if total is not None:
            raise fail("scenario.total_distance_km", "is set by run.route (the route's "
                        "length); leave it out")
    elif study.kind is not StudyKind.CLIMB and total is None and (
            cruise is None or min(v for _, v in cruise.extremes()) <= 0.0):
        raise fail("scenario.cruise_distance_km", f"a study of kind {study.kind.value!r} "
                    "needs cruise_distance_km > 0 or a total_distance_km")
    _check_files(study)


def _check_files(study: Study) -> None:
    """Read the route and wind files once, so that a bad one fails the study check."""

    for option, read in (("route", Route.from_csv), ("wind_file", load_wind)):
        path = study.file(option)
        if path is None:
            continue
        try:
            model = read(path)
        except ValueError as exc:
            raise fail(f"run.{option}", str(exc)) from exc
        if option == "wind_file" and model.needs_course and not study.run.route:
            raise fail("run.wind_file", "a wind given as a vector (direction_deg, speed_kt) "
                        "needs run.route to resolve it against the track")


def check_envelope(study: Study) -> None:
    """Raise :class:`StudyError` when a scenario spec can leave the envelope."""
    if study.limits is None:
        return
    bounds = field_bounds(study.limits)
    for spec in study.fields:
        for key, value in spec.extremes():
            _check_bound(key, spec.name, value, bounds[spec.name], study.limits)


def _check_bound(key: str, name: str, value: float, bound: Bound,
                 envelope: OperatingEnvelope, what: str = "") -> None:
    if not bound.contains(value):
        raise fail(key, f"{what}{bound_message(envelope, name, value)}")


def parse_study(raw: Mapping[str, Any], *, path: Path | None = None,
                limits: OperatingEnvelope | None = None, envelope: bool = True) -> Study:
    """Validate a parsed study structure.

    Parameters
    ----------
    raw : mapping
        The study's sections (``study, run, report, scenario``).
    path : pathlib.Path, optional
        The file it came from (its stem is the default study name).
    limits : OperatingEnvelope, optional
        The envelope of the study's aircraft (``Aircraft.envelope``).
    envelope : bool
        Check the scenario values against the envelope (False, or no
        ``limits``: the structure only).

    Returns
    -------
    Study

    Raises
    ------
    StudyError
        Naming the dotted key, the value and the allowed range or choices.
    """
    study = _parse(raw, default_name="study" if path is None else path.stem, source=path,
                   limits=limits, envelope=envelope and limits is not None)
    untruncated = any(_unbounded(f) for f in study.fields) or any(
        study.field(name) is not None for name in WIND_UNCERTAINTY_FIELDS) or (
        study.wind_error is not None)
    if envelope and limits is not None and untruncated:
        for _ in ScenarioSampler(study).blocks(CHECK_BLOCK):  # the drawn values of
            pass                                            # unbounded distributions
    return study


# --------------------------------------------------------------------------- sampling

def sample_scenarios(study: Study, *, max_scenarios: int | None = None) -> pd.DataFrame:
    """Draw the study's scenarios.

    Parameters
    ----------
    study : Study
    max_scenarios : int, optional
        Keep only the first N scenarios (the draws are those of the full study).

    Returns
    -------
    pandas.DataFrame
        One row per scenario, index ``scenario_id`` (0, 1, ...), a column per given
        field in file order (``mass_kg`` is added after ``mass_lb`` when the mass is
        given in pounds; the effective wind columns after the fields when the wind
        is uncertain; then the forecast errors of ``[wind_error]``). Deterministic
        for a given seed; :class:`ScenarioSampler` draws any range of these rows alone.
    """
    if max_scenarios is not None and max_scenarios < 1:
        raise StudyError(f"max_scenarios: {max_scenarios} must be >= 1")
    n = study.total_scenarios if max_scenarios is None else min(max_scenarios,
                                                                study.total_scenarios)
    return ScenarioSampler(study).block(0, n)


class ScenarioSampler:
    """The scenarios of a study drawn by index range: ``block(first, stop)`` equals
    rows ``first`` to ``stop`` of the whole table, without drawing the others
    (:func:`perfbox.studies.uncertainty.draw_random_fields`; a Latin hypercube is
    drawn whole once, at the first block, and kept: 4 bytes per scenario and
    random field)."""

    def __init__(self, study: Study) -> None:
        self.study = study
        self.n = study.total_scenarios
        self._lhs: LatinHypercube | None = None
        self._bounds = {} if study.limits is None else field_bounds(study.limits)

    def prepare(self) -> None:
        """Draw what is drawn whole (a Latin hypercube), if not done yet."""
        study = self.study
        if (study.sampling.method == "lhs" and self._lhs is None
                and (study.random_fields or study.wind_error is not None)):
            self._lhs = lhs_design(study, self.n)

    def release(self) -> None:
        """Free what :meth:`prepare` drew (a later block draws it again, the same)."""
        self._lhs = None

    def block(self, first: int, stop: int) -> pd.DataFrame:
        """Scenarios ``first`` to ``stop`` (excluded), index ``scenario_id``.

        Raises
        ------
        StudyError
            A drawn value of an unbounded distribution (or a derived wind)
            outside the envelope, naming the scenario.
        """
        study = self.study
        if not 0 <= first < stop <= self.n:
            raise StudyError(f"scenarios {first} to {stop} are outside the study's "
                             f"{self.n} scenarios")
        m = stop - first
        ids = np.arange(first, stop)
        columns: dict[str, np.ndarray] = {}
        grids = [f for f in study.fields if f.is_grid]
        if grids:
            points = np.unravel_index(ids // study.n_scenarios // study.design_blocks,
                                      tuple(len(f.values) for f in grids))
            for spec, index in zip(grids, points, strict=True):
                columns[spec.name] = np.asarray(spec.values, dtype=float)[index]
        self.prepare()
        columns.update(draw_random_fields(study, self.n, first, stop, lhs=self._lhs))
        for spec in study.fields:
            if spec.kind == "constant":
                columns[spec.name] = np.full(m, spec.values[0])
        apply_wind_uncertainty(columns, m)
        turned = "wind_scale" in columns or "wind_direction_deg" in columns
        if study.wind_error is not None:
            apply_wind_error(columns, study.wind_error, m)
        derived = (("wind_tail_kt", "wind_cross_kt", "wind_gradient_kt_per_ft")
                   if turned or study.wind_error is not None else ())
        if study.limits is not None:
            for name in dict.fromkeys([*(f.name for f in study.fields if _unbounded(f)),
                                       *(d for d in derived if d in columns)]):
                _check_draws(name, columns[name], self._bounds[name], study.limits, first)
        ordered: dict[str, np.ndarray] = {}
        for spec in study.fields:
            ordered[spec.name] = columns[spec.name]
            if spec.name == "mass_lb":
                ordered["mass_kg"] = columns["mass_lb"] * LB
        for name in (*derived, *(WIND_ERROR_COLUMNS if study.wind_error else ())):
            if name in columns and name not in ordered:
                ordered[name] = columns[name]
        return pd.DataFrame(ordered, index=pd.RangeIndex(first, stop, name="scenario_id"))

    def blocks(self, size: int) -> Iterator[pd.DataFrame]:
        """Every scenario, ``size`` at a time."""
        for first in range(0, self.n, size):
            yield self.block(first, min(first + size, self.n))


def _unbounded(spec: FieldSpec) -> bool:
    """Whether a spec's extremes do not bound its draws (they are checked one by one)."""
    return spec.kind == "lognormal" or (spec.kind == "normal" and (spec.low is None
                                                                   or spec.high is None))


def _check_draws(name: str, draws: np.ndarray, bound: Bound,
                 envelope: OperatingEnvelope, first: int = 0) -> None:
    bad = ~bound.contains(draws)
    if bad.any():
        i = int(np.argmax(bad))
        _check_bound(f"scenario.{name}", name, float(draws[i]), bound, envelope,
                     what=f"drawn value (scenario {first + i}; bound the distribution): ")
