"""Creating, laying out, rendering and saving figures (the object-oriented matplotlib API:
no backend is chosen, no pyplot state).

Layout. A figure of :func:`new_figure` has no layout engine: :func:`place_axes` lays its
grid of axes out once, from one measurement of what every axes holds (tick labels, axis
labels, titles, legends, inset axes) and of the figure's suptitle, so that saving it
draws it once. A figure with a layout engine (``layout="constrained"``) is drawn twice
per save, once to lay it out and once to render, and constrained layout measures every
axes twice on top of that.

Many figures. A :class:`FigureSet` names figures and makes each when first asked for;
:func:`render_pngs` draws a set's PNGs, in forked processes when asked for more than one
worker (:func:`parallel_drawing`), with the same bytes as drawn one after the other.
"""

from __future__ import annotations

import io
import multiprocessing
import sys
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import rcParams
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.ticker import FixedLocator
from matplotlib.transforms import Bbox

from perfbox.files import atomic_write_bytes

PAD = 0.5
"""Space around the axes, and between neighbouring axes, as a fraction of the font size."""

DPI = 110
"""The resolution a figure is made at [1/in]: the reports' (texts are measured for the
layout at the resolution they are drawn at, so the drawing reuses the measurement)."""


def new_figure(width_in: float, height_in: float) -> Figure:
    """A figure of ``width_in`` × ``height_in`` [in] on the Agg canvas, without a layout
    engine (lay it out with :func:`place_axes` once its axes are drawn)."""
    figure = Figure(figsize=(width_in, height_in), dpi=DPI)
    FigureCanvasAgg(figure)
    return figure


def place_axes(figure: Figure, *, pad: float = PAD) -> Figure:
    """Lay the figure's grid of axes out once, leaving room for every label and for the
    suptitle, and return the figure.

    Call it when the figure is complete (its tick labels, titles and legends set): each
    axes' extent with its decorations (tick labels, axis labels, title, legend, inset
    axes, a colorbar beside it) is measured once, and the grid's outer margins and the
    spaces between its rows and columns are set to the largest overhang on each side
    plus ``pad`` [font size]. The figure keeps no layout engine, so a save draws it once.

    The major ticks measured are kept (a fixed locator per axis): resized, an axes would
    otherwise choose its ticks again, and labels of another width could cross the
    margins that were measured for the first ones.
    """
    groups: dict[Any, list[Axes]] = {}
    for ax in figure.axes:
        spec = ax.get_subplotspec()
        if spec is not None and ax.get_visible():
            groups.setdefault(spec.get_topmost_subplotspec(), []).append(ax)
    if not groups:
        return figure
    rows, cols = next(iter(groups)).get_gridspec().get_geometry()
    renderer = figure.canvas.get_renderer()
    width_in, height_in = figure.get_size_inches()
    dpi = figure.dpi
    # overhang [in] of each grid cell's decorations beyond its axes, per side
    left = np.zeros((rows, cols))
    right, top, bottom = left.copy(), left.copy(), left.copy()
    for spec, members in groups.items():
        box = Bbox.union([ax.get_position(original=True) for ax in members])
        tight = Bbox.union([ax.get_tightbbox(renderer, for_layout_only=True)
                            for ax in members])
        for ax in members:  # the ticks measured are the ticks drawn (see above)
            _freeze_ticks(ax)
        r, c = spec.rowspan, spec.colspan
        left[r, c.start] = np.maximum(left[r, c.start], box.x0 * width_in - tight.x0 / dpi)
        right[r, c.stop - 1] = np.maximum(right[r, c.stop - 1],
                                          tight.x1 / dpi - box.x1 * width_in)
        top[r.start, c] = np.maximum(top[r.start, c], tight.y1 / dpi - box.y1 * height_in)
        bottom[r.stop - 1, c] = np.maximum(bottom[r.stop - 1, c],
                                           box.y0 * height_in - tight.y0 / dpi)
    pad_in = pad * FontProperties(size=rcParams["font.size"]).get_size_in_points() / 72.0
    margin_left = left[:, 0].max() + pad_in
    margin_right = right[:, -1].max() + pad_in
    margin_bottom = bottom[-1, :].max() + pad_in
    margin_top = top[0, :].max() + pad_in
    title = figure._suptitle  # the public get_suptitle gives only its text
    if title is not None and title.get_text() and title.get_in_layout():
        margin_top += title.get_window_extent(renderer).height / dpi + pad_in
    gap_x = max((right[:, :-1] + left[:, 1:]).max(initial=0.0) + pad_in, 0.0)
    gap_y = max((bottom[:-1, :] + top[1:, :]).max(initial=0.0) + pad_in, 0.0)
    axes_w = (width_in - margin_left - margin_right - (cols - 1) * gap_x) / cols
    axes_h = (height_in - margin_top - margin_bottom - (rows - 1) * gap_y) / rows
    if axes_w <= 0.0 or axes_h <= 0.0:  # no room beside the labels: matplotlib's default
        return figure
    figure.subplots_adjust(left=margin_left / width_in, right=1.0 - margin_right / width_in,
                           bottom=margin_bottom / height_in, top=1.0 - margin_top / height_in,
                           wspace=gap_x / axes_w, hspace=gap_y / axes_h)
    if title is not None:  # centred on the figure, one pad below its top
        title.set_y(1.0 - pad_in / height_in)
        title.set_verticalalignment("top")
    return figure


def _freeze_ticks(ax: Axes) -> None:
    if getattr(ax, "_colorbar", None) is not None:  # a colorbar places its own ticks
        return
    for axis in (ax.xaxis, ax.yaxis):
        if not isinstance(axis.get_major_locator(), FixedLocator):
            axis.set_major_locator(FixedLocator(axis.get_majorticklocs()))


PNG_COMPRESSION = 3
"""zlib level of the PNG files (0-9; Pillow's default is 6). Measured on the Monte Carlo
study's nine figures at 10,000 scenarios: drawing and encoding 3.04 s at level 6, 2.67 s
at level 3, for files 2 % larger (2.71 against 2.66 MB); the 50-scenario study's six
figures 1.47 against 1.36 s, 7 % larger."""


def figure_to_png(figure: Figure, *, dpi: int = 110) -> bytes:
    """Render a figure to PNG bytes (no software tag, so equal figures give equal bytes)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi, metadata={"Software": None},
                   pil_kwargs={"compress_level": PNG_COMPRESSION})
    return buffer.getvalue()


def save_figure(figure: Figure, path: str | Path, *, dpi: int = 110) -> Path:
    """Write a figure as PNG atomically (temporary file, then rename)."""
    return atomic_write_bytes(Path(path), figure_to_png(figure, dpi=dpi))


Builder = Callable[[], Figure]
"""A function that makes one figure."""


class FigureSet(Mapping[str, Figure]):
    """Named figures made when first asked for: ``figures[name]`` calls the figure's
    builder once and keeps the figure; the names (and their order) are known before any
    figure is made, so a report can be laid out, or its PNGs read back from an earlier
    run, without drawing.

    Each figure has a ``weight`` (its panel count, say), used only to hand the largest
    figures out first when they are drawn in parallel (:func:`render_pngs`).
    """

    def __init__(self) -> None:
        self._builders: dict[str, Builder] = {}
        self._weights: dict[str, float] = {}
        self._made: dict[str, Figure] = {}

    def add(self, name: str, build: Builder, *, weight: float = 1.0) -> None:
        """Register the figure ``name``, made by ``build()`` when first asked for."""
        self._builders[name] = build
        self._weights[name] = float(weight)
        self._made.pop(name, None)

    def update(self, other: Mapping[str, Figure]) -> None:  # type: ignore[override]
        """Add every figure of ``other`` (a FigureSet's stay unmade)."""
        if isinstance(other, FigureSet):
            for name in other:
                self.add(name, other._builders[name], weight=other._weights[name])
                if name in other._made:
                    self._made[name] = other._made[name]
        else:
            for name, figure in other.items():
                self.add(name, lambda f=figure: f)

    def weight(self, name: str) -> float:
        return self._weights[name]

    def __getitem__(self, name: str) -> Figure:
        if name not in self._made:
            self._made[name] = self._builders[name]()
        return self._made[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._builders)

    def __len__(self) -> int:
        return len(self._builders)

    def __repr__(self) -> str:
        return f"FigureSet({list(self._builders)}, made {list(self._made)})"


_FORKED: dict[str, Any] = {}
"""What a forked drawing process draws from (inherited, never pickled)."""


def parallel_drawing(workers: int) -> bool:
    """True when :func:`render_pngs` would draw in ``workers`` forked processes: more
    than one worker, on Linux (where ``fork`` is safe for matplotlib's Agg canvas), from
    a process running no other thread (forking a threaded process can deadlock the
    child)."""
    return (workers > 1 and sys.platform.startswith("linux")
            and "fork" in multiprocessing.get_all_start_methods()
            and threading.active_count() == 1)


def _draw_forked(name: str) -> tuple[str, bytes]:
    return name, figure_to_png(_FORKED["figures"][name], dpi=_FORKED["dpi"])


def render_pngs(figures: Mapping[str, Figure], names: Sequence[str] | None = None, *,
                dpi: int = 110, workers: int = 1) -> dict[str, bytes]:
    """The PNG bytes of the figures ``names`` (default all), in that order.

    With ``workers = 1``, or where :func:`parallel_drawing` is False, the figures are
    made and drawn here, one after the other. Otherwise up to ``workers`` processes
    forked from this one (so they share its data without copying or pickling it) make
    and draw one figure at a time each, the heaviest first (``FigureSet.weight``); the
    bytes are the same as drawn here (the same figure code on the same data).

    Parameters
    ----------
    figures : mapping of str to Figure
        A :class:`FigureSet` (its figures made where they are drawn) or any mapping.
    names : sequence of str, optional
        The figures to draw (default: every one).
    dpi : int
        Resolution [1/in].
    workers : int
        Processes to draw in [-] (1: here).

    Returns
    -------
    dict of str to bytes
    """
    names = list(figures) if names is None else list(names)
    if len(names) < 2 or not parallel_drawing(workers):
        return {name: figure_to_png(figures[name], dpi=dpi) for name in names}
    weight = figures.weight if isinstance(figures, FigureSet) else (lambda name: 1.0)
    order = sorted(names, key=lambda name: -weight(name))
    _FORKED.update(figures=figures, dpi=dpi)
    try:
        with multiprocessing.get_context("fork").Pool(min(workers, len(names))) as pool:
            drawn = dict(pool.imap_unordered(_draw_forked, order, chunksize=1))
    finally:
        _FORKED.clear()
    return {name: drawn[name] for name in names}
