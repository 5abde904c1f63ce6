"""The compiled table lookups (perfbox.tables.grid_kernel) against GridGroup's numpy ones.

The numpy interpolation of GridGroup.evaluate_stacked is the reference. The compiled one
finds the same cells and forms the same fractions, then interpolates with the same
operations in the same order (axes from the last to the first, low + (high - low) f,
the slopes carried like the values), so values and slopes must be equal bit for bit,
NaN where numpy has NaN; the in-range flags and the errors the same. Every table group
of the CRJ700 example is checked: the wing-body, tail, engine (up to four axes) and
configuration groups.
"""

from __future__ import annotations

import numpy as np
import pytest

import perfbox
from perfbox import compiled
from perfbox.errors import TableError
from perfbox.tables.grid import GridGroup

pytest.importorskip("numba")
pytestmark = pytest.mark.usefixtures("kernel_choice")


def _groups():
    ac = perfbox.load_aircraft("crj700")
    found: dict[int, GridGroup] = {}

    def walk(obj, depth):
        if depth > 3:
            return
        if isinstance(obj, GridGroup):
            found.setdefault(id(obj), obj)
        elif isinstance(obj, (list, tuple)):
            for item in obj:
                walk(item, depth + 1)
        elif isinstance(obj, dict):
            for item in obj.values():
                walk(item, depth + 1)
        elif hasattr(obj, "__dict__") and type(obj).__module__.startswith("perfbox"):
            for item in vars(obj).values():
                walk(item, depth + 1)

    walk(ac, 0)
    return list(found.values())


GROUPS = _groups()


def test_every_kind_of_group_is_found():
    dims = {len(g.grids) for g in GROUPS}
    assert dims == {1, 2, 3, 4} and len(GROUPS) >= 8


def _points(group, n, seed, *, inside=False):
    """Points within and beyond each axis (10 % of the span), some on the nodes, one NaN."""
    rng = np.random.default_rng(seed)
    coords = []
    for grid in group.grids:
        lo, hi = grid[0], grid[-1]
        span = 0.0 if inside else 0.1 * (hi - lo)
        x = rng.uniform(lo - span, hi + span, n)
        x[::7] = rng.choice(grid, x[::7].size)  # exactly on nodes: the cell above
        if not inside:
            x[3] = np.nan
        coords.append(x)
    return coords


def _both(group, coords, policy, gradient, leading=None):
    compiled.set_kernel("numpy")
    ref = group.evaluate_stacked(coords, policy, gradient, leading=leading)
    compiled.set_kernel("numba")
    fast = group.evaluate_stacked(coords, policy, gradient, leading=leading)
    return ref, fast


def _equal(ref, fast):
    np.testing.assert_array_equal(fast[0], ref[0])  # (NaN equals NaN here)
    assert len(fast[1]) == len(ref[1])
    for a, b in zip(ref[1], fast[1], strict=True):
        np.testing.assert_array_equal(b, a)
    np.testing.assert_array_equal(fast[2], ref[2])


@pytest.mark.parametrize("group", GROUPS, ids=lambda g: "+".join(g.names))
@pytest.mark.parametrize("policy", ["clip", "nan"])
@pytest.mark.parametrize("gradient, leading", [(False, None), (True, None), (True, 1)])
def test_values_and_slopes_are_numpys(group, policy, gradient, leading):
    coords = _points(group, 200, 1)  # (values-only lookups go compiled up to 256 points)
    ref, fast = _both(group, coords, policy, gradient, leading)
    assert not ref[2].all() and ref[2].any()  # points inside and outside
    _equal(ref, fast)


@pytest.mark.parametrize("group", GROUPS, ids=lambda g: "+".join(g.names))
def test_in_range_without_clipping_and_the_raise_error(group):
    coords = _points(group, 300, 2, inside=True)
    _equal(*_both(group, coords, "raise", True))
    coords[0] = coords[0].copy()
    coords[0][5] = group.grids[0][-1] + 1.0  # one point beyond the first axis
    messages = []
    for name in ("numpy", "numba"):
        compiled.set_kernel(name)
        with pytest.raises(TableError) as info:
            group.evaluate_stacked(coords, "raise", False)
        messages.append(str(info.value))
    assert messages[0] == messages[1]


def test_single_points_and_small_batches():
    group = next(g for g in GROUPS if len(g.grids) == 4)
    for n in (1, 2, 17):
        _equal(*_both(group, _points(group, n, 3, inside=True), "clip", True))
