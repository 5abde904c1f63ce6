"""The numpy reference path against the compiled kernels, for the kernel test modules."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from perfbox import compiled


def both(solve: Callable[[], Any]) -> tuple[Any, Any]:
    """``solve()`` with the numpy path, then with the compiled kernels (skipped without
    numba); the caller's ``kernel_choice`` fixture restores the process-wide choice."""
    pytest.importorskip("numba")
    compiled.set_kernel("numpy")
    ref = solve()
    compiled.set_kernel("numba")
    return ref, solve()
