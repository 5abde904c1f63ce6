"""Drawing the random fields of a study: designs, the Gaussian copula, the Saltelli layout.

Determinism. The scenarios are a function of the study definition alone
(seed, ``n_scenarios``, the fields, ``[sampling]`` and ``[wind_error]``), and
any range of them can be drawn alone with the same values as in the whole
table (:func:`draw_random_fields` with ``first``, ``stop``): a plain field's
stream is ``PCG64(seed)`` advanced by ``j n + first`` draws (field ``j`` of the
alphabetical order; each value takes one 64-bit draw), a plain design's by
``first d``; a Sobol or Halton engine is rebuilt from the seed (the same
scrambling) and fast-forwarded to ``first``; a Saltelli row of block ``k`` is
built from row ``r mod n`` of its base sequence; a Latin hypercube, whose
strata are permutations over all ``n`` points, is drawn whole once by the
caller (:func:`lhs_design`, 4 bytes per scenario and column) and sliced. The
chunk size, the number of workers and the executor therefore change no value,
and a resumed run sees the same scenarios as the interrupted one.

Methods (``sampling.method``):

- ``"random"``: without correlations each field is drawn by one vectorised call on
  ``numpy.random.Generator(PCG64(seed))``, the fields in alphabetical order (the
  draws of the earlier uniform/normal/choice sampler, unchanged); with
  correlations a ``(n, d)`` block of uniforms is drawn at once;
- ``"lhs"``, ``"sobol"``, ``"halton"``: :mod:`scipy.stats.qmc` (scrambled, seeded
  from the same generator) gives an ``(n, d)`` design, one column per random
  field in alphabetical order.

A ``[wind_error]`` adds two columns after the random fields, mapped to the
forecast errors of the tailwind at its two levels (:func:`wind_errors`).

Each column is mapped through the field's inverse CDF
(:func:`perfbox.studies.distributions.quantile`). Correlated fields first have
their uniforms coupled by a Gaussian copula: ``z = Φ⁻¹(u) Lᵀ`` with ``L`` the
Cholesky factor of the correlation matrix, ``u' = Φ(z)`` (the rank
correlation of the outputs follows the matrix; with LHS or QMC the coupled
columns lose part of their stratification).

With ``sobol_indices = true`` (method ``"sobol"``) a Sobol sequence of
dimension ``2d`` gives the matrices ``A`` (first ``d`` columns) and ``B`` (the
rest); the scenarios are the blocks ``A, B, AB₁ … AB_d`` of ``n_scenarios`` rows
each, ``AB_i`` being ``A`` with column ``i`` taken from ``B`` (Saltelli 2010).
"""

from __future__ import annotations

import warnings

import numpy as np
import numpy.typing as npt
from scipy import special

from perfbox.errors import StudyError
from perfbox.studies.distributions import quantile, truncation
from perfbox.studies.spec import WIND_ERROR_COLUMNS, FieldSpec, Study, WindError

FloatArray = npt.NDArray[np.float64]


def design(method: str, n: int, d: int, rng: np.random.Generator) -> FloatArray:
    """An ``(n, d)`` array of uniforms in [0, 1) from the given method.

    Parameters
    ----------
    method : {"random", "lhs", "sobol", "halton"}
    n, d : int
        Number of points and dimensions.
    rng : numpy.random.Generator
        The source of randomness (scrambling for QMC).
    """
    if method == "random":
        return rng.random((n, d))
    from scipy.stats import qmc  # its import takes about half a second: only when asked

    engines = {"lhs": qmc.LatinHypercube, "sobol": qmc.Sobol, "halton": qmc.Halton}
    engine = engines[method](d, rng=rng) if method == "lhs" else engines[method](
        d, scramble=True, rng=rng)
    with warnings.catch_warnings():  # Sobol balance needs n = 2^k; others are allowed
        warnings.simplefilter("ignore", UserWarning)
        return engine.random(n)


def correlate(u: FloatArray, correlation: npt.ArrayLike) -> FloatArray:
    """Couple the columns of ``u`` by a Gaussian copula with the given correlation.

    Parameters
    ----------
    u : numpy.ndarray
        ``(n, k)`` independent uniforms.
    correlation : array_like
        ``(k, k)`` symmetric positive-definite matrix with a unit diagonal.

    Returns
    -------
    numpy.ndarray
        ``(n, k)`` uniforms whose normal scores have that correlation.

    References
    ----------
    R. B. Nelsen, *An Introduction to Copulas*, 2nd ed., Springer, 2006, §2.9.
    """
    lower = np.linalg.cholesky(np.asarray(correlation, dtype=float))
    z = special.ndtri(np.clip(u, 1e-12, 1.0 - 1e-12))
    return special.ndtr(z @ lower.T)


def check_correlation(matrix: npt.ArrayLike, key: str) -> None:
    """Raise :class:`StudyError` unless ``matrix`` is a valid correlation matrix."""
    c = np.asarray(matrix, dtype=float)
    if not np.allclose(c, c.T, atol=1e-12):
        raise StudyError(f"{key}: the correlation matrix must be symmetric")
    if not np.allclose(np.diag(c), 1.0):
        raise StudyError(f"{key}: the diagonal must be 1")
    if np.any(np.abs(c) > 1.0):
        raise StudyError(f"{key}: correlations must lie in [-1, 1]")
    try:
        np.linalg.cholesky(c)
    except np.linalg.LinAlgError:
        raise StudyError(f"{key}: the correlation matrix is not positive definite") from None


def draw_random_fields(study: Study, n: int, first: int = 0, stop: int | None = None, *,
                       lhs: LatinHypercube | None = None) -> dict[str, FloatArray]:
    """Draw every random field of ``study`` for the scenarios ``first`` to ``stop``
    (excluded) of ``n`` (see the module docstring): the same values whatever the range.

    Parameters
    ----------
    study : Study
    n : int
        The study's number of scenarios (the design's length).
    first, stop : int
        The range of scenarios to draw (default: all).
    lhs : LatinHypercube, optional
        The study's whole Latin hypercube (:func:`lhs_design`), drawn once by the
        caller; computed here when not given.

    Returns
    -------
    dict
        Field name -> values, in the field's unit; with a ``wind_error`` also the
        errors at its two levels (:data:`perfbox.studies.spec.WIND_ERROR_COLUMNS`) [kt].
    """
    stop = n if stop is None else stop
    specs = study.random_fields
    options = study.sampling
    d = study.design_dimensions
    if options.method == "random" and not options.correlated:
        out = {spec.name: _legacy_draw(spec, _stream(study.seed, j * n + first), stop - first)
               for j, spec in enumerate(specs)}
        if study.wind_error is not None:
            u = np.column_stack([_stream(study.seed, j * n + first).random(stop - first)
                                 for j in range(len(specs), d)])
            out.update(wind_errors(study.wind_error, u))
        return out
    names = [spec.name for spec in specs]
    if options.sobol_indices:
        u = saltelli_block(n // study.design_blocks, len(specs), study.seed, first, stop)
    elif options.method == "lhs":
        u = (lhs_design(study, n) if lhs is None else lhs).rows(first, stop)
    else:
        u = design_block(options.method, d, study.seed, first, stop)
    if options.correlated:
        columns = [names.index(name) for name in options.correlated]
        u[:, columns] = correlate(u[:, columns], options.correlation)
    out = {spec.name: quantile(spec, u[:, j]) for j, spec in enumerate(specs)}
    if study.wind_error is not None:
        out.update(wind_errors(study.wind_error, u[:, len(specs):]))
    return out


def _stream(seed: int, skip: int) -> np.random.Generator:
    """The study's generator ``PCG64(seed)`` advanced by ``skip`` draws (one 64-bit
    draw per uniform, normal-by-inversion or choice value)."""
    bits = np.random.PCG64(seed)
    bits.advance(skip)
    return np.random.Generator(bits)


class LatinHypercube:
    """The ``(n, d)`` Latin hypercube of :func:`design` (``scipy.stats.qmc.LatinHypercube``,
    scrambled, seeded with ``PCG64(seed)``), held as its strata and drawn by rows.

    With the generator the engine spawns from the given one, scipy draws the ``n d``
    uniforms of the points within their strata first, then shuffles ``1 … n`` once
    per column, and returns ``(rank − uniform) / n``. The ranks are kept here (4
    bytes per scenario and column up to 2³¹ scenarios), the uniforms of rows
    ``first`` to ``stop`` drawn again from that generator advanced by ``first d``
    draws, so :meth:`rows` gives scipy's values bit for bit at half the memory of the
    whole design, and drawing it takes one ``(d, n)`` array instead of three of
    ``n d`` values.
    """

    def __init__(self, n: int, d: int, seed: int) -> None:
        from scipy.stats import qmc  # as in design(): imported only when asked

        self.n, self.d = n, d
        engine = qmc.LatinHypercube(d, rng=np.random.Generator(np.random.PCG64(seed)))
        self._state = engine.rng.bit_generator.state  # the engine's own generator
        kind = np.int32 if n < 2**31 else np.int64
        rng = self._advanced(n * d)  # past the n d uniforms
        self.ranks = np.empty((d, n), dtype=kind)
        for row in self.ranks:
            row[:] = np.arange(1, n + 1, dtype=kind)
            rng.shuffle(row)

    def _advanced(self, skip: int) -> np.random.Generator:
        bits = np.random.PCG64()
        bits.state = self._state
        bits.advance(skip)
        return np.random.Generator(bits)

    def rows(self, first: int, stop: int) -> FloatArray:
        """Rows ``first`` to ``stop`` (excluded) of the design, ``(stop − first, d)``."""
        uniforms = self._advanced(first * self.d).random((stop - first, self.d))
        return (self.ranks[:, first:stop].T - uniforms) / self.n


def lhs_design(study: Study, n: int) -> LatinHypercube:
    """The study's whole Latin hypercube of ``n`` points (a Latin hypercube's strata are a
    permutation over all ``n`` points, so it is drawn whole: :class:`LatinHypercube`)."""
    return LatinHypercube(n, study.design_dimensions, study.seed)


def design_block(method: str, d: int, seed: int, first: int, stop: int) -> FloatArray:
    """Rows ``first`` to ``stop`` of the ``(n, d)`` plain, Sobol or Halton design of
    :func:`design` seeded with ``PCG64(seed)``, without drawing the rows before them
    (the plain generator is advanced, a QMC engine fast-forwarded)."""
    if method == "random":
        return _stream(seed, first * d).random((stop - first, d))
    from scipy.stats import qmc  # as in design(): imported only when asked

    rng = np.random.Generator(np.random.PCG64(seed))
    engine = {"sobol": qmc.Sobol, "halton": qmc.Halton}[method](d, scramble=True, rng=rng)
    if first:
        engine.fast_forward(first)
    with warnings.catch_warnings():  # Sobol balance needs n = 2^k; others are allowed
        warnings.simplefilter("ignore", UserWarning)
        return engine.random(stop - first)


def saltelli_block(n: int, d: int, seed: int, first: int, stop: int) -> FloatArray:
    """Rows ``first`` to ``stop`` of :func:`saltelli_design` ``(n, d)`` seeded with
    ``PCG64(seed)``: each row of block ``k`` is built from row ``r mod n`` of the base
    Sobol design."""
    pieces = []
    for block in range(first // n, (stop - 1) // n + 1):
        low, high = max(first, block * n) - block * n, min(stop, (block + 1) * n) - block * n
        base = design_block("sobol", 2 * d, seed, low, high)
        a, b = base[:, :d], base[:, d:]
        if block == 0:
            pieces.append(a)
        elif block == 1:
            pieces.append(b)
        else:
            ab = a.copy()
            ab[:, block - 2] = b[:, block - 2]
            pieces.append(ab)
    return np.vstack(pieces)


def wind_errors(error: WindError, u: FloatArray) -> dict[str, FloatArray]:
    """The tailwind's forecast errors at the two levels from two columns of uniforms:
    ``e₁ = σ₁ z₁``, ``e₂ = σ₂ (ρ z₁ + √(1 − ρ²) z₂)``, ``z = Φ⁻¹(u)`` [kt]."""
    z = special.ndtri(np.clip(u, 1e-12, 1.0 - 1e-12))
    rho = error.correlation
    low, high = WIND_ERROR_COLUMNS
    return {low: error.std_kt[0] * z[:, 0],
            high: error.std_kt[1] * (rho * z[:, 0] + np.sqrt(1.0 - rho ** 2) * z[:, 1])}


def apply_wind_error(columns: dict[str, FloatArray], error: WindError, n: int) -> None:
    """Add the sampled error profile to the wind columns (in place): the error is
    linear through its values at the two levels, so the tailwind at zero altitude
    changes by ``e₁ − g h₁`` and the gradient by ``g = (e₂ − e₁) / (h₂ − h₁)``."""
    low, high = error.altitude_ft
    e_low, e_high = (columns[name] for name in WIND_ERROR_COLUMNS)
    slope = (e_high - e_low) / (high - low)
    columns["wind_tail_kt"] = columns.get("wind_tail_kt", np.zeros(n)) + e_low - slope * low
    columns["wind_gradient_kt_per_ft"] = columns.get(
        "wind_gradient_kt_per_ft", np.zeros(n)) + slope


def _legacy_draw(spec: FieldSpec, rng: np.random.Generator, size: int) -> FloatArray:
    """One vectorised draw per field, as the first study sampler did."""
    if spec.kind == "uniform":
        return rng.uniform(spec.low, spec.high, size)
    if spec.kind == "choice":
        return rng.choice(np.asarray(spec.values), size=size, p=np.asarray(spec.p))
    if spec.kind != "normal":
        return quantile(spec, rng.random(size))
    u_low, u_high = truncation(spec)
    low = -np.inf if spec.low is None else spec.low
    high = np.inf if spec.high is None else spec.high
    draws = spec.mean + spec.std * special.ndtri(rng.uniform(u_low, u_high, size))
    return np.clip(draws, low, high)


def saltelli_design(n: int, d: int, rng: np.random.Generator) -> FloatArray:
    """The ``(n (d + 2), d)`` uniforms of a Saltelli design: blocks ``A, B, AB_1..AB_d``.

    References
    ----------
    A. Saltelli et al., "Variance based sensitivity analysis of model output.
    Design and estimator for the total sensitivity index", *Computer Physics
    Communications* 181 (2010) 259-270.
    """
    base = design("sobol", n, 2 * d, rng)
    a, b = base[:, :d], base[:, d:]
    blocks = [a, b]
    for i in range(d):
        ab = a.copy()
        ab[:, i] = b[:, i]
        blocks.append(ab)
    return np.vstack(blocks)


def apply_wind_uncertainty(columns: dict[str, FloatArray], n: int) -> None:
    """Scale and turn the wind columns by ``wind_scale`` and ``wind_direction_deg``.

    The nominal wind is the study's ``wind_tail_kt`` and ``wind_cross_kt`` (0 when
    not given). With ``wind_direction_deg`` = θ its speed ``hypot(tail, cross)``
    blows at θ from the track (0° a pure tailwind, 90° a crosswind from the
    left): ``tail = V cos θ``, ``cross = V sin θ``. ``wind_scale`` multiplies the
    speed and ``wind_gradient_kt_per_ft``. The columns are rewritten in place:
    ``fly_batch`` receives the effective wind.
    """
    scale = columns.get("wind_scale")
    direction = columns.get("wind_direction_deg")
    if scale is None and direction is None:
        return
    tail = columns.get("wind_tail_kt", np.zeros(n))
    cross = columns.get("wind_cross_kt", np.zeros(n))
    factor = np.ones(n) if scale is None else scale
    if direction is not None:
        speed = np.hypot(tail, cross)
        theta = np.radians(direction)
        tail, cross = speed * np.cos(theta), speed * np.sin(theta)
    columns["wind_tail_kt"] = tail * factor
    columns["wind_cross_kt"] = cross * factor
    if "wind_gradient_kt_per_ft" in columns:
        columns["wind_gradient_kt_per_ft"] = columns["wind_gradient_kt_per_ft"] * factor
