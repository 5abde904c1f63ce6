"""The result of a study run: results, statistics, report text and figures."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from perfbox import files
from perfbox.plots.figures import render_pngs
from perfbox.studies import analysis as uncertainty
from perfbox.studies import render, report
from perfbox.studies.analysis import Analysis
from perfbox.studies.outputs import FIGURE_RECORD, HISTORIES, ResultsCsv, write_results_csv
from perfbox.studies.report import Metric, metrics_for
from perfbox.studies.sampling import (
    Study,
)
from perfbox.version import __version__


@dataclass(frozen=True)
class StudyResult:
    """The outcome of :func:`run_study`.

    Attributes
    ----------
    study : Study
    results : pandas.DataFrame
        A row per scenario × strategy: ``scenario_id, strategy``, the scenario
        fields, the ``fly_batch`` outputs, the compared quantities and their Δ
        columns (``delta_time_s, delta_time_pct``, ...). A run with an output
        directory reads it from the chunks there when first asked for (the whole
        table in memory then: :meth:`iter_results` gives it chunk by chunk).
    summary : pandas.DataFrame
        Tidy statistics, columns :data:`perfbox.studies.report.SUMMARY_COLUMNS`.
    failures : pandas.DataFrame
        ``scenario_id, strategy, status, error`` of every run not ``"ok"``.
    figures : mapping of str to matplotlib.figure.Figure
        By name (a :class:`perfbox.plots.figures.FigureSet`: each figure is made when
        first asked for; a report written from PNGs of an earlier run makes none).
    histories : pandas.DataFrame or None
        Time histories of the plotted example scenario (a ``strategy`` column).
    out : pathlib.Path or None
        The output directory, when one was given.
    notes : tuple of str
    analysis : Analysis or None
        Intervals, convergence and sensitivity (``report.uncertainty = true``).
    trip : pandas.DataFrame or None
        The trip figures of a study that descends to a destination
        (:func:`perfbox.studies.report.trip_table`; None otherwise).
    twist_limit : pandas.DataFrame or None
        The time on a twist actuator limit per strategy
        (:func:`perfbox.studies.report.twist_limit_table`), when the scenarios have one.
    delay : pandas.DataFrame or None
        The changes a pilot response delay makes to the arrival, per strategy
        (:func:`perfbox.studies.report.delay_table`), when the scenarios give one.
    workers : int
        Processes that draw the figures (:func:`perfbox.plots.figures.render_pngs`;
        1: one after the other in this process).
    written : ResultsCsv or None
        ``results.csv`` as the run wrote it while the chunks came, which :meth:`write`
        moves into place (once, into the run's own directory) instead of writing it
        from the chunks.
    """

    study: Study
    chunks: Callable[[], Iterator[pd.DataFrame]] = field(repr=False)
    n_scenarios: int
    summary: pd.DataFrame = field(repr=False)
    failures: pd.DataFrame = field(repr=False)
    figures: Mapping[str, Figure] = field(repr=False)
    histories: pd.DataFrame | None = field(repr=False, default=None)
    out: Path | None = None
    notes: tuple[str, ...] = ()
    analysis: Analysis | None = field(repr=False, default=None)
    baseline: pd.DataFrame | None = field(repr=False, default=None)
    trip: pd.DataFrame | None = field(repr=False, default=None)
    twist_limit: pd.DataFrame | None = field(repr=False, default=None)
    delay: pd.DataFrame | None = field(repr=False, default=None)
    workers: int = 1
    written: ResultsCsv | None = field(repr=False, default=None, compare=False)

    @cached_property
    def results(self) -> pd.DataFrame:
        """Every run (see the class docstring), read once and kept."""
        return pd.concat(list(self.iter_results()), ignore_index=True)

    def iter_results(self) -> Iterator[pd.DataFrame]:
        """The rows of :attr:`results`, a chunk at a time in scenario order."""
        for frame in self.chunks():
            yield frame.reset_index(drop=True)

    def __repr__(self) -> str:
        return (f"StudyResult({self.study.name!r}: {self.n_scenarios} scenarios x "
                f"{len(self.study.strategies)} strategies, {len(self.failures)} runs not ok, "
                f"figures {sorted(self.figures)})")

    @property
    def metrics(self) -> tuple[Metric, ...]:
        """The compared quantities."""
        return study_metrics(self.study)

    def summary_table(self) -> pd.DataFrame:
        """The report's table: a row per compared quantity, "mean ± std" per strategy."""
        kept = [c for m in self.metrics for c in (m.delta_col, m.pct_col)]
        return report.mean_std_table(self.summary[self.summary["column"].isin(kept)],
                                     compared_strategies(self.study))

    def _sections(self) -> list[render.ReportSection]:
        own = [name for name in self.figures if name not in uncertainty.FIGURES]
        sections = report.study_sections(
            self.study, summary=self.summary, failures=self.failures, metrics=self.metrics,
            n_scenarios=self.n_scenarios, figures=own, notes=self.notes,
            version=__version__,
            baseline=(self.baseline if self.baseline is not None else report.baseline_table(
                self.results, self.metrics, self.study.reference)), trip=self.trip,
            twist_limit=self.twist_limit, delay=self.delay)
        if self.analysis is not None:
            sections += uncertainty.sections(self.analysis, list(self.figures))
        return sections

    def to_markdown(self) -> str:
        """Return the report as Markdown (figures linked as ``<name>.png``)."""
        return render.render_markdown(
            f"Study {self.study.name}", self._sections(),
            figure_files={name: f"{name}.png" for name in self.figures})

    def to_html(self, path: str | Path | None = None) -> str:
        """Return the self-contained HTML report; also write it to ``path`` if given."""
        images = render_pngs(self.figures, dpi=self.study.report.dpi, workers=self.workers)
        text = self._html(images)
        if path is not None:
            files.atomic_write_text(path, text)
        return text

    def _html(self, images: Mapping[str, bytes]) -> str:
        return render.render_html(f"Study {self.study.name}", self._sections(), images=images)

    def write(self, out: str | Path) -> None:
        """Write ``results.csv, summary.csv`` (with an analysis also ``intervals.csv,
        sensitivity.csv, convergence.csv``), the PNG figures, ``report.md`` and
        ``report.html`` into ``out`` (each atomically)."""
        directory = Path(out)
        directory.mkdir(parents=True, exist_ok=True)
        written = self.written
        if (written is not None and written.ready()
                and written.path.resolve() == (directory / "results.csv").resolve()):
            written.commit()  # written as the chunks came
        else:
            write_results_csv(directory / "results.csv", self.iter_results())
        report.write_csv(self.summary, directory / "summary.csv")
        if self.analysis is not None:
            report.write_csv(self.analysis.intervals, directory / "intervals.csv")
            report.write_csv(self.analysis.sensitivity, directory / "sensitivity.csv")
            report.write_csv(self.analysis.convergence, directory / "convergence.csv")
        inputs = self._figure_inputs(directory)
        images = self._images(directory, inputs)
        for name, png in images.items():
            files.atomic_write_bytes(directory / f"{name}.png", png)
        files.atomic_write_text(directory / "report.md", self.to_markdown())
        files.atomic_write_text(directory / "report.html", self._html(images))
        record = {"inputs": inputs,
                  "png": {name: hashlib.sha256(png).hexdigest() for name, png in images.items()}}
        files.atomic_write_text(directory / FIGURE_RECORD, json.dumps(record, indent=2) + "\n")

    def _figure_inputs(self, directory: Path) -> str:
        """Digest of what the figures are drawn from: the study, the version, the dpi, the
        figure names and the written tables (results, summary, histories, analysis)."""
        digest = hashlib.sha256()
        head = [self.study.content_hash, __version__, str(self.study.report.dpi),
                *sorted(self.figures)]
        digest.update("\n".join(head).encode())
        for name in ("results.csv", "summary.csv", HISTORIES, "intervals.csv",
                     "sensitivity.csv", "convergence.csv"):
            path = directory / name
            if path.is_file():
                digest.update(name.encode())
                with path.open("rb") as stream:  # in blocks: a large study's results
                    for block in iter(lambda: stream.read(1 << 20), b""):
                        digest.update(block)
        return digest.hexdigest()

    def _images(self, directory: Path, inputs: str) -> dict[str, bytes]:
        """The PNG of every figure: read back from ``directory`` when the files there were
        drawn from the same inputs (a resumed run of a complete study), else drawn."""
        stored: dict = {}
        record = directory / FIGURE_RECORD
        if record.is_file():
            try:
                stored = json.loads(files.read_text(record, what="figure record"))
            except ValueError:
                stored = {}
        same = isinstance(stored, dict) and stored.get("inputs") == inputs
        images: dict[str, bytes] = {}
        for name in self.figures:
            path = directory / f"{name}.png"
            if same and path.is_file():
                png = files.read_bytes(path, what="figure")
                if hashlib.sha256(png).hexdigest() == stored.get("png", {}).get(name):
                    images[name] = png
        drawn = render_pngs(self.figures, [name for name in self.figures if name not in images],
                            dpi=self.study.report.dpi, workers=self.workers)
        return {name: images[name] if name in images else drawn[name] for name in self.figures}


def study_metrics(study: Study) -> tuple[Metric, ...]:
    """The quantities a study compares (:func:`perfbox.studies.report.metrics_for`)."""
    return metrics_for(study.kind, study.strategies)


def compared_strategies(study: Study) -> list[str]:
    return [s for s in study.strategies if s != study.reference]
