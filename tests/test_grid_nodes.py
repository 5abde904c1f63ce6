"""A segment's node grid: perfbox.flight.segments.subdivide, and its compiled twin
(perfbox.flight.grid_nodes) against it, bit for bit (the same counts and arithmetic)."""

from __future__ import annotations

import numpy as np
import pytest
from kernel_compare import both

from perfbox import compiled
from perfbox.flight import grid_nodes
from perfbox.flight.segments import subdivide

pytestmark = pytest.mark.usefixtures("kernel_choice")


def test_subdivide_closed_form():
    """0 → 1,000 in steps of at most 300: four equal steps of 250; a piece of exactly
    two steps gets two (not three: the 1e-9 allowance); an empty piece adds no node;
    a shorter row is padded with its end."""
    compiled.set_kernel("numpy")
    out = subdivide(np.array([[0.0, 1000.0, 1000.0, 1600.0], [0.0, 0.0, 0.0, 300.0]]), 300.0)
    assert out.shape == (2, 7)
    np.testing.assert_array_equal(out[0], [0.0, 250.0, 500.0, 750.0, 1000.0, 1300.0, 1600.0])
    np.testing.assert_array_equal(out[1], [0.0, 300.0, 300.0, 300.0, 300.0, 300.0, 300.0])


def _breaks(m: int, p: int, seed: int) -> np.ndarray:
    """Non-decreasing breakpoints per row: random, with a repeated value (an empty piece)
    where p > 2, rows of no extent, and pieces of exact multiples of the step (100)."""
    rng = np.random.default_rng(seed)
    b = np.sort(rng.uniform(0.0, 12000.0, (m, p)), axis=1)
    if p > 2:
        b[:, 2] = b[:, 1]
    b[::4] = b[::4, :1]  # no extent
    b[1::4, 1] = b[1::4, 0] + 500.0  # exactly five steps
    return np.maximum.accumulate(b, axis=1)


@pytest.mark.parametrize("m, p", [(1, 2), (1, 6), (3, 5), (2000, 6)])
def test_compiled_grid_equals_numpy(m, p):
    pytest.importorskip("numba")
    b = _breaks(m, p, seed=m + p)
    ref, got = both(lambda: subdivide(b, 100.0))
    assert got.shape == ref.shape and np.array_equal(got, ref)
    assert grid_nodes.subdivide(b, 100.0) is not None  # it ran compiled
    b.setflags(write=False)  # (copied for the compiled call: no second signature)
    assert np.array_equal(grid_nodes.subdivide(b, 100.0), ref)


def test_compiled_grid_declines_what_it_does_not_cover():
    pytest.importorskip("numba")
    compiled.set_kernel("numba")
    b = _breaks(3, 4, seed=1)
    assert grid_nodes.subdivide(b.astype(np.float32), 100.0) is None
    assert grid_nodes.subdivide(b[:, :1], 100.0) is None
    assert grid_nodes.subdivide(b, 0.0) is None
    compiled.set_kernel("numpy")
    assert grid_nodes.subdivide(b, 100.0) is None
