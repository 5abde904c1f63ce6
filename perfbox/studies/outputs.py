"""The output directory of a study: its files, the chunks a run resumes from, the lock and
the clean start of a forced run.

Chunks are stored as ``chunks/scenarios_<first>-<stop>.parquet`` (one file per
chunk: a Parquet dataset readable as a whole by ``pandas.read_parquet(DIR /
"chunks")``) when pyarrow is installed (the ``parquet`` extra), else as
``.csv``; a resumed run accepts either.
"""

from __future__ import annotations

import importlib.util
import io
import json
import os
import re
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import pandas as pd

from perfbox import files
from perfbox.errors import StudyError
from perfbox.flight.delay import DELAY_COLUMNS
from perfbox.studies import report
from perfbox.studies.sampling import (
    Study,
)
from perfbox.version import __version__

FLIGHT_OUTPUTS = (
    "climb_time_s", "climb_distance_km", "climb_fuel_kg", "cruise_time_s",
    "cruise_distance_km", "cruise_fuel_kg", "time_s", "distance_km", "fuel_kg",
    "crossover_alt_ft", "toc_alt_ft", "toc_distance_km", "final_mass_kg", "status", "error",
)
"""Summary columns of ``fly_batch`` (docs/architecture.md §6)."""
DESCENT_OUTPUTS = ("descent_time_s", "descent_distance_km", "descent_fuel_kg", "trip_time_s",
                   "trip_fuel_kg", "tod_alt_ft", "tod_distance_km", "tod_lat_deg",
                   "tod_lon_deg")
"""The descent, trip and top-of-descent columns of a batch that descends to a destination
(the TOD position on a route), stored after :data:`FLIGHT_OUTPUTS` when the flight
function gives them."""
EMISSION_OUTPUTS = ("co2_kg", "h2o_kg", "so2_kg", "nox_kg", "co_kg", "hc_kg")
"""The flight's emission totals, stored after :data:`FLIGHT_OUTPUTS` (and the
:data:`DESCENT_OUTPUTS`) when the flight function gives them."""
TWIST_OUTPUTS = ("twist_limited_time_s",)
"""The time on a twist actuator limit, stored when the scenarios have one."""
DELAY_OUTPUTS = DELAY_COLUMNS
"""The changes a pilot response delay on arrival makes (:mod:`perfbox.flight.delay`),
stored when the scenarios give ``pilot_delay_s`` and descend."""
OPTIONAL_OUTPUTS = (*DESCENT_OUTPUTS, *EMISSION_OUTPUTS, *TWIST_OUTPUTS, *DELAY_OUTPUTS)


def kept_outputs(columns: Iterable[str]) -> list[str]:
    """The output columns a study stores of a flight result with ``columns``, in the
    stored order: :data:`FLIGHT_OUTPUTS`, then those of :data:`OPTIONAL_OUTPUTS` present."""
    present = set(columns)
    return [*FLIGHT_OUTPUTS, *(c for c in OPTIONAL_OUTPUTS if c in present)]
TEXT_COLUMNS = ("strategy", "status", "error", "delay_status", "delay_error")
MANIFEST = "study.json"
CHUNK_DIR = "chunks"
HISTORIES = "histories.csv"
FIGURE_RECORD = "figures.json"
"""What the PNG figures were drawn from (a digest of their inputs) and their hashes: a
resumed run of a complete study reads them back instead of drawing them again."""
_CHUNK_RE = re.compile(r"^scenarios_(\d{7})-(\d{7})\.(csv|parquet)$")
CHUNK_FORMAT = "parquet" if importlib.util.find_spec("pyarrow") is not None else "csv"
"""How new chunks are written: ``"parquet"`` with pyarrow, else ``"csv"``."""



# ------------------------------------------------------------------------------ resume

def _chunk_path(directory: Path, first: int, stop: int, fmt: str = "csv") -> Path:
    return directory / CHUNK_DIR / f"scenarios_{first:07d}-{stop:07d}.{fmt}"


def write_chunk(frame: pd.DataFrame, directory: Path, first: int, stop: int) -> Path:
    """Write a flown chunk atomically, as Parquet when pyarrow is installed, else CSV."""
    if CHUNK_FORMAT == "parquet":
        buffer = io.BytesIO()
        frame.to_parquet(buffer, index=False)
        return files.atomic_write_bytes(_chunk_path(directory, first, stop, "parquet"),
                                        buffer.getvalue())
    return report.write_csv(frame, _chunk_path(directory, first, stop, "csv"))


def _read_chunk(path: Path) -> pd.DataFrame:
    if path.suffix == ".parquet":
        data = files.read_bytes(path, what="chunk file")
        frame = pd.read_parquet(io.BytesIO(data))
        for column in TEXT_COLUMNS:
            if column in frame:
                frame[column] = frame[column].fillna("").astype(str)
        return frame
    return report.read_csv(path, text_columns=TEXT_COLUMNS)


def _candidates(directory: Path, first: int, stop: int, size: int) -> list[Path]:
    """The files that may hold chunk ``first``-``stop`` (a cut study reuses whole chunks)."""
    found = [_chunk_path(directory, first, end, fmt) for end in dict.fromkeys(
        (stop, first + size)) for fmt in ("parquet", "csv")]
    return [path for path in found if path.exists() and (
        path.suffix != ".parquet" or importlib.util.find_spec("pyarrow") is not None)]


def stored_chunk(directory: Path, first: int, stop: int, size: int,
                 n_strategies: int) -> pd.DataFrame:
    """The stored rows of a chunk this run has checked or written (the file
    :func:`_load_chunk` takes first), its runs of scenarios ``first`` to ``stop`` only."""
    for path in _candidates(directory, first, stop, size):
        stored = _read_chunk(path)
        keep = stored["run_id"].between(first * n_strategies, stop * n_strategies - 1)
        return stored[keep.to_numpy()].reset_index(drop=True)
    raise StudyError(f"chunk {first}-{stop} is missing from {directory / CHUNK_DIR}")


def _load_chunk(directory: Path, first: int, stop: int, size: int,
                runs: pd.DataFrame) -> pd.DataFrame | None:
    """Return a chunk's stored rows if a complete file with matching inputs exists."""
    for path in _candidates(directory, first, stop, size):
        stored = _read_chunk(path)
        inputs = stored_inputs(runs)
        expected = ["run_id", *inputs.columns, *FLIGHT_OUTPUTS]
        rest = list(stored.columns[len(expected):])
        if (list(stored.columns[:len(expected)]) != expected
                or rest != [c for c in OPTIONAL_OUTPUTS if c in rest]
                or not set(EMISSION_OUTPUTS).isdisjoint(rest)
                and not set(EMISSION_OUTPUTS) <= set(rest)):
            continue
        stored = stored[stored["run_id"].isin(runs.index)]
        if not np.array_equal(stored["run_id"].to_numpy(), runs.index.to_numpy()):
            continue
        numeric = [c for c in inputs.columns if c != "strategy"]
        if not (np.array_equal(stored[numeric].to_numpy(float),
                               inputs[numeric].to_numpy(float))
                and list(stored["strategy"]) == list(runs["strategy"])):
            continue
        return stored.reset_index(drop=True)
    return None


def write_results_csv(path: Path, frames: Iterable[pd.DataFrame]) -> Path:
    """Write ``results.csv`` from the results' chunks in order, one chunk in memory at a
    time, atomically (a temporary file beside it, then ``os.replace``). With pyarrow
    the rows are formatted by ``pyarrow.csv`` (text quoted; floats round-trip
    exactly, as with pandas), else by ``DataFrame.to_csv``."""
    stream = _CsvStream(path)
    try:
        for frame in frames:
            stream.write(frame)
        stream.commit()
    except BaseException:
        stream.discard()
        raise
    return path


class _CsvStream:
    """A CSV file written a frame at a time into a temporary file beside ``path`` (its
    header from the first frame, the later frames in its columns' types), then moved to
    ``path`` at once (:meth:`commit`) or removed (:meth:`discard`)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        self.temporary = Path(name)
        self.handle: BinaryIO | None = os.fdopen(fd, "wb")
        self.columns: list[str] | None = None
        self._arrow = importlib.util.find_spec("pyarrow") is not None
        self._writer: Any = None
        self._schema: Any = None

    def write(self, frame: pd.DataFrame) -> None:
        assert self.handle is not None
        first = self.columns is None
        if first:
            self.columns = list(frame.columns)
        if not self._arrow:
            self.handle.write(frame.to_csv(index=False, header=first,
                                           lineterminator="\n").encode("utf-8"))
            return
        import pyarrow as pa  # the optional ``parquet`` extra
        import pyarrow.csv as pa_csv

        table = pa.Table.from_pandas(frame, preserve_index=False)
        if self._writer is None:
            self._writer = pa_csv.CSVWriter(self.handle, table.schema)
            self._schema = table.schema
        self._writer.write_table(table.cast(self._schema, safe=False))

    def commit(self) -> None:
        """Finish the file and move it to :attr:`path` (with the umask's permissions)."""
        assert self.handle is not None
        if self._writer is not None:
            self._writer.close()
        self.handle.flush()
        os.fsync(self.handle.fileno())
        self.handle.close()
        self.handle = None
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.temporary, 0o666 & ~umask)
        os.replace(self.temporary, self.path)

    def discard(self) -> None:
        """Close and remove the temporary file (nothing is written to :attr:`path`)."""
        if self.handle is not None:
            try:
                self.handle.close()
            finally:
                self.handle = None
        self.temporary.unlink(missing_ok=True)


class ResultsCsv:
    """``results.csv`` written while a study runs: each compared chunk as it comes
    (:meth:`add`), in scenario order (a chunk that comes early waits for those before
    it), so that the finished run only moves the file into place (:meth:`commit`)
    instead of reading every chunk back to write it.

    :meth:`ready` tells whether the file holds every chunk, all in the same columns (a
    chunk recorded as failed lacks some: then the run writes the file from its chunks,
    reindexed to the widest, with :func:`write_results_csv`). So does a run in which more
    than :attr:`MAX_WAITING` chunks would wait for one before them (a chunk retried after
    the others, say): the memory held stays that of a few chunks.
    """

    MAX_WAITING = 16
    """The most chunks held while they wait for one before them."""

    def __init__(self, path: Path, firsts: Iterable[int]) -> None:
        self.path = path
        self._order = list(firsts)
        self._next = 0  # the position in ``_order`` of the next chunk to write
        self._waiting: dict[int, pd.DataFrame] = {}
        self._stream: _CsvStream | None = _CsvStream(path)  # None once discarded

    def add(self, first: int, frame: pd.DataFrame) -> None:
        """Take the compared chunk starting at scenario ``first`` (a row per run)."""
        if self._stream is None:
            return
        self._waiting[first] = frame
        if len(self._waiting) > self.MAX_WAITING:
            self.discard()
            return
        while self._next < len(self._order) and self._order[self._next] in self._waiting:
            chunk = self._waiting.pop(self._order[self._next])
            columns = self._stream.columns
            if columns is not None and list(chunk.columns) != columns:
                self.discard()
                return
            self._stream.write(chunk.reset_index(drop=True))
            self._next += 1

    def ready(self) -> bool:
        """Whether every chunk is written, all in the same columns (those of the results:
        a chunk in other columns discards the file, :meth:`add`)."""
        return self._stream is not None and self._next == len(self._order)

    def commit(self) -> None:
        """Move the finished file to :attr:`path` (atomically)."""
        assert self._stream is not None
        self._stream.commit()
        self._stream = None

    def discard(self) -> None:
        """Remove the temporary file; :meth:`add` then keeps nothing."""
        if self._stream is not None:
            self._stream.discard()
            self._stream = None
        self._waiting.clear()


ANALYSIS_FIGURES = ("strategy_distributions", "convergence", "sensitivity")
"""The figures of :mod:`perfbox.studies.analysis` (its ``FIGURES``)."""
FINAL_FILES = ("results.csv", "summary.csv", "report.md", "report.html", HISTORIES, FIGURE_RECORD,
               "intervals.csv", "sensitivity.csv", "convergence.csv",
               *(f"{name}.png" for name in (*report.FIGURE_TITLES, *ANALYSIS_FIGURES)))
"""The files a run writes into ``out`` besides the manifest and the chunks."""


def _prepare(directory: Path, study: Study, *, force: bool) -> None:
    """Make ``directory`` ready for ``study`` (the caller holds its lock).

    Temporary files an interrupted run left are removed. A directory holding
    this study resumes; one holding another study is refused unless ``force``.
    Starting afresh removes the old manifest first, then the chunks and the
    final files, and writes the new manifest last.
    """
    manifest = directory / MANIFEST
    chunks = directory / CHUNK_DIR
    files.remove_orphans(directory)
    files.remove_orphans(chunks)
    stale = ([p for p in chunks.glob("scenarios_*") if _CHUNK_RE.match(p.name)]
             if chunks.is_dir() else [])
    if not force:
        if manifest.exists():
            try:
                stored = json.loads(files.read_text(manifest, what="study manifest"))
            except (ValueError, AttributeError):
                stored = {}
            if isinstance(stored, dict) and stored.get("content_hash") == study.content_hash:
                return
            found = stored.get("content_hash") if isinstance(stored, dict) else None
            raise StudyError(
                f"{directory} holds results of a different study definition (content hash "
                f"{str(found)[:12]}…, this study "
                f"{study.content_hash[:12]}…); rerun with --force (force=True) to discard "
                "them, or choose another output directory")
        if stale:
            raise StudyError(f"{chunks} holds chunk files but no {MANIFEST}; rerun with "
                             "--force (force=True) to discard them")
    manifest.unlink(missing_ok=True)
    for path in stale:
        path.unlink()
    for name in FINAL_FILES:
        (directory / name).unlink(missing_ok=True)
    record = {"format": 1, "name": study.name, "content_hash": study.content_hash,
              "perfbox_version": __version__, "definition": study.definition()}
    files.atomic_write_text(manifest, json.dumps(record, indent=2, sort_keys=True) + "\n")


def stored_inputs(runs: pd.DataFrame) -> pd.DataFrame:
    """The runs' input columns as stored: a field named like an output
    (``cruise_distance_km``) is stored as ``input_<name>``."""
    return runs.rename(columns={c: f"input_{c}" for c in runs.columns if c in FLIGHT_OUTPUTS})
