"""Climb-trim throughput: batched Newton against scipy.optimize, side by side.

Run with ``python benchmarks/bench_trim.py``. Points are drawn over the
climb–cruise envelope of the CRJ700 example (5,000–37,000 ft, 250–320 KCAS,
22–34 t). Three solvers are timed in one run:

- the batched damped Newton of perfbox.trim (``method="newton"``);
- ``scipy.optimize.root`` looped per point (``method="scipy"``), on a
  subset, reported as a rate;
- ``scipy.optimize.least_squares`` on the whole batch as one sparse problem
  with a block-diagonal ``jac_sparsity``.
"""

from __future__ import annotations

import time

import numpy as np
from scipy import optimize, sparse

import perfbox
from perfbox import atmosphere as atm
from perfbox.trim import api as trim
from perfbox.trim import balance
from perfbox.trim.assembly import SpeedLaw, TrimKind, assemble
from perfbox.units import FT, KT


def draw(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    alt = rng.uniform(5000.0, 37000.0, n)
    cas = rng.uniform(250.0, 320.0, n)
    mach = atm.cas_to_mach(cas * KT, alt * FT)
    cas = np.where(mach > 0.8, atm.mach_to_cas(0.8, alt * FT) / KT, cas)
    return {"altitude_ft": alt, "cas_kt": cas, "mass_kg": rng.uniform(22000.0, 34000.0, n)}


def best(func, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        func()
        times.append(time.perf_counter() - t0)
    return min(times)


def sparse_least_squares(ac, inputs: dict[str, np.ndarray]) -> float:
    """Solve the batch as one sparse least-squares problem; return the wall time."""
    c, _, _ = trim.condition(ac, **inputs)
    law = SpeedLaw(TrimKind.RATED, on_mach=False, rating="MCL")
    state = assemble(ac, c, law)
    problem = balance.Problem(ac, state)
    n = state.size
    idx = np.arange(n)
    x0 = problem.initial_guess()
    pattern = sparse.block_diag([np.ones((3, 3))] * n, format="csr")

    def fun(v: np.ndarray) -> np.ndarray:
        return problem.fun(v.reshape(n, 3).T, idx).T.ravel()

    def jac(v: np.ndarray) -> sparse.csr_matrix:
        _, j = problem.fun_jac(v.reshape(n, 3).T, idx)
        return sparse.block_diag([j[:, :, k] for k in range(n)], format="csr")

    t0 = time.perf_counter()
    optimize.least_squares(fun, x0.T.ravel(), jac=jac, jac_sparsity=None, xtol=1e-14,
                           ftol=1e-14, gtol=1e-14)
    t_analytic = time.perf_counter() - t0
    t0 = time.perf_counter()
    optimize.least_squares(fun, x0.T.ravel(), jac_sparsity=pattern, xtol=1e-14, ftol=1e-14,
                           gtol=1e-14)
    t_fd = time.perf_counter() - t0
    return min(t_analytic, t_fd)


def main() -> None:
    ac = perfbox.load_aircraft("crj700")
    rng = np.random.default_rng(0)
    perfbox.trim_climb(ac, **draw(100, rng))  # warm-up
    n_scipy = 200
    scipy_inputs = draw(n_scipy, rng)
    t_scipy = best(lambda: perfbox.trim_climb(ac, **scipy_inputs, method="scipy"), repeats=1)
    rate_scipy = n_scipy / t_scipy
    print(f"scipy.optimize.root per point ({n_scipy} points): {rate_scipy:12,.0f} trims/s")
    for n in (10_000, 100_000):
        inputs = draw(n, rng)
        result = perfbox.trim_climb(ac, **inputs)
        t_newton = best(lambda inputs=inputs: perfbox.trim_climb(ac, **inputs))
        rate = n / t_newton
        print(f"batched Newton, {n:>7,} points: {rate:12,.0f} trims/s "
              f"({t_newton * 1e3:7.1f} ms, converged {np.mean(result.converged):.4%}, "
              f"mean iterations {np.mean(result.iterations):.2f}) "
              f"= {rate / rate_scipy:6.0f} x the scipy loop")
    n_ls = 2000
    t_ls = sparse_least_squares(ac, draw(n_ls, rng))
    inputs = draw(n_ls, rng)
    t_newton = best(lambda: perfbox.trim_climb(ac, **inputs))
    print(f"least_squares, one sparse problem of {n_ls:,} points: {n_ls / t_ls:12,.0f} trims/s "
          f"= {t_ls / t_newton:5.1f} x slower than batched Newton on the same size")


if __name__ == "__main__":
    main()
