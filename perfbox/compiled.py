"""Which code computes: the compiled kernels (the optional ``fast`` extra, numba) or numpy.

With numba installed, the trim solver (:mod:`perfbox.trim.kernel`), the winglet twist
search (:mod:`perfbox.trim.twist_kernel`) and the table lookups of
:class:`~perfbox.tables.grid.GridGroup` (:mod:`perfbox.tables.grid_kernel`) run
compiled code that does what their numpy reference does, point by point. Which runs is
one process-wide choice (:func:`set_kernel`, else the environment variable
``PERFBOX_KERNEL``): ``"auto"`` (the default) takes numba when it can be imported,
``"numpy"`` never does, ``"numba"`` insists on it. numba is imported, and each kernel
compiled (or loaded from numba's cache beside its module), on its first use, never by
``import perfbox``.

The compiled kernels that take many points at once (the trim solver, the twist search,
the winglet terms, the rated engine lookups) release the GIL: a call with many points is
split into parts solved in threads (:func:`set_threads`, else ``PERFBOX_THREADS``, else
the cores; :func:`run_split`), with the same results bit for bit.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import operator
import os
import threading
from collections.abc import Callable, Iterator
from typing import Any, TypeVar

import numpy as np

from perfbox.errors import PerfboxError

KERNELS = ("auto", "numpy", "numba")
"""The choices of :func:`set_kernel` and of ``PERFBOX_KERNEL``."""

ENVIRONMENT = "PERFBOX_KERNEL"
"""The environment variable that chooses the kernel when :func:`set_kernel` has not."""

_chosen: str | None = None  # the choice of set_kernel (None: the environment's or "auto")


@functools.cache
def numba_available() -> bool:
    """Whether numba can be imported (found without importing it, once per process)."""
    return importlib.util.find_spec("numba") is not None


def _checked(name: object, what: str) -> str:
    if not isinstance(name, str) or name.strip().lower() not in KERNELS:
        raise PerfboxError(f"{what} = {name!r} is not one of {KERNELS}")
    name = name.strip().lower()
    if name == "numba" and not numba_available():
        raise PerfboxError(f"{what} = 'numba' needs the numba package, which is not installed "
                           "(pip install 'perfbox[fast]'), or choose 'numpy' or 'auto'")
    return name


def set_kernel(name: str | None) -> str:
    """Choose the compiled kernels or numpy for the whole process.

    Parameters
    ----------
    name : {"auto", "numpy", "numba"} or None
        ``"auto"``: the compiled kernels when numba is installed, else numpy;
        ``"numpy"``: always the numpy reference path; ``"numba"``: the compiled kernels
        (an error when numba is not installed). None: back to the environment variable
        ``PERFBOX_KERNEL`` (``"auto"`` when it is unset).

    Returns
    -------
    str
        The kernel now in use, ``"numpy"`` or ``"numba"``.

    Raises
    ------
    PerfboxError
        An unknown name, or ``"numba"`` without numba.
    """
    global _chosen
    _chosen = None if name is None else _checked(name, "kernel")
    return kernel_name()


def kernel_name() -> str:
    """The kernel in use, ``"numpy"`` or ``"numba"`` (see :func:`set_kernel`).

    Raises
    ------
    PerfboxError
        ``PERFBOX_KERNEL`` names an unknown kernel, or ``numba`` without numba.
    """
    name = _chosen
    if name is None:
        name = _checked(os.environ.get(ENVIRONMENT, "auto") or "auto", ENVIRONMENT)
    if name == "auto":
        return "numba" if numba_available() else "numpy"
    return name


THREADS_ENVIRONMENT = "PERFBOX_THREADS"
"""The environment variable that sets the kernels' threads when :func:`set_threads` has
not."""
MIN_POINTS_PER_THREAD = 2_000
"""The fewest points a thread of a split kernel call takes: below twice this a call runs
in the calling thread alone (starting and joining a thread costs about 0.1 ms, the time
of some 100 trims)."""

_threads: int | None = None  # the choice of set_threads (None: the environment's or the cores)
T = TypeVar("T")


def set_threads(count: int | None) -> int:
    """Choose how many threads a large compiled solve may use, for the whole process.

    The compiled trim solver, twist search, winglet terms and rated engine lookups run
    their points one at a time in code that releases the GIL; a call with many points
    (the trims of a large batch) is split into contiguous parts solved in threads, and
    the parts' results joined in order: the same numbers, bit for bit, as one thread
    gives (every point is solved on its own).

    Parameters
    ----------
    count : int or None
        Threads [-], at least 1 (1: never split). None: back to the environment variable
        ``PERFBOX_THREADS``, else the cores this process may run on.

    Returns
    -------
    int
        The thread count now in use.

    Raises
    ------
    PerfboxError
        A count that is not a whole number of at least 1.
    """
    global _threads
    _threads = None if count is None else _thread_count(count, "threads")
    return threads()


@contextlib.contextmanager
def using_threads(count: int) -> Iterator[int]:
    """:func:`set_threads` ``count`` inside a ``with`` block, the choice before restored
    after it."""
    global _threads
    before = _threads
    try:
        yield set_threads(count)
    finally:
        _threads = before


def _thread_count(value: object, what: str) -> int:
    count = None
    if not isinstance(value, bool):
        try:
            count = int(value.strip()) if isinstance(value, str) else operator.index(value)
        except (TypeError, ValueError):
            count = None
    if count is None or count < 1:
        raise PerfboxError(f"{what} = {value!r} must be a whole number of threads, at least 1")
    return count


def threads() -> int:
    """The thread count of the compiled kernels (see :func:`set_threads`)."""
    if _threads is not None:
        return _threads
    given = os.environ.get(THREADS_ENVIRONMENT, "").strip()
    if given:
        return _thread_count(given, THREADS_ENVIRONMENT)
    return _cores()


@functools.cache
def _cores() -> int:
    """The cores this process may run on (once per process)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # (not on Linux)
        return max(1, os.cpu_count() or 1)


def split(n: int) -> list[tuple[int, int]]:
    """The parts ``[start, stop)`` of ``n`` points that a kernel call solves, one per
    thread: at most :func:`threads`, none under :data:`MIN_POINTS_PER_THREAD` points."""
    parts = max(1, min(threads(), n // MIN_POINTS_PER_THREAD))
    bounds = [n * i // parts for i in range(parts + 1)]
    return list(zip(bounds[:-1], bounds[1:], strict=True))


def run_split(solve: Callable[[int, int], T], n: int) -> list[T]:
    """``solve(start, stop)`` of each part of :func:`split` (n), in order: the first in
    the calling thread, the others each in a thread of its own, started for the call and
    joined before it returns (so that no thread outlives it: a process that forks later
    forks no pool). An exception in a part is raised here."""
    if n < 2 * MIN_POINTS_PER_THREAD:  # (the common case, without a look at the threads)
        return [solve(0, n)]
    parts = split(n)
    if len(parts) == 1:
        return [solve(0, n)]
    found: list[Any] = [None] * len(parts)
    failed: list[BaseException] = []

    def run(i: int) -> None:
        try:
            found[i] = solve(*parts[i])
        except BaseException as exc:  # raised again in the calling thread
            failed.append(exc)

    others = [threading.Thread(target=run, args=(i,), daemon=True)
              for i in range(1, len(parts))]
    for thread in others:
        thread.start()
    try:
        run(0)
    finally:
        for thread in others:
            thread.join()
    if failed:
        raise failed[0]
    return found


def part_of(values: Any, start: int, stop: int) -> Any:
    """The points ``start:stop`` of an array whose last axis runs over the points: the
    array itself when they are all of them, else a C-contiguous copy (the layout the
    kernels are compiled for)."""
    if start == 0 and stop == values.shape[-1]:
        return values
    return np.ascontiguousarray(values[..., start:stop])


def one_layout(values: np.ndarray) -> np.ndarray:
    """``values`` as the compiled kernels take an array, in one numba signature: itself
    when C-contiguous and writable, else a C-contiguous copy (a read-only array, a pandas
    column's say, or a strided view would have numba compile another signature: 0.6 s at
    its first call, measured)."""
    if values.flags.c_contiguous and values.flags.writeable:
        return values
    return np.array(values, order="C")


def joined(parts: list[Any]) -> Any:
    """The results of :func:`run_split`'s parts as one: an array, or each array of a
    tuple, joined along its last axis (the points) in the parts' order."""
    if len(parts) == 1:
        return parts[0]
    if isinstance(parts[0], tuple):
        return tuple(np.concatenate(pieces, axis=-1) for pieces in zip(*parts, strict=True))
    return np.concatenate(parts, axis=-1)


def run_joined(solve: Callable[[int, int], T], n: int) -> T:
    """:func:`run_split` of ``solve``, its parts' results :func:`joined`."""
    return joined(run_split(solve, n))


class PerPoint:
    """A kernel module's marker of its per-point functions: ``@marker`` on a function
    lists its name in :attr:`names`, which :func:`jit_functions` compiles (the
    functions stay plain Python until then)."""

    def __init__(self) -> None:
        self.names: list[str] = []

    def __call__(self, func: Callable[..., Any]) -> Callable[..., Any]:
        self.names.append(func.__name__)
        return func


def jit_functions(namespace: dict[str, Any], names: list[str], inline: tuple[str, ...],
                  imported: dict[str, Any] | None = None) -> None:
    """Compile a kernel module's per-point functions with numba, in place.

    Each of ``names`` in ``namespace`` (a module's ``globals()``) is replaced by its numba
    dispatcher (cached beside the module; those in ``inline`` inlined into their
    callers), so that the compiled functions call each other compiled; ``imported``
    first binds other kernels' dispatchers that they call.
    """
    import numba  # the optional extra: loaded only when a kernel is used

    namespace.update(imported or {})
    for name in names:
        option = "always" if name in inline else "never"
        jit = numba.njit(cache=True, error_model="numpy", nogil=True, inline=option)
        namespace[name] = jit(namespace[name])
