"""The atmosphere's compiled fast paths (perfbox.atmosphere.node_kernel) against numpy's.

The numpy functions of :mod:`perfbox.atmosphere.kernels` under ``set_kernel("numpy")`` are
the reference. The compiled path does the same operations in the same order, so its
values equal numpy's to the last bit or two of the transcendental functions (libm's
against numpy's own loops: equal on x86-64 without AVX-512, 1 ulp apart where numpy
vectorises them), and a point out of range raises numpy's error with its message.
"""

from __future__ import annotations

import numpy as np
import pytest
from kernel_compare import both

from perfbox import compiled
from perfbox.atmosphere import kernels as K
from perfbox.atmosphere import node_kernel
from perfbox.atmosphere.constants import A0, H_MAX
from perfbox.errors import EnvelopeError
from perfbox.units import KT

pytest.importorskip("numba")
pytestmark = pytest.mark.usefixtures("kernel_choice")

RTOL = 4e-15
"""Relative agreement with numpy [-] (a few ulp through the chains of exp and log)."""


def _points(n: int, seed: int) -> dict[str, np.ndarray]:
    """Random nodes of the flight envelope: -1,000 ft to FL410 (both layers of the
    tropopause), ΔISA ±30 K, CAS 100-350 kt, Mach 0.2-0.85, TAS 60-260 m/s."""
    rng = np.random.default_rng(seed)
    h = rng.uniform(-300.0, 12500.0, n)
    h[: min(n, 3)] = [11000.0, 0.0, 10000.0][: min(n, 3)]  # on the tropopause, sea level
    cas = rng.uniform(100.0, 350.0, n) * KT
    # a CAS whose Mach stays subsonic at the altitude: at most that of Mach 0.94
    compiled.set_kernel("numpy")
    cas = np.minimum(cas, K.mach_to_cas_array(np.full(n, 0.94), h, np.zeros(n)))
    return {"h": h, "isa": rng.uniform(-30.0, 30.0, n), "cas": cas,
            "mach": rng.uniform(0.2, 0.85, n), "tas": rng.uniform(60.0, 260.0, n)}


CASES = {  # the function, its arguments, and the compiled driver it runs (and its outputs)
    "cas_to_mach_tas_array": (("cas", "h", "isa"), "_cas_to_mach_tas", 2),
    "mach_to_cas_tas_array": (("mach", "h", "isa"), "_mach_to_cas_tas", 2),
    "cas_to_mach_array": (("cas", "h", "isa"), "_cas_to_mach_tas", 2),
    "mach_to_cas_array": (("mach", "h", "isa"), "_mach_to_cas_tas", 2),
    "density_array": (("h", "isa"), "_density", 1),
    "rate_ratio_unchecked": (("h", "isa"), "_rate_ratio", 1),
    "dtas_dh_constant_cas_unchecked": (("cas", "h", "isa"), "_dtas_dh_cas", 1),
    "dtas_dh_constant_mach_unchecked": (("mach", "h", "isa"), "_dtas_dh_mach", 1),
    "cas_partials_unchecked": (("tas", "h", "isa"), "_cas_partials", 2),
}


def _tuple(value):
    return value if isinstance(value, tuple) else (value,)


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("n", [1, 37, node_kernel.MAX_POINTS])
def test_fast_paths_equal_numpy(name, n):
    p = _points(n, seed=n)
    names, driver, outputs = CASES[name]
    args = [p[a] for a in names]
    ref, got = both(lambda: getattr(K, name)(*args))
    for r, g in zip(_tuple(ref), _tuple(got), strict=True):
        assert g.shape == r.shape == (n,) and g.dtype == np.float64
        np.testing.assert_allclose(g, r, rtol=RTOL, atol=0.0)
    assert node_kernel.compute(driver, outputs, *args) is not None  # it ran compiled


def test_shapes_and_the_numpy_path():
    """A 2-D grid keeps its shape; 0-d arrays (numpy then returns its scalars), arrays of
    other shapes (numpy broadcasts them), other dtypes and more than MAX_POINTS points
    take numpy's path."""
    p = _points(60, seed=5)
    grid = [p["cas"].reshape(6, 10), p["h"].reshape(6, 10), p["isa"].reshape(6, 10)]
    ref, got = both(lambda: K.cas_to_mach_tas_array(*grid))
    for r, g in zip(ref, got, strict=True):
        assert g.shape == (6, 10)
        np.testing.assert_allclose(g, r, rtol=RTOL, atol=0.0)
    ref, got = both(lambda: K.density_array(p["h"][3].reshape(()), p["isa"][3].reshape(())))
    assert np.shape(got) == () and type(got) is type(ref) and got == ref
    compiled.set_kernel("numba")
    assert node_kernel.compute("_density", 1, p["h"][3].reshape(()), p["isa"][3].reshape(())
                               ) is None
    assert node_kernel.compute("_density", 1, p["h"], p["isa"][:1]) is None  # broadcast
    frozen = p["h"].copy()
    frozen.setflags(write=False)  # (copied for the compiled call: no second signature)
    assert node_kernel.compute("_density", 1, frozen, p["isa"]) is not None
    assert [sig for sig in node_kernel._drivers["_density"].signatures
            if any(getattr(a, "readonly", False) for a in sig)] == []
    assert node_kernel.compute("_density", 1, p["h"], p["isa"].astype(np.float32)) is None
    big = np.zeros(node_kernel.MAX_POINTS + 1)
    assert node_kernel.compute("_density", 1, big, big) is None
    assert K.density_array(big, big)[0] == pytest.approx(1.225, rel=1e-4)  # numpy's
    compiled.set_kernel("numpy")
    assert node_kernel.compute("_density", 1, p["h"], p["isa"]) is None


@pytest.mark.parametrize("name, args", [
    ("cas_to_mach_tas_array", ([100.0, 150.0], [1000.0, H_MAX + 10.0], [0.0, 0.0])),
    ("cas_to_mach_tas_array", ([100.0, A0], [1000.0, 1000.0], [0.0, 0.0])),
    ("cas_to_mach_tas_array", ([100.0, 300.0], [1000.0, 12000.0], [0.0, 0.0])),  # Mach > 1
    ("mach_to_cas_tas_array", ([0.5, 1.0], [1000.0, 1000.0], [0.0, 0.0])),
    ("density_array", ([1000.0, 2000.0], [0.0, -400.0])),  # T below 0 K
    ("density_array", ([1000.0, np.nan], [0.0, 0.0])),
    ("mach_to_cas_array", ([0.5, 0.6], [1000.0, 1000.0], [0.0, np.inf])),
])
def test_out_of_range_raises_numpys_error(name, args):
    arrays = [np.array(a, dtype=float) for a in args]
    messages = []
    for kernel in ("numpy", "numba"):
        compiled.set_kernel(kernel)
        with pytest.raises(EnvelopeError) as err:
            getattr(K, name)(*arrays)
        messages.append(str(err.value))
    assert messages[0] == messages[1]


def test_unchecked_paths_propagate_nan_as_numpy():
    """The unchecked functions take what they are given: a NaN altitude or deviation
    gives NaN where numpy's does (its minimum, maximum and ``where`` on NaN)."""
    h = np.array([np.nan, 5000.0, 15000.0, np.nan])
    d = np.array([0.0, np.nan, 0.0, 5.0])
    v = np.array([150.0, 150.0, np.nan, 150.0])
    for name, args in (("rate_ratio_unchecked", (h, d)),
                       ("dtas_dh_constant_cas_unchecked", (v, h, d)),
                       ("dtas_dh_constant_mach_unchecked", (v / 300.0, h, d)),
                       ("cas_partials_unchecked", (v, h, d))):
        ref, got = both(lambda n=name, a=args: getattr(K, n)(*a))
        for r, g in zip(_tuple(ref), _tuple(got), strict=True):
            assert np.array_equal(np.isnan(r), np.isnan(g)), name
            np.testing.assert_allclose(g[~np.isnan(g)], r[~np.isnan(r)], rtol=RTOL)
