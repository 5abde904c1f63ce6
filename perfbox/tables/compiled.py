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
"""

from __future__ import annotations

import functools
import importlib.util
import os
from collections.abc import Callable
from typing import Any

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
