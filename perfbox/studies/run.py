"""Study runs: fly every scenario × strategy, compare against the reference, report.

A study (schema and sampling in :mod:`perfbox.studies.sampling`) defines scenarios; each
is flown once per strategy with :func:`perfbox.flight.profile.fly_batch` (one call per
chunk of ``run.chunk_size`` scenarios, all strategies together). Per scenario the
differences to the reference strategy are

    Δx = x(strategy) − x(reference),    Δx% = 100 Δx / x(reference),

for the quantities of the study's kind (:func:`perfbox.studies.report.metrics_for`:
the climb time, ground distance and fuel of a climb study; the cruise time,
distance, fuel and fuel per distance of a cruise study; the flight totals, and
the cost with ``min_cost``, of a climb–cruise study). Only runs with status
``"ok"`` whose reference run is also ``"ok"`` are compared; the others (status
``"failed"`` or ``"ceiling"``) are listed in ``StudyResult.failures`` with their
reason and never stop the rest. When ``fly_batch`` raises for a chunk, each
half of the chunk is retried on its own, down to single runs, so that only the
runs that raise fail (about 2 log2(n) extra calls per such run, instead of n
for a one-by-one retry, which matters because a ``fly_batch`` call costs
nearly as much for one run as for hundreds).

The summary has, per strategy and quantity (rows ``Δt [s], Δt [%], Δd [km],
Δd [%], Δfuel [kg], Δfuel [%]``...), the number of compared scenarios, mean,
sample standard deviation (ddof = 1), min, max and the 2.5 / 97.5 % percentiles
(linear interpolation, as ``pandas.Series.quantile``).

Execution. Each chunk's scenarios are drawn when it is reached
(:class:`perfbox.studies.sampling.ScenarioSampler`, the same rows as the whole
table); the chunks run in this process, on a local process pool (``workers``)
or on a Dask cluster (``executor="dask"``) with identical results
(:mod:`perfbox.studies.execution`); a chunk whose task raises is retried once,
then recorded as failed runs. Each finished chunk is compared and its
differences kept column by column (:mod:`perfbox.studies.columns`), from which
the statistics and the figures are made, so that with an output directory the
memory held does not grow with the runs' table; ``StudyResult.results`` reads
the stored chunks when asked. Once the statistics and the figures' data are
made, the columns (and a Latin hypercube's strata) are freed, before
``results.csv`` is written and the figures are drawn in processes forked from
the run, which therefore do not share them.

Output directory and resume. With ``out=DIR`` each chunk is written as soon as it
is flown (``DIR/chunks/scenarios_<first>-<stop>.parquet``, or ``.csv`` without
pyarrow, atomically), beside
``DIR/study.json`` which records the study's content hash (everything that
changes a flight: aircraft, seed, scenario fields, strategies, run options). A
rerun with the same ``DIR`` reuses every complete chunk whose inputs match and
flies the rest, so an interrupted run ends with the same results as an
uninterrupted one. If ``DIR`` holds results of a study with another hash the run
is refused (:class:`StudyError`) unless ``force=True``, which discards the old
chunks and starts again. The final files are ``results.csv`` (a row per scenario
× strategy: inputs, outputs and Δ columns; the scenario field
``cruise_distance_km``, named like an output, appears as
``input_cruise_distance_km``; a study that descends to a destination adds the
descent, trip and TOD columns of ``fly_batch`` and their differences
``delta_trip_fuel_kg`` …), ``summary.csv``, ``report.md``,
``report.html`` (self-contained) and one PNG per figure.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from perfbox import files
from perfbox.aircraft.model import load_aircraft
from perfbox.errors import FileAccessError, StudyError
from perfbox.flight.profile import fly_batch as real_fly_batch
from perfbox.plots.figures import FigureSet
from perfbox.resources import data_dir
from perfbox.studies import analysis, report
from perfbox.studies import figures as figs
from perfbox.studies.columns import Collector, ResultColumns, summarize_columns
from perfbox.studies.execution import Chunk, run_chunks
from perfbox.studies.flights import FlyBatch, flight_frame, flight_options
from perfbox.studies.outputs import (
    FLIGHT_OUTPUTS,
    HISTORIES,
    ResultsCsv,
    _load_chunk,
    _prepare,
    stored_chunk,
    write_chunk,
)
from perfbox.studies.report import compare, metrics_for, summarize
from perfbox.studies.result import (
    StudyResult,
    compared_strategies,
    study_metrics,
)
from perfbox.studies.sampling import (
    ScenarioSampler,
    Study,
    StudyKind,
    parse_study,
    sample_scenarios,
)
from perfbox.studies.spec import WIND_ERROR_COLUMNS

__all__ = ["FLIGHT_OUTPUTS", "Study", "StudyResult", "compare", "expand_runs", "load_study",
           "metrics_for", "read_study_file", "run_study", "sample_scenarios", "summarize"]

Progress = Callable[[int, int], None]
"""``progress(done, total)``, called after every chunk."""


# --------------------------------------------------------------------------- loading

def read_study_file(path: str | Path) -> tuple[dict[str, Any], Path]:
    """Read a study TOML file (as data only, through :func:`perfbox.files.read_text`).

    A bare name (a string without a path separator or suffix, such as
    ``winglet_climb_50``) is always a shipped study, whatever the working
    directory holds; a file is given by a path (``my_study.toml``,
    ``./studies/x.toml``, a :class:`pathlib.Path`).
    """
    candidate = Path(path)
    if isinstance(path, str) and candidate.suffix == "" and len(candidate.parts) == 1 \
            and path not in (".", ".."):
        candidate = data_dir("studies") / f"{candidate.name}.toml"
        if not candidate.is_file():
            shipped = sorted(p.stem for p in data_dir("studies").glob("*.toml"))
            raise StudyError(f"no shipped study {path!r} (shipped: {', '.join(shipped)}); give a "
                             "study file by its path (my_study.toml, ./dir/x.toml)")
    if not candidate.exists():
        raise StudyError(f"study file not found: {path}")
    try:
        text = files.read_text(candidate, what="study file")
    except FileAccessError as exc:
        raise StudyError(str(exc)) from None
    try:
        return tomllib.loads(text), candidate
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"{candidate}: not a valid TOML file: {exc}") from None


def load_study(source: str | Path | Mapping[str, Any], *, aircraft: Any = None) -> Study:
    """Read and validate a study.

    Parameters
    ----------
    source : str, pathlib.Path or mapping
        A study TOML file (or a shipped study's name), or its parsed structure.
    aircraft : Aircraft, optional
        The aircraft whose operating envelope (``Aircraft.envelope``) the
        scenario values are checked against. Default: the study's aircraft,
        from :func:`perfbox.aircraft.load_aircraft`.

    Returns
    -------
    Study

    Raises
    ------
    StudyError
        Naming the dotted key, the value and the allowed range or choices.
    """
    return _resolve(source, aircraft)[0]


def expand_runs(study: Study, scenarios: pd.DataFrame) -> pd.DataFrame:
    """Return one row per scenario × strategy.

    The index ``run_id`` is ``scenario_id * len(strategies) + strategy position``;
    the columns are ``scenario_id``, ``strategy`` and the scenario's fields.
    """
    n_strat = len(study.strategies)
    ids = np.repeat(scenarios.index.to_numpy(), n_strat)
    runs = scenarios.loc[ids].reset_index()
    runs.insert(1, "strategy", np.tile(np.asarray(study.strategies, dtype=object),
                                       len(scenarios)))
    runs["strategy"] = runs["strategy"].astype(str)
    positions = np.tile(np.arange(n_strat), len(scenarios))
    runs.index = pd.Index(ids * n_strat + positions, name="run_id")
    return runs


# --------------------------------------------------------------------------- running

def _resolve(source: str | Path | Mapping[str, Any] | Study,
             aircraft: Any) -> tuple[Study, Any]:
    """Validate a study (structure first, then against the aircraft's envelope)."""
    if isinstance(source, Study):
        return source, (_load_aircraft(source.aircraft)
                        if aircraft is None else aircraft)
    if isinstance(source, Mapping):
        raw, path = source, None
    else:
        raw, path = read_study_file(source)
    structure = parse_study(raw, path=path, envelope=False)  # fail fast, nothing loaded
    if aircraft is None:
        aircraft = _load_aircraft(structure.aircraft)
    return parse_study(raw, path=path, limits=aircraft.envelope), aircraft


def _load_aircraft(name: str) -> Any:
    try:
        return load_aircraft(name)
    except (OSError, ValueError) as exc:
        raise StudyError(f"study.aircraft: cannot load {name!r}: {exc}") from exc


def run_study(study: str | Path | Mapping[str, Any] | Study, *, out: str | Path | None = None,
              force: bool = False, progress: Progress | None = None,
              fly_batch: FlyBatch | None = None, max_scenarios: int | None = None,
              aircraft: Any = None, workers: int = 1, executor: str = "local",
              scheduler: str | None = None) -> StudyResult:
    """Run a study: sample, fly every scenario × strategy, compare, report.

    Parameters
    ----------
    study : str, pathlib.Path, mapping or Study
        A study file (or a shipped study's name), its parsed structure, or a Study.
    out : str or pathlib.Path, optional
        Output directory: chunks are written as they complete (resume), then
        ``results.csv, summary.csv, report.md, report.html`` and the PNG figures.
    force : bool
        Discard whatever ``out`` holds from an earlier run and start again:
        the old ``study.json`` is removed first, then the chunks and the final
        files, and only then is the new ``study.json`` written, so that an
        interrupted forced run never leaves files of two studies side by side.
    progress : callable, optional
        Called as ``progress(runs_done, runs_total)`` after every chunk.
    fly_batch : callable, optional
        The flight function (default :func:`perfbox.flight.profile.fly_batch`), called as
        ``fly_batch(aircraft, scenarios, *, integrator, climb_step_ft, accel_step_s,
        cruise_step_nmi[, route, wind][, histories=True])`` (``route`` and ``wind``
        when the study's ``[run]`` names them).
    max_scenarios : int, optional
        Run only the first N scenarios of the study.
    aircraft : Aircraft, optional
        Default: ``perfbox.load_aircraft(study.aircraft)``.
    workers : int
        Local worker processes (1: in this process). With more, ``fly_batch``
        must be picklable (:mod:`perfbox.studies.execution`).
    executor : {"local", "dask"}
        ``"dask"`` runs the chunks on the Dask cluster at ``scheduler`` (the
        ``dask`` extra); the results are identical.
    scheduler : str, optional
        The Dask scheduler's address (``tcp://host:8786``).

    Returns
    -------
    StudyResult

    Raises
    ------
    StudyError
        An invalid study, a study file that is missing or refused (a folder, a
        special file), or ``out`` holding results of another study without
        ``force``.
    LockError
        Another run holds ``out`` (the lock file ``out/.perfbox.lock``; the OS
        releases it when that run ends or is killed).
    """
    definition, aircraft = _resolve(study, aircraft)
    if fly_batch is None:
        fly_batch = real_fly_batch
    if max_scenarios is not None and max_scenarios < 1:
        raise StudyError(f"max_scenarios: {max_scenarios} must be >= 1")
    sampler = ScenarioSampler(definition)
    n = definition.total_scenarios if max_scenarios is None else min(
        max_scenarios, definition.total_scenarios)
    if out is None:
        return _execute(definition, aircraft, fly_batch, sampler, n, None, progress,
                        workers, executor, scheduler)
    directory = Path(out)
    if directory.exists() and not directory.is_dir():
        raise StudyError(f"output directory {directory} exists and is not a directory")
    with files.DirectoryLock(directory):
        _prepare(directory, definition, force=force)
        return _execute(definition, aircraft, fly_batch, sampler, n, directory, progress,
                        workers, executor, scheduler)


OnChunk = Callable[[int, pd.DataFrame, bool], None]
"""``on_chunk(first, frame, stored)``: ``stored`` is True when the chunk is in the output
directory (False for a chunk recorded as failed, or without a directory)."""


def stream_chunks(study: Study, aircraft: Any, fly_batch: FlyBatch,
                  scenarios: ScenarioSampler | pd.DataFrame, directory: Path | None, *,
                  on_chunk: OnChunk, progress: Progress | None = None, workers: int = 1,
                  executor: str = "local", scheduler: str | None = None,
                  n: int | None = None) -> None:
    """Fly the study's chunks (reusing those stored in ``directory``), writing each as it
    completes and handing it to ``on_chunk(first, frame, stored)``.

    The scenarios of a chunk are drawn (``scenarios`` a
    :class:`perfbox.studies.sampling.ScenarioSampler`; or sliced from a scenario
    table) and its runs built (:func:`expand_runs`) only when the chunk is reached,
    so the memory held is the chunks in flight, whatever the study's size
    (``n`` scenarios: default all). A chunk recorded as failed
    (:mod:`perfbox.studies.execution`) is passed on but not written.
    """
    if isinstance(scenarios, pd.DataFrame):
        table = scenarios
        n = len(table) if n is None else n

        def block(first: int, stop: int) -> pd.DataFrame:
            return table.iloc[first:stop]
    else:
        block = scenarios.block
        n = scenarios.n if n is None else n
    size = study.run.chunk_size
    total = n * len(study.strategies)
    done = [0]
    if progress is not None:
        progress(0, total)

    def advance(count: int) -> None:
        done[0] += count
        if progress is not None:
            progress(done[0], total)

    def pending() -> Iterator[Chunk]:
        for first in range(0, n, size):
            stop = min(first + size, n)
            runs = expand_runs(study, block(first, stop))
            stored = (None if directory is None
                      else _load_chunk(directory, first, stop, size, runs))
            if stored is None:
                yield Chunk(first, stop, runs)
            else:
                on_chunk(first, stored, True)
                advance(len(runs))

    def on_done(chunk: Chunk, frame: pd.DataFrame, ok: bool) -> None:
        kept = directory is not None and ok
        if kept:
            write_chunk(frame, directory, chunk.first, chunk.stop)
        on_chunk(chunk.first, frame, kept)
        advance(len(chunk.runs))

    run_chunks(pending(), fly=fly_batch, aircraft=aircraft, study=study, on_done=on_done,
               workers=workers, executor=executor, scheduler=scheduler)


def _execute(definition: Study, aircraft: Any, fly_batch: FlyBatch, sampler: ScenarioSampler,
             n: int, directory: Path | None, progress: Progress | None, workers: int = 1,
             executor: str = "local", scheduler: str | None = None) -> StudyResult:
    """Fly the chunks (reusing the stored ones), compare, report (see :func:`run_study`)."""
    results = (None if directory is None else
               ResultsCsv(directory / "results.csv", range(0, n, definition.run.chunk_size)))
    try:
        columns, chunks, kept = _collect(definition, aircraft, fly_batch, sampler, n,
                                         directory, progress, workers, executor, scheduler,
                                         results)
        notes: list[str] = []
        histories = _example_histories(fly_batch, aircraft, definition, sampler, columns,
                                       directory, notes, kept=kept)
        sampler.release()  # every scenario is drawn: the Latin hypercube's memory is freed
        tables = _tables_and_figures(definition, columns, histories, notes)
        # The result columns are freed before the final files are written and the figures
        # drawn (in processes forked from this one): the figures hold what they draw.
        del columns
        result = StudyResult(study=definition, chunks=chunks, n_scenarios=n,
                             histories=histories, out=directory, notes=tuple(notes),
                             workers=workers, written=results, **tables)
        if directory is not None:
            result.write(directory)
        return result
    finally:
        if results is not None:
            results.discard()  # (nothing left once written)


def _collect(definition: Study, aircraft: Any, fly_batch: FlyBatch, sampler: ScenarioSampler,
             n: int, directory: Path | None, progress: Progress | None, workers: int,
             executor: str, scheduler: str | None, results: ResultsCsv | None = None
             ) -> tuple[ResultColumns, Callable[[], Iterator[pd.DataFrame]],
                        Mapping[int, pd.DataFrame]]:
    """Fly the chunks and keep their columns; return them, the results' chunks in scenario
    order (read back from ``directory``, else held) and the histories kept by run id.
    ``results`` takes each compared chunk as it comes (``results.csv`` written on the
    way)."""
    metrics = study_metrics(definition)
    sampler.prepare()  # a Latin hypercube is drawn before the columns take their memory
    collector = Collector(n, definition.strategies, definition.reference, metrics,
                          inputs=_kept_inputs(definition))
    held: dict[int, pd.DataFrame] = {}  # compared chunks that are not in the directory
    firsts: list[int] = []

    widest: list[str] = []  # a chunk recorded as failed lacks the emission columns

    def on_chunk(first: int, frame: pd.DataFrame, stored: bool) -> None:
        compared = collector.add(first, frame)
        firsts.append(first)
        if results is not None:
            results.add(first, compared)
        if len(compared.columns) > len(widest):
            widest[:] = list(compared.columns)
        if not stored:
            held[first] = compared.reset_index(drop=True)

    size = definition.run.chunk_size
    # the chunks flown here or on the local pool's workers keep the example histories
    flown = (_KeepHistories(fly_batch, len(definition.strategies),
                            MAX_TRAJECTORIES + SPARE_TRAJECTORIES,
                            definition.report.example_scenario) if executor == "local"
             else fly_batch)
    stream_chunks(definition, aircraft, flown, sampler, directory, on_chunk=on_chunk,
                  progress=progress, workers=workers, executor=executor,
                  scheduler=scheduler, n=n)
    order = sorted(firsts)
    k = len(definition.strategies)

    def chunks() -> Iterator[pd.DataFrame]:
        for first in order:
            if first in held:
                frame = held[first]
            else:
                stored = stored_chunk(directory, first, min(first + size, n), size, k)
                frame = compare(stored.set_index("run_id"), metrics=metrics,
                                reference=definition.reference).reset_index(drop=True)
            yield frame if list(frame.columns) == widest else frame.reindex(columns=widest)

    return (collector.finish(), chunks,
            flown.kept if isinstance(flown, _KeepHistories) else {})


def _tables_and_figures(definition: Study, columns: ResultColumns,
                        histories: pd.DataFrame | None, notes: list[str]) -> dict[str, Any]:
    """The summary, failures, figures, analysis and report tables of a study's columns
    (the :class:`StudyResult` fields of those names)."""
    metrics = study_metrics(definition)
    compared = compared_strategies(definition)
    figures = _figures(definition, columns, histories, notes)
    analysed = None
    if definition.report.uncertainty:
        analysed = analysis.analyse(definition, columns, metrics, compared)
        figures.update(analysis.figures(definition, columns, analysed, metrics, compared))
    return {
        "summary": summarize_columns(columns, metrics, compared),
        "failures": columns.failures, "figures": figures, "analysis": analysed,
        "baseline": report.baseline_from_values(
            {m.column: columns.column(definition.reference, m.column) for m in metrics}),
        "trip": (report.trip_table(columns.trip, definition.strategies, definition.reference)
                 if columns.trip else None),
        "twist_limit": (report.twist_limit_table(columns.twist_held, definition.strategies)
                        if columns.twist_held else None),
        "delay": (report.delay_table(columns.delay, definition.strategies)
                  if columns.delay else None)}


def _kept_inputs(study: Study) -> set[str]:
    """The input columns the statistics and figures use: the varied fields (and the mass
    in kg of a mass in pounds, the forecast wind errors) and the figures' inputs."""
    names = {f"input_{f.name}" if f.name in FLIGHT_OUTPUTS else f.name
             for f in study.fields if f.is_random or f.is_grid}
    names |= {"mass_kg", *WIND_ERROR_COLUMNS, *figs.INPUT_COLUMNS}
    return names


# ------------------------------------------------------------------ histories, figures

MAX_TRAJECTORIES = 30
"""Scenarios whose flights the trajectory figure overlays (each flown again with histories,
unless the chunks were flown here or on the local pool and kept them: :class:`_KeepHistories`)."""
SPARE_TRAJECTORIES = 10
"""Scenarios beyond :data:`MAX_TRAJECTORIES` whose histories a run keeps as it flies, so
that a few failed scenarios among the first do not send it back to fly them again."""


class _KeepHistories:
    """``fly_batch`` asked for histories, keeping those of the runs of the first ``first``
    scenarios (and of the ``example`` one) by run id, for the figures: a study flown in
    this process, or on the local pool (whose workers send them back,
    :mod:`perfbox.studies.execution`), then flies its example scenarios once, not a
    second time."""

    def __init__(self, fly: FlyBatch, n_strategies: int, first: int, example: int) -> None:
        self.fly, self.n_strategies = fly, n_strategies
        self.first, self.example = first, example
        self.kept: dict[int, pd.DataFrame] = {}
        self.keeping = True

    def __call__(self, aircraft: Any, scenarios: pd.DataFrame, **options: Any) -> Any:
        scenario_ids = np.asarray(scenarios.index) // self.n_strategies
        wanted = (scenario_ids < self.first) | (scenario_ids == self.example)
        if not (self.keeping and wanted.any()):
            return self.fly(aircraft, scenarios, **options)
        try:
            summary, histories = self.fly(aircraft, scenarios, histories=True, **options)
        except Exception:  # flown as asked, without histories (they are flown again later)
            self.keeping = False
            return self.fly(aircraft, scenarios, **options)
        for run_id in scenarios.index[wanted]:
            if run_id in histories.index:
                self.kept[int(run_id)] = histories.loc[run_id].reset_index(drop=True)
        return summary

    # In a pool's worker (a copy of the run's, :mod:`perfbox.studies.execution`), the
    # histories kept go back with the chunk's results, and the run takes them in.
    def take_kept(self) -> dict[int, pd.DataFrame]:
        """The histories kept since the last call (then forgotten here)."""
        kept, self.kept = self.kept, {}
        return kept

    def receive(self, kept: Mapping[int, pd.DataFrame]) -> None:
        """Keep the histories a worker's copy kept."""
        self.kept.update(kept)

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "kept": {}}  # a worker starts with none


def _example_histories(fly: FlyBatch, aircraft: Any, study: Study, sampler: ScenarioSampler,
                       columns: ResultColumns, directory: Path | None,
                       notes: list[str], kept: Mapping[int, pd.DataFrame] | None = None
                       ) -> pd.DataFrame | None:
    """The histories of the first :data:`MAX_TRAJECTORIES` scenarios with every strategy
    ok, the example scenario first among them (its id in ``attrs["example"]``): those
    ``kept`` by run id when the chunks' own flights hold them all, else flown again (and
    cached in ``DIR/histories.csv``)."""
    all_ok = columns.all_ok()
    ok_ids = np.flatnonzero(all_ok)
    if not len(ok_ids):
        notes.append("No scenario has every strategy ok: no example flight is plotted.")
        return None
    wanted = study.report.example_scenario
    if not (wanted < len(all_ok) and all_ok[wanted]):
        notes.append(f"Example scenario {wanted} is not available or not ok in every "
                     f"strategy; scenario {ok_ids[0]} is plotted instead.")
        wanted = int(ok_ids[0])
    candidates = [int(i) for i in ok_ids[:MAX_TRAJECTORIES]]
    chosen = [wanted, *(c for c in candidates if c != wanted)][:MAX_TRAJECTORIES]
    cache = None if directory is None else directory / HISTORIES
    if cache is not None and cache.exists():
        stored = report.read_csv(cache, text_columns=("strategy", "segment"))
        if (set(chosen) <= set(stored["scenario_id"])
                and set(stored["strategy"]) == set(study.strategies)):
            stored = stored[stored["scenario_id"].isin(chosen)].reset_index(drop=True)
            stored.attrs["example"] = wanted
            return stored
    rows = expand_runs(study, pd.concat([sampler.block(i, i + 1) for i in chosen]))
    kept = kept or {}
    try:
        if all(int(run_id) in kept for run_id in rows.index):
            def history_of(run_id: int) -> pd.DataFrame:
                return kept[int(run_id)].copy()
        else:
            _, histories = fly(aircraft, flight_frame(rows), histories=True,
                               **flight_options(study))

            def history_of(run_id: int) -> pd.DataFrame:
                return histories.loc[run_id].reset_index(drop=True)
        pieces = []
        for run_id, sid, strategy in zip(rows.index, rows["scenario_id"], rows["strategy"],
                                         strict=True):
            history = history_of(run_id)
            history.insert(0, "strategy", strategy)
            history.insert(0, "scenario_id", int(sid))
            pieces.append(history)
        frame = pd.concat(pieces, ignore_index=True)
    except Exception as exc:  # a figure is not worth failing the study for
        notes.append(f"The example flight histories could not be computed: "
                     f"{type(exc).__name__}: {exc}")
        return None
    if cache is not None:
        report.write_csv(frame, cache)
        frame = report.read_csv(cache, text_columns=("strategy", "segment"))
    frame.attrs["example"] = wanted
    return frame


def _figures(study: Study, columns: ResultColumns, histories: pd.DataFrame | None,
             notes: list[str]) -> FigureSet:
    """The study's figures, each made when first asked for (its name known now)."""
    compared = compared_strategies(study)
    common = {"reference": study.reference, "all_strategies": study.strategies}
    metrics = study_metrics(study)
    figures = FigureSet()
    if histories is not None:
        scenario = int(histories.attrs.get("example", histories["scenario_id"].iloc[0]))
        figures.add("example_flight", lambda: figs.example_flight_figure(
            histories[histories["scenario_id"] == scenario], study.strategies,
            title=f"{study.name}: scenario {scenario}"), weight=2)
        if histories["scenario_id"].nunique() > 1:
            figures.add("trajectories", lambda: figs.trajectories_figure(
                histories, study.strategies, title=f"{study.name}: every scenario's flight",
                highlight=scenario), weight=2 * len(study.strategies))
    bars = study.report.max_bar_scenarios
    ids = columns.figure_ids(first=bars)
    if len(ids) < columns.n:
        notes.append(f"The distribution, box and input figures draw {len(ids):,} of the "
                     f"{columns.n:,} scenarios, evenly spaced; the tables use every scenario.")
    results = columns.frame(ids)
    total = columns.n
    panels = len(metrics) * len(compared)
    compared_bars = [m for m in metrics if m.key in ("time", "fuel", "distance")]
    figures.add("delta_pct_bars", lambda: figs.delta_bars_figure(
        results, compared_bars, compared, max_scenarios=bars, total=total, **common),
        weight=len(compared_bars) * len(compared))
    figures.add("delta_distributions", lambda: figs.delta_distribution_figure(
        results, metrics, compared, **common), weight=panels)
    figures.add("delta_boxes", lambda: figs.delta_box_figure(
        results, metrics, compared, **common), weight=panels)
    by_input = figs.delta_inputs_panels(results, metrics, compared)
    if by_input:
        figures.add("delta_inputs", lambda: figs.delta_inputs_figure(
            results, metrics, compared, **common), weight=by_input)
    if study.kind is StudyKind.CRUISE:
        rate = next(m for m in metrics if m.key == "fuel_rate")
        if figs.has_cruise_map(results, rate):
            figures.add("cruise_fuel_map", lambda: figs.cruise_map_figure(
                results, rate, compared, reference=study.reference), weight=len(compared) * 3)
    if study.kind is StudyKind.CLIMB_CRUISE:
        fuel_time = [m for m in metrics if m.key in ("fuel", "time")]
        figures.add("delta_fuel_time", lambda: figs.delta_bars_figure(
            results, fuel_time, compared, max_scenarios=bars, total=total,
            percent=False, **common), weight=len(fuel_time) * len(compared))
    return figures
