"""Deterministic writers of tidy CSV tables and TOML manifests.

Regenerating a table set must reproduce the files byte for byte, so every
number is written with a fixed format: grid (axis) values with ``%.10g``,
outputs with ``%.7g`` (seven significant digits, well above the accuracy of
the estimates), negative zero written as ``0``. Lines end with ``\\n``.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from perfbox.tables import toml_value

FloatArray = npt.NDArray[np.float64]

AXIS_FORMAT = "%.10g"
VALUE_FORMAT = "%.7g"


def grid(start: float, stop: float, step: float) -> FloatArray:
    """Nodes ``start, start + step, ..., stop`` computed without accumulated rounding.

    Parameters
    ----------
    start, stop, step : float
        First node, last node (must be reached within 1e-9 steps) and spacing.

    Returns
    -------
    ndarray
        The nodes, each rounded to 10 significant digits.
    """
    n = round((stop - start) / step)
    if abs(start + n * step - stop) > 1e-9 * abs(step) or n < 1:
        raise ValueError(f"grid {start}..{stop} is not a whole number of steps of {step}")
    nodes = start + step * np.arange(n + 1)
    return np.array([float(AXIS_FORMAT % x) for x in nodes])


def _format(values: FloatArray, fmt: str) -> list[str]:
    # adding 0.0 turns -0.0 into +0.0, so that "-0" never appears
    return [fmt % (float(v) + 0.0) for v in np.asarray(values, dtype=float).ravel()]


def write_table(
    path: Path,
    provenance: Sequence[str],
    axes: Mapping[str, FloatArray],
    outputs: Mapping[str, FloatArray],
) -> None:
    """Write a tidy CSV table on the full grid of ``axes``.

    Parameters
    ----------
    path : Path
        File to write.
    provenance : sequence of str
        Header lines (written after ``# ``).
    axes : mapping of str to ndarray
        Column name (with unit suffix) -> grid nodes, in column order. The rows
        run over the Cartesian product with the first axis slowest.
    outputs : mapping of str to ndarray
        Column name -> values of shape ``tuple(len(g) for g in axes.values())``.
    """
    grids = list(axes.values())
    shape = tuple(len(g) for g in grids)
    columns: list[list[str]] = []
    for g, n in zip(grids, shape, strict=True):
        text = _format(g, AXIS_FORMAT)
        columns.append(text)
        assert len(text) == n
    lines = [f"# {line}".rstrip() for line in provenance]
    lines.append(",".join([*axes, *outputs]))
    out_text = []
    for name, values in outputs.items():
        array = np.asarray(values, dtype=float)
        if array.shape != shape:
            raise ValueError(f"output {name!r} has shape {array.shape}, expected {shape}")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"output {name!r} has non-finite values")
        out_text.append(_format(array, VALUE_FORMAT))
    for flat, index in enumerate(itertools.product(*(range(n) for n in shape))):
        row = [columns[k][i] for k, i in enumerate(index)]
        row.extend(col[flat] for col in out_text)
        lines.append(",".join(row))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_manifest(
    path: Path,
    comments: Sequence[str],
    sections: Mapping[str, Mapping[str, Any]],
    tables: Mapping[str, Mapping[str, Any]],
) -> None:
    """Write a TOML manifest: comment lines, plain sections, then ``[tables.<name>]``.

    Parameters
    ----------
    path : Path
        File to write.
    comments : sequence of str
        Leading ``#`` lines.
    sections : mapping
        Section name -> key/value pairs (numbers, strings, booleans, lists).
    tables : mapping
        Table name -> ``{"file", "axes", "output", "description"}``.
    """
    lines = [f"# {line}".rstrip() for line in comments]
    for name, entries in sections.items():
        lines.append("")
        lines.append(f"[{name}]")
        lines.extend(f"{key} = {toml_value(value)}" for key, value in entries.items())
    for name, entry in tables.items():
        lines.append("")
        lines.append(f"[tables.{name}]")
        lines.extend(f"{key} = {toml_value(value)}" for key, value in entry.items())
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
