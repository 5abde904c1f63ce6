"""The compiled winglet terms (perfbox.aircraft.winglet.kernel) against numpy's.

WingletFit.twist_terms in numpy is the reference: the compiled function makes the same
sums in the same order, so its terms must equal numpy's bit for bit, for Mach numbers in
and outside the fit (clamped), NaN among them, and twists in, at and outside the range.
"""

from __future__ import annotations

import numpy as np
import pytest

import perfbox
from perfbox import compiled

pytest.importorskip("numba")


@pytest.fixture(scope="module")
def fit():
    return perfbox.load_aircraft("crj700").aero.winglet


def _terms(fit, kernel_name, mach, twist, policy):
    before = compiled.kernel_name()
    compiled.set_kernel(kernel_name)
    try:
        return fit.twist_terms(mach, twist, policy=policy)
    finally:
        compiled.set_kernel(before)


@pytest.mark.parametrize("n", [1, 7, 5000])
@pytest.mark.parametrize("policy", ["clip", "nan"])
def test_the_compiled_terms_are_numpys_bit_for_bit(fit, n, policy):
    rng = np.random.default_rng(n)
    lo, hi = fit.twist_range_deg
    m_lo, m_hi = fit.mach_range
    mach = rng.uniform(m_lo - 0.1, m_hi + 0.1, n)
    twist = rng.uniform(lo - 2.0, hi + 2.0, n)
    if n > 1:
        mach[0] = np.nan
        twist[-1] = fit.twist_ref_deg  # exactly zero terms there
    ref = _terms(fit, "numpy", mach, twist, policy)
    fast = _terms(fit, "numba", mach, twist, policy)
    assert fast.g.shape == ref.g.shape == (fit.order_alpha + 1, 3, n)
    np.testing.assert_array_equal(fast.g, ref.g)  # NaN where numpy's are NaN
    if policy == "nan":
        np.testing.assert_array_equal(fast.nan, ref.nan)
    if n > 1:
        assert np.all(fast.g[..., -1] == 0.0) and np.all(np.isnan(fast.g[..., 0]))


def test_other_shapes_take_the_numpy_path_with_the_same_result(fit):
    # (n, 1) Mach against (n, k) candidate twists: broadcast, numpy's arrays
    mach = np.linspace(0.5, 0.8, 6)[:, None]
    twist = np.linspace(-3.0, 3.0, 4)[None, :]
    fast = _terms(fit, "numba", mach, twist, "clip")
    flat = _terms(fit, "numba", np.repeat(mach.ravel(), 4), np.tile(twist.ravel(), 6), "clip")
    np.testing.assert_array_equal(fast.flat().g, flat.g)
