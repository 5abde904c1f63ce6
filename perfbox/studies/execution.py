"""Running a study's chunks: in-process, on a local process pool, or on a Dask cluster.

Every executor runs the same task, :func:`perfbox.studies.flights.fly_chunk`,
on the same slices of the same scenario table (drawn up front:
:mod:`perfbox.studies.uncertainty`), so the results do not depend on the
executor, the number of workers or the order in which chunks complete.

- ``workers = 1``, or a study of one chunk: in the calling process, chunk after
  chunk (a pool would start its workers, each importing the toolbox and loading
  the aircraft, for a single task), the compiled kernels on ``workers`` threads
  (:func:`perfbox.compiled.set_threads`): one worker, one core;
- ``workers = N > 1``: a :class:`concurrent.futures.ProcessPoolExecutor` with
  the ``spawn`` start method (the same on Linux, macOS and Windows; ``fly_batch``
  and the aircraft are sent once per worker by the pool initialiser, so they
  must be picklable: a module-level function, not a lambda). The aircraft goes
  through a temporary file, pickled once, that each worker reads as it starts
  (removed when the pool is done): a worker's start-up data then fit in the pipe
  it reads them from, so starting it does not wait for its imports, and the
  workers start side by side rather than one after the other. The workers start
  with one BLAS/OpenMP thread and one kernel thread each (:data:`WORKER_THREADS`),
  the pool being the parallelism, and read the study's route and wind files once
  each;
- ``executor = "dask"``: :class:`distributed.Client` on ``scheduler`` (an address
  such as ``tcp://10.0.0.5:8786``; the ``dask`` extra). The aircraft is
  scattered to every worker once; route and wind files are read on the
  workers, so they must be visible there. A chunk makes no BLAS call (the
  trims and the winglet correction are elementwise), so a worker's BLAS thread
  count does not matter to it; Dask's nanny starts workers with one BLAS/OpenMP
  thread by default (``distributed.nanny.pre-spawn-environ``) in any case.

A flight function that keeps some runs' histories for the report (the run's
example flights) has them sent back from the pool's workers with the chunks'
results: its ``take_kept()`` in the worker, its ``receive(kept)`` in the parent.

At most ``2 × workers`` chunks are in flight, so memory stays bounded
whatever the study's size; results reach ``on_done`` in the parent as chunks
complete (the caller writes them and reports progress). A chunk whose task
raises (a worker that dies, an error outside ``fly_batch``'s per-run
isolation) is retried once, on its own; if it fails again its runs are
recorded as ``failed`` with the reason and every other chunk is kept.
"""

from __future__ import annotations

import itertools
import multiprocessing
import os
import pickle
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from perfbox import compiled
from perfbox.errors import StudyError
from perfbox.studies.flights import FlyBatch, failed_chunk, fly_chunk
from perfbox.studies.spec import Study

EXECUTORS = ("local", "dask")


@dataclass(frozen=True)
class Chunk:
    """One unit of work: the runs of scenarios ``first`` to ``stop`` (excluded)."""

    first: int
    stop: int
    runs: pd.DataFrame


OnDone = Callable[[Chunk, pd.DataFrame, bool], None]
"""``on_done(chunk, frame, ok)``: ``ok`` is False for a chunk recorded as failed."""

_WORKER: dict[str, Any] = {}


def _init_worker(fly: FlyBatch, aircraft_file: Path, study: Study, parent: int) -> None:
    # watched first, against the run's own process id: a run killed while this worker
    # starts (before it reads the aircraft) leaves no worker behind
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True).start()
    with open(aircraft_file, "rb") as stream:
        aircraft = pickle.load(stream)
    _WORKER.update(fly=fly, aircraft=aircraft, study=study)


def _exit_with_parent(parent: int) -> None:
    """End this worker when the run that started it is gone (killed with SIGKILL, say):
    a pool worker otherwise waits for work forever."""
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


def _worker_task(runs: pd.DataFrame) -> pd.DataFrame | tuple[pd.DataFrame, Any]:
    fly = _WORKER["fly"]
    frame = fly_chunk(fly, _WORKER["aircraft"], runs, _WORKER["study"])
    take = getattr(fly, "take_kept", None)  # (histories the flight function kept)
    kept = take() if take is not None else None
    return (frame, kept) if kept else frame


def _received(fly: FlyBatch, result: pd.DataFrame | tuple[pd.DataFrame, Any]
              ) -> pd.DataFrame:
    """A worker's chunk result; histories it kept go to ``fly.receive``."""
    if isinstance(result, tuple):
        result, kept = result
        fly.receive(kept)  # type: ignore[attr-defined]
    return result


def _dask_task(fly: FlyBatch, aircraft: Any, study: Study, runs: pd.DataFrame) -> pd.DataFrame:
    with compiled.using_threads(1):  # the cluster's workers (and threads) use its cores
        return fly_chunk(fly, aircraft, runs, study)


def run_chunks(chunks: Iterable[Chunk], *, fly: FlyBatch, aircraft: Any, study: Study,
               on_done: OnDone, workers: int = 1, executor: str = "local",
               scheduler: str | None = None) -> None:
    """Fly every chunk and hand each result to ``on_done`` (see the module docstring).

    Parameters
    ----------
    chunks : iterable of Chunk
        Consumed lazily (a generator keeps only the chunks in flight in memory).
    fly : callable
        ``fly_batch`` or a stand-in (picklable when ``workers > 1`` or on Dask).
    aircraft, study
        Passed to every ``fly`` call.
    on_done : callable
        Called in this process as each chunk completes.
    workers : int
        Local worker processes (``executor = "local"``) [-].
    executor : {"local", "dask"}
    scheduler : str, optional
        The Dask scheduler's address (required with ``executor = "dask"``).
    """
    if executor not in EXECUTORS:
        raise StudyError(f"executor {executor!r} is not one of {', '.join(EXECUTORS)}")
    if executor == "dask":
        if not scheduler:
            raise StudyError("executor 'dask' needs a scheduler address (--scheduler)")
        _run_dask(chunks, fly, aircraft, study, on_done, scheduler)
    elif workers <= 1:
        with compiled.using_threads(1):  # one worker: one core
            _run_inline(chunks, fly, aircraft, study, on_done)
    else:
        pending = iter(chunks)
        head = list(itertools.islice(pending, 2))
        if len(head) < 2:  # one chunk: no worker to start; its solves take the threads
            with compiled.using_threads(workers):
                _run_inline(head, fly, aircraft, study, on_done)
        else:
            _run_pool(itertools.chain(head, pending), fly, aircraft, study, on_done, workers)


def _run_inline(chunks: Iterable[Chunk], fly: FlyBatch, aircraft: Any, study: Study,
                on_done: OnDone) -> None:
    for chunk in chunks:
        try:
            frame = fly_chunk(fly, aircraft, chunk.runs, study)
        except Exception:
            try:
                frame = fly_chunk(fly, aircraft, chunk.runs, study)
            except Exception as exc:
                on_done(chunk, failed_chunk(chunk.runs, exc), False)
                continue
        on_done(chunk, frame, True)


WORKER_THREADS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                  "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS",
                  compiled.THREADS_ENVIRONMENT)
"""Thread-count variables set to 1 in the pool's workers: the pool already uses every
core, and a BLAS (or perfbox's compiled kernels, :func:`perfbox.compiled.threads`)
that also starts a thread per core in each worker oversubscribes them."""


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Set :data:`WORKER_THREADS` to 1 while workers are spawned (a spawned process
    takes this process's environment; BLAS reads it when numpy is first imported)."""
    saved = {name: os.environ.get(name) for name in WORKER_THREADS}
    os.environ.update(dict.fromkeys(WORKER_THREADS, "1"))
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


class _Pool(ProcessPoolExecutor):
    """A process pool whose workers start single-threaded (:data:`WORKER_THREADS`)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        with _single_threaded_children():  # workers are spawned on demand, at a submit
            return super().submit(fn, *args, **kwargs)


@contextmanager
def _shipped(aircraft: Any) -> Iterator[Path]:
    """The aircraft pickled into a temporary file, for the pool's workers to read; the
    file is removed on leaving."""
    handle, name = tempfile.mkstemp(prefix="perfbox-aircraft-", suffix=".pickle")
    try:
        with os.fdopen(handle, "wb") as stream:
            pickle.dump(aircraft, stream, protocol=pickle.HIGHEST_PROTOCOL)
        yield Path(name)
    finally:
        os.unlink(name)


def _pool(fly: FlyBatch, aircraft_file: Path, study: Study, workers: int
          ) -> ProcessPoolExecutor:
    return _Pool(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                 initializer=_init_worker, initargs=(fly, aircraft_file, study, os.getpid()))


def _run_pool(chunks: Iterable[Chunk], fly: FlyBatch, aircraft: Any, study: Study,
              on_done: OnDone, workers: int) -> None:
    """Fly on a process pool; chunks whose task raised are retried one at a time."""
    with _shipped(aircraft) as aircraft_file:
        _run_shipped(chunks, fly, aircraft_file, study, on_done, workers)


def _run_shipped(chunks: Iterable[Chunk], fly: FlyBatch, aircraft_file: Path, study: Study,
                 on_done: OnDone, workers: int) -> None:
    retry: list[Chunk] = []
    pending: Iterator[Chunk] = iter(chunks)
    pool = _pool(fly, aircraft_file, study, workers)
    running: dict[Future[pd.DataFrame], Chunk] = {}
    try:
        while True:
            broken = False
            while len(running) < 2 * workers and not broken:
                chunk = next(pending, None)
                if chunk is None:
                    break
                try:
                    running[pool.submit(_worker_task, chunk.runs)] = chunk
                except BrokenProcessPool:  # a worker died since the last wait
                    pending = itertools.chain([chunk], pending)
                    broken = True
            if not running and not broken:
                break
            done, _ = wait(running, return_when=FIRST_COMPLETED) if running else ((), ())
            for future in done:
                chunk = running.pop(future)
                try:
                    frame = _received(fly, future.result())
                except BrokenProcessPool:
                    retry.append(chunk)
                    broken = True
                except Exception:
                    retry.append(chunk)
                else:
                    on_done(chunk, frame, True)
            if broken:  # every running task is lost with the pool: retry them, start anew
                retry.extend(running.values())
                running.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                pool = _pool(fly, aircraft_file, study, workers)
        for chunk in sorted(retry, key=lambda c: c.first):
            pool = _retry(pool, chunk, fly, aircraft_file, study, on_done, workers)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _retry(pool: ProcessPoolExecutor, chunk: Chunk, fly: FlyBatch, aircraft_file: Path,
           study: Study, on_done: OnDone, workers: int) -> ProcessPoolExecutor:
    """The second and last attempt at a chunk, alone on the pool."""
    try:
        frame = _received(fly, pool.submit(_worker_task, chunk.runs).result())
    except BrokenProcessPool as exc:
        on_done(chunk, failed_chunk(chunk.runs, exc), False)
        pool.shutdown(wait=False, cancel_futures=True)
        return _pool(fly, aircraft_file, study, workers)
    except Exception as exc:
        on_done(chunk, failed_chunk(chunk.runs, exc), False)
    else:
        on_done(chunk, frame, True)
    return pool


def _run_dask(chunks: Iterable[Chunk], fly: FlyBatch, aircraft: Any, study: Study,
              on_done: OnDone, scheduler: str) -> None:
    """Fly on a Dask cluster; Dask retries a failed task once (``retries=1``)."""
    try:
        from distributed import Client, as_completed  # the optional ``dask`` extra
    except ImportError:
        raise StudyError("executor 'dask' needs dask.distributed: pip install "
                         "'perfbox[dask]'") from None
    with Client(scheduler) as client:
        shared = client.scatter([fly, aircraft, study], broadcast=True)
        nworkers = max(1, len(client.scheduler_info().get("workers", {})))
        pending = iter(chunks)
        owner: dict[Any, Chunk] = {}

        def submit() -> Any:
            chunk = next(pending, None)
            if chunk is None:
                return None
            future = client.submit(_dask_task, *shared, chunk.runs, pure=False, retries=1)
            owner[future.key] = chunk
            return future

        first = [f for f in (submit() for _ in range(2 * nworkers)) if f is not None]
        completed = as_completed(first)
        for future in completed:
            chunk = owner.pop(future.key)
            try:
                frame = future.result()
            except Exception as exc:
                on_done(chunk, failed_chunk(chunk.runs, exc), False)
            else:
                on_done(chunk, frame, True)
            future.release()
            new = submit()
            if new is not None:
                completed.add(new)
