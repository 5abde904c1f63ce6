"""Where the time of perfbox's main jobs goes, phase by phase.

Run with ``python benchmarks/profile_flight.py`` (``--quick`` for 5 repeats of each
single flight instead of 7, 2 of each batch and of each whole-process study run
instead of 3; ``--cases 1,2,5`` to run only those cases; ``--batch N`` for batches
of N climbs instead of 2,000; ``--threshold PCT`` to show on their own lines the phases
below 1 % of a case's total, which are otherwise summed into one line per level;
``--depth N`` to show the study's tree deeper than 5 levels). BLAS/OpenMP threads and
the kernels' threads (``PERFBOX_THREADS``) are pinned to one before numpy loads.
Cases:

1. one standard climb, ``fly()`` (5,000 ft -> FL350, 290 KCAS / M 0.77, 30 t,
   the CRJ700);
2. the same with ``strategy="min_time"``;
3. a whole flight gate to gate along the built-in route ``cyul_kdca_arrival``
   (climb, cruise, the top-of-descent iteration, descent), ``fly()``;
4. ``fly_batch`` of 2,000 climbs drawn like ``bench_fly.py`` draws them (260-320
   KCAS, FL300-350, M 0.72-0.78, 28-33 t), ``fixed`` and ``min_time``;
5. the whole process ``perfbox study run studies/winglet_climb_50.toml --out DIR
   --force --quiet``: its wall time as a subprocess, and its phases measured in a
   child process (this script with ``--phase-child DIR``, run in turn with the
   command) that does the same work step by step: the interpreter's start-up, the
   imports in turn (numpy, pandas, scipy, matplotlib, perfbox's modules: each without
   what the ones before loaded), loading the aircraft, importing numba, a first
   ``fly()`` (numba's cache loading and first dispatch) against a second one, then the
   command itself (``perfbox.cli.main``: reading the study, flying it, its statistics,
   making and drawing its figures, writing the report) and the interpreter's exit.
   The steps marked "(extra)" are not part of the command: the second ``fly()``, the
   profiler's set-up, and the figures made and drawn again one after the other in a
   process forked from the child after the run (the command draws them in processes
   forked from it, where nothing is timed). Then numba's part of each step (the
   first calls of each signature, their loading from the cache) and where the
   command's time goes, in a few parts.

Cases 1-4: each figure is wall time, the best of several repeats after a warm-up, the
uninstrumented and the instrumented calls in turn. The phases are found by wrapping
perfbox's functions with ``perf_counter`` accumulators for the duration of the
measurement (module attributes where the caller looks them up, as a name imported into
another module is looked up there; class attributes for methods; the numba dispatchers
as each kernel module's ``_compiled()`` hands them to their Python callers), restored
after. A case's phases are those of its fastest instrumented repeat, shown as a tree:
each phase's calls, time, share of the total and the time of the compiled kernels
inside it; a phase's own time (outside the phases below it) has a line of its own, and
the phases under the threshold one line per level, so that every level adds up to the
phase above it. The root's own time is what no phase accounts for. The uninstrumented
best is shown beside the instrumented one (the difference is the wrappers' overhead and
the machine's noise). Then the sweeps per segment label (count, Picard passes, scenario
rows, nodes, time, time per sweep, in and outside the compiled kernels), the compiled
kernels against the Python around them, and a closing summary of the four cases.
"""

from __future__ import annotations

import time

_STARTED = time.time()  # (--phase-child: the end of the interpreter's start-up)

import os  # noqa: E402

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "PERFBOX_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import importlib  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import types  # noqa: E402
from collections.abc import Callable, Iterator  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from dataclasses import asdict, dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

STUDY = "studies/winglet_climb_50.toml"  # (relative to the repository root)
MASS_KG = 30000.0
REPEATS = 7
QUICK_REPEATS = 5
BATCH_SCENARIOS = 2_000
THRESHOLD_PCT = 1.0
STUDY_DEPTH = 5
TARGETS = {"climb": "<= 5 ms", "ratio": "min_time <= 2x fixed",
           "fixed": ">= 50,000 /s", "min_time": ">= 20,000 /s", "study": "<= 1.5 s"}
"""The trajectory-engine targets (as ``bench_fly.py`` states them)."""
RATES = {"fixed": 50_000, "min_time": 20_000}
"""The batch targets [climbs/s]."""
NUMBA_JIT = "numba: njit the kernel module (jit_functions)"
NUMBA_FIRST = "numba: a signature's first call (Dispatcher.compile)"
NUMBA_LOAD = "numba: load the machine code from the cache"
EXTRA = "(extra)"
"""The mark of a step of case 5's child that is not part of the command."""
_MISSING = object()


# --------------------------------------------------------------------------- recording

@dataclass
class Timing:
    """Calls of a phase and their time [s]."""

    calls: int = 0
    seconds: float = 0.0


@dataclass
class SweepStats:
    """The sweeps of one segment label: their count, Picard passes (total and most in
    one sweep), scenario rows and valid nodes swept, time [s] and the time of the
    compiled kernels inside them [s]."""

    sweeps: int = 0
    passes: int = 0
    most_passes: int = 0
    rows: int = 0
    nodes: int = 0
    seconds: float = 0.0
    kernel_seconds: float = 0.0


class Profile:
    """What one measured run recorded: the time of every phase by its path (the names of
    the phases it ran inside, outermost first, then its own), which phases are compiled
    kernels, the sweeps by segment label, and the run's total [s]."""

    def __init__(self) -> None:
        self.path: tuple[str, ...] = ()
        self.phases: dict[tuple[str, ...], Timing] = {}
        self.kernels: set[tuple[str, ...]] = set()
        self.sweeps: dict[str, SweepStats] = {}
        self.labels: list[str] = []  # the segments being swept, innermost last
        self.after_run = False  # whether fly's _run has returned (inputs / results)
        self.total_s = 0.0

    def add(self, path: tuple[str, ...], seconds: float, kernel: bool) -> None:
        found = self.phases.get(path)
        if found is None:
            found = self.phases[path] = Timing()
        found.calls += 1
        found.seconds += seconds
        if kernel:
            self.kernels.add(path)
            if self.labels:
                self.sweeps[self.labels[-1]].kernel_seconds += seconds

    def to_json(self) -> dict[str, Any]:
        return {"phases": [[list(p), t.calls, t.seconds] for p, t in self.phases.items()],
                "kernels": [list(p) for p in self.kernels],
                "sweeps": {k: asdict(v) for k, v in self.sweeps.items()},
                "total_s": self.total_s}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Profile:
        out = cls()
        out.phases = {tuple(p): Timing(calls, seconds) for p, calls, seconds in data["phases"]}
        out.kernels = {tuple(p) for p in data["kernels"]}
        out.sweeps = {k: SweepStats(**v) for k, v in data["sweeps"].items()}
        out.total_s = data["total_s"]
        return out


Name = str | Callable[[Profile], str]


class Instrument:
    """The wrappers, recording into :attr:`profile` (a new :class:`Profile` per measured
    run), and the replacements (owner, attribute, wrapper) of perfbox's functions."""

    def __init__(self) -> None:
        self.profile = Profile()

    def wrap(self, name: Name, func: Callable[..., Any], kernel: bool = False,
             after: Callable[[Profile], None] | None = None) -> Callable[..., Any]:
        """``func`` timed as the phase ``name`` (a phase called inside itself counts
        once); ``after(profile)`` is called when it returns."""

        def timed(*args: Any, **kwargs: Any) -> Any:
            profile = self.profile
            outer = profile.path
            label = name if isinstance(name, str) else name(profile)
            if label in outer:
                return func(*args, **kwargs)
            path = (*outer, label)
            profile.path = path
            start = time.perf_counter()
            try:
                return func(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - start
                profile.path = outer
                profile.add(path, elapsed, kernel)
                if after is not None:
                    after(profile)

        return timed

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        """A ``with`` block timed as the phase ``name``."""
        profile = self.profile
        outer = profile.path
        profile.path = (*outer, name)
        start = time.perf_counter()
        try:
            yield
        finally:
            profile.path = outer
            profile.add((*outer, name), time.perf_counter() - start, False)

    def wrap_sweep(self, func: Callable[..., Any]) -> Callable[..., Any]:
        """:func:`perfbox.flight.sweep.sweep` timed, its sweeps counted by segment label."""

        def timed_sweep(segment: Any, *args: Any, **kwargs: Any) -> Any:
            profile = self.profile
            label = str(getattr(segment, "label", type(segment).__name__))
            stats = profile.sweeps.get(label)
            if stats is None:
                stats = profile.sweeps[label] = SweepStats()
            outer = profile.path
            path = (*outer, "sweep (all segments, see the sweep table)")
            profile.path = path
            profile.labels.append(label)
            start = time.perf_counter()
            try:
                swept = func(segment, *args, **kwargs)
            finally:
                elapsed = time.perf_counter() - start
                profile.labels.pop()
                profile.path = outer
                profile.add(path, elapsed, False)
            stats.sweeps += 1
            stats.seconds += elapsed
            stats.passes += int(swept.passes)
            stats.most_passes = max(stats.most_passes, int(swept.passes))
            stats.rows += int(swept.idx.size)
            stats.nodes += int(swept.rows.size)
            return swept

        return timed_sweep

    def kernel_getter(self, real: Callable[..., Any]) -> Callable[..., Any]:
        """A kernel module's ``_compiled`` that hands its Python callers the dispatcher
        timed as a kernel phase (and another kernel's ``_compiled``, which binds the
        dispatcher into its own compiled code, the dispatcher itself)."""
        timed: dict[int, Callable[..., Any]] = {}

        def getter(*args: Any) -> Any:
            found = real(*args)
            if sys._getframe(1).f_code.co_name == "_compiled":
                return found
            wrapper = timed.get(id(found))
            if wrapper is None:
                name = getattr(getattr(found, "py_func", found), "__name__", "dispatcher")
                wrapper = timed[id(found)] = self.wrap(f"kernel {name}", found, kernel=True)
            return wrapper

        return getter

    def pandas_proxy(self, real: Any) -> Any:
        """The pandas module as a perfbox module sees it, with ``DataFrame``, ``Series``
        and ``concat`` timed (the two classes still answer ``isinstance``)."""
        proxy = types.ModuleType(real.__name__)
        proxy.__dict__["__getattr__"] = lambda attribute: getattr(real, attribute)
        for kind in ("DataFrame", "Series"):
            cls = getattr(real, kind)
            setattr(proxy, kind, _timed_class(cls, self.wrap(_pandas_name(kind), cls)))
        proxy.concat = self.wrap(_pandas_name("concat"), real.concat)
        return proxy

    def replacements(self, phases: list[tuple[Any, str, str]]) -> list[tuple[Any, str, Any]]:
        """The wrapped ``(owner, attribute, name)``, those that exist."""
        out = []
        for owner, attribute, name in phases:
            func = getattr(owner, attribute, None)
            if func is None:
                print(f"(not wrapped: {getattr(owner, '__name__', owner)}.{attribute} is gone)")
                continue
            after = _after_run if attribute == "_run" else None
            out.append((owner, attribute, self.wrap(name, func, after=after)))
        return out

    def flight_replacements(self) -> list[tuple[Any, str, Any]]:
        """Every replacement of a flight's phases (see :func:`flight_phases`), its sweeps,
        its kernels' dispatchers and its pandas calls."""
        import pandas as pd

        from perfbox import coerce
        from perfbox.aircraft import engine_kernel
        from perfbox.aircraft.winglet import kernel as winglet_kernel
        from perfbox.flight import (
            approach,
            compiled_accel,
            compiled_climb,
            delayed,
            planned,
            profile,
            sequence,
            tod,
            vnavpath,
        )
        from perfbox.tables import grid_kernel
        from perfbox.trim import kernel, twist_kernel

        out = self.replacements(flight_phases())
        out += [(m, "sweep", self.wrap_sweep(m.sweep))
                for m in (sequence, tod, approach, vnavpath, delayed, planned)]
        out += [(m, "_compiled", self.kernel_getter(m._compiled))
                for m in (kernel, twist_kernel, engine_kernel, winglet_kernel, grid_kernel,
                          compiled_climb, compiled_accel)]
        out += [(m, "pd", self.pandas_proxy(pd)) for m in (profile, sequence)]
        out.append((coerce, "real_scalar", self.wrap("input checks: coerce.real_scalar",
                                                     coerce.real_scalar)))
        return out

    def numba_replacements(self) -> list[tuple[Any, str, Any]]:
        """numba's first call of a signature and its cache loading, timed."""
        if importlib.util.find_spec("numba") is None:
            return []
        from numba.core import caching, dispatcher

        from perfbox import compiled
        return self.replacements([(compiled, "jit_functions", NUMBA_JIT),
                                  (dispatcher.Dispatcher, "compile", NUMBA_FIRST),
                                  (caching.Cache, "load_overload", NUMBA_LOAD)])


def _after_run(profile: Profile) -> None:
    profile.after_run = True


def _pandas_name(kind: str) -> Callable[[Profile], str]:
    """The phase name of a pandas call: at the top of a flight, whether it builds the
    inputs (before ``_run``) or the results (after it)."""

    def name(profile: Profile) -> str:
        if profile.path:
            return f"pandas.{kind}()"
        return f"{'results' if profile.after_run else 'inputs'}: pandas.{kind}()"

    return name


def _timed_class(real: type, call: Callable[..., Any]) -> type:
    """A stand-in for the class ``real``: calling it calls ``call``; ``isinstance``,
    ``issubclass`` and its attributes are the real class's."""

    class Timed(type):
        def __instancecheck__(cls, obj: Any) -> bool:
            return isinstance(obj, real)

        def __subclasscheck__(cls, sub: type) -> bool:
            return issubclass(sub, real)

        def __call__(cls, *args: Any, **kwargs: Any) -> Any:
            return call(*args, **kwargs)

        def __getattr__(cls, attribute: str) -> Any:
            return getattr(real, attribute)

    return Timed(real.__name__, (), {})


@contextmanager
def patched(replacements: list[tuple[Any, str, Any]]) -> Iterator[None]:
    """Set each ``owner.attribute`` to its replacement inside the block; restore after."""
    saved: list[tuple[Any, str, Any]] = []
    try:
        for owner, attribute, value in replacements:
            saved.append((owner, attribute, vars(owner).get(attribute, _MISSING)))
            setattr(owner, attribute, value)
        yield
    finally:
        for owner, attribute, old in reversed(saved):
            if old is _MISSING:
                delattr(owner, attribute)
            else:
                setattr(owner, attribute, old)


def flight_phases() -> list[tuple[Any, str, str]]:
    """The phases of a flight: (owner, attribute, name), the attribute looked up where
    its caller looks it up."""
    from perfbox.flight import (
        compiled_accel,
        compiled_climb,
        emissions,
        model,
        profile,
        sequence,
        standard,
        sweep,
        tod,
    )
    from perfbox.trim import assembly, kernel, twist, twist_kernel

    trim_model, history = model.TrimModel, sequence.History
    return [
        (profile, "flight_model", "flight_model: the aircraft's node model"),
        (profile, "step_options", "input checks: step_options"),
        (profile, "prepare_scenarios", "input checks: prepare_scenarios"),
        (profile, "input_errors", "input checks: input_errors"),
        (profile, "_destination", "input checks: _destination"),
        (profile, "_run", "_run: fly the scenarios"),
        (profile, "fly_profile", "fly_profile: every segment"),
        (profile, "profile_summary", "results: summary columns"),
        (profile, "_waypoints", "results: waypoint table"),
        (history, "long_frame", "results: long history frame"),
        (profile, "configuration_columns", "results: configuration columns"),
        (standard, "_climb_phase", "climb phase (climb_cas1 ... accel_level)"),
        (standard, "cruise_cut", "TOD: where the first cruise sweep stops"),
        (standard, "fly_descent", "TOD iteration: fly_descent"),
        (tod, "backward", "TOD: backward descent"),
        (tod, "backward_constrained", "TOD: backward descent on the VNAV constraints"),
        (tod, "approach_backward", "TOD: the approach, backward"),
        (tod, "warm_start", "TOD: a segment's warm start (descent.warm_start)"),
        (tod, "_record", "TOD: record the converged descent"),
        (tod, "forward", "TOD: a descent segment turned forward"),
        (sequence.Sequence, "fly", "Sequence.fly: one segment"),
        (sequence.Sequence, "_guard", "envelope guard"),
        (history, "record", "history: record the nodes"),
        (history, "frames", "results: history frames"),
        (sequence.Passages, "record", "waypoint passages"),
        (emissions.EmissionsHistory, "record", "emissions: keep the nodes"),
        (emissions.EmissionsHistory, "_evaluate", "emissions: indices (BFFM2)"),
        (emissions.EmissionsHistory, "summary", "results: emissions summary"),
        (emissions.EmissionsHistory, "extra_rows", "emissions: history columns"),
        (sweep, "_picard", "Picard iteration"),
        (sweep, "_compiled_passes", "compiled passes (Python side)"),
        (sweep, "_pass", "numpy pass"),
        (sweep, "_rates_bad", "rates and end tests"),
        (sweep, "_integrate", "quadrature (numpy)"),
        (sweep, "node_conditions", "node conditions"),
        (sweep, "_locate_ceiling", "ceiling location"),
        (sweep, "_overlay", "overlay of the partial passes"),
        (compiled_climb, "run", "compiled_climb.run"),
        (compiled_accel, "run", "compiled_accel.run"),
        (trim_model, "trim_nodes", "TrimModel.trim_nodes"),
        (trim_model, "compiled_trims", "TrimModel.compiled_trims: the kernel's inputs"),
        (trim_model, "compiled_accel", "TrimModel.compiled_accel: the kernel's inputs"),
        (trim_model, "compiled_trimmed", "TrimModel.compiled_trimmed: the kernel's outputs"),
        (trim_model, "accel_trimmed", "TrimModel.accel_trimmed: the kernel's outputs"),
        (trim_model, "_twist_terms", "winglet twist terms"),
        (model, "assemble", "assemble: trim inputs"),
        (model, "solve_trim", "solve_trim"),
        (model, "solution", "trim solution (assembly.solution)"),
        (assembly, "_rated_thrust", "engine: rated thrust and fuel flow"),
        (assembly, "_level_engine", "engine: level-flight state"),
        (kernel, "newton", "kernel.newton (Python side)"),
        (kernel, "prepare", "kernel.prepare: packed inputs"),
        (twist, "optimise_twist", "twist strategy: optimise_twist"),
        (twist_kernel, "search", "twist_kernel.search (Python side)"),
    ]


def study_phases() -> list[tuple[Any, str, str]]:
    """The phases of a study run (:mod:`perfbox.studies.run`, :mod:`.result`)."""
    from perfbox import files
    from perfbox.plots import figures
    from perfbox.studies import columns, report, result, run, sampling

    study_result, collector = result.StudyResult, columns.Collector
    return [
        (run, "_resolve", "read and check the study (TOML, envelope)"),
        (run, "_load_aircraft", "load the aircraft"),
        (run, "_prepare", "prepare the output directory (--force)"),
        (run, "_collect", "fly the study"),
        (run, "run_chunks", "run_chunks (in this process)"),
        (run, "expand_runs", "expand the runs (scenario x strategy)"),
        (sampling.ScenarioSampler, "prepare", "draw the scenarios (prepare)"),
        (sampling.ScenarioSampler, "block", "draw the scenarios (block)"),
        (run, "real_fly_batch", "fly_batch (every run of the chunk, with histories)"),
        (run, "write_chunk", "write the chunk"),
        (collector, "add", "compare the chunk (the differences)"),
        (collector, "finish", "collect the columns"),
        (run, "_example_histories", "example histories"),
        (run, "_tables_and_figures", "statistics and the figure set"),
        (run, "summarize_columns", "summary statistics"),
        (run, "_figures", "register the figures"),
        (study_result, "write", "write the report"),
        (result, "write_results_csv", "results.csv"),
        (report, "write_csv", "write a CSV table"),
        (study_result, "_figure_inputs", "digest of the figures' inputs"),
        (result, "render_pngs", "render_pngs: make and draw the figures"),
        (figures.FigureSet, "__getitem__", "make a figure (its builder)"),
        (figures, "figure_to_png", "draw a figure (savefig to PNG)"),
        (study_result, "to_markdown", "report.md"),
        (study_result, "_html", "report.html"),
        (files, "atomic_write_text", "write a file (atomic)"),
        (files, "atomic_write_bytes", "write a file (atomic)"),
    ]


# --------------------------------------------------------------------------- printing

def kernel_seconds(profile: Profile) -> dict[tuple[str, ...], float]:
    """The compiled kernels' time inside every phase [s], by the phase's path."""
    out: dict[tuple[str, ...], float] = {}
    for path in profile.kernels:
        seconds = profile.phases[path].seconds
        for k in range(len(path) + 1):
            out[path[:k]] = out.get(path[:k], 0.0) + seconds
    return out


def print_tree(title: str, profile: Profile, unit: str, threshold: float,
               depth: int = 99, in_order: bool = False) -> None:
    """Print the phases of ``profile`` as a tree, each level adding up to the phase above.

    Parameters
    ----------
    title : str
        The root's name (its time is the profile's total).
    profile : Profile
    unit : {"ms", "s"}
        The unit of the times shown.
    threshold : float
        The share of the total [-] under which the phases of a level are summed into
        one line (a single one keeps its name, without the phases in it).
    depth : int
        The levels shown below the root.
    in_order : bool
        The top level in the order run, every phase of it on a line of its own (else
        by time, as the levels below).
    """
    total = profile.total_s
    scale, digits = (1e3, 2) if unit == "ms" else (1.0, 3)
    children: dict[tuple[str, ...], list[tuple[str, ...]]] = {}
    for path in profile.phases:
        children.setdefault(path[:-1], []).append(path)
    in_kernels = kernel_seconds(profile)
    rows: list[tuple[str, str, float, float | None]] = []

    def line(indent: int, name: str, calls: str, seconds: float, kernels: float | None) -> None:
        rows.append(("  " * indent + name, calls, seconds, kernels))

    def visit(path: tuple[str, ...], level: int) -> None:
        kids = children.get(path, [])
        if path or not in_order:
            kids = sorted(kids, key=lambda p: -profile.phases[p].seconds)
        inclusive = total if not path else profile.phases[path].seconds
        shown = [k for k in kids if profile.phases[k].seconds >= threshold * total]
        small = [k for k in kids if profile.phases[k].seconds < threshold * total]
        if len(small) == 1 or (in_order and not path):  # (their names, not the phases in them)
            shown, small = kids, []
        for kid in shown:
            timing = profile.phases[kid]
            line(level, kid[-1], f"{timing.calls:,}", timing.seconds, in_kernels.get(kid))
            if (kid in children and level < depth
                    and profile.phases[kid].seconds >= threshold * total):
                visit(kid, level + 1)
        if small:
            line(level, f"{len(small)} smaller phase{'s' * (len(small) > 1)} (each under "
                 f"{threshold:.1%})",
                 f"{sum(profile.phases[k].calls for k in small):,}",
                 sum(profile.phases[k].seconds for k in small),
                 sum(in_kernels.get(k, 0.0) for k in small) or None)
        if kids:
            own = inclusive - sum(profile.phases[k].seconds for k in kids)
            name = ("unaccounted: outside every phase" if not path
                    else f"(own code of {path[-1]})")
            line(level, name, "", own, None)

    visit((), 1)
    width = max(len(title), *(len(r[0]) for r in rows), 20) + 2
    print(f"  {'phase':{width}s}{'calls':>8s}{unit:>11s}{'share':>8s}   {'kernels ' + unit:>12s}")
    print(f"  {title:{width}s}{'':>8s}{total * scale:11.{digits}f}{'100.0%':>8s}"
          f"   {in_kernels.get((), 0.0) * scale:12.{digits}f}")
    for name, calls, seconds, kernels in rows:
        share = seconds / total if total else 0.0
        k = "" if not kernels else f"{kernels * scale:12.{digits}f}"
        print(f"  {name:{width}s}{calls:>8s}{seconds * scale:11.{digits}f}{share:8.1%}   {k}")


def print_sweeps(profile: Profile, unit: str) -> None:
    """The sweeps by segment label, and their per-sweep cost."""
    stats = profile.sweeps
    if not stats:
        return
    scale, digits = (1e3, 2) if unit == "ms" else (1.0, 3)
    head = ("segment", "sweeps", "passes", "most", "rows", "nodes", unit, f"kernels {unit}",
            "ms/sweep", "outside kernels ms/sweep")
    table = []
    for label, s in [*stats.items(), ("all", _sum_sweeps(stats.values()))]:
        table.append((label, f"{s.sweeps:,}", f"{s.passes:,}", f"{s.most_passes}",
                      f"{s.rows:,}", f"{s.nodes:,}", f"{s.seconds * scale:.{digits}f}",
                      f"{s.kernel_seconds * scale:.{digits}f}",
                      f"{s.seconds / s.sweeps * 1e3:.3f}",
                      f"{(s.seconds - s.kernel_seconds) / s.sweeps * 1e3:.3f}"))
    widths = [max(len(r[k]) for r in (head, *table)) for k in range(len(head))]
    print()
    for r in (head, *table):
        print("  " + r[0].ljust(widths[0]) + "".join(
            f"  {c:>{w}s}" for c, w in zip(r[1:], widths[1:], strict=True)))
    s = _sum_sweeps(stats.values())
    total = profile.total_s
    print(f"  {s.sweeps:,} sweeps ({s.passes:,} Picard passes) take {s.seconds * 1e3:.2f} ms "
          f"of the {total * 1e3:.2f} ms ({s.seconds / total:.0%}): {s.seconds / s.sweeps * 1e3:.3f}"
          f" ms per sweep, {(s.seconds - s.kernel_seconds) / s.sweeps * 1e3:.3f} ms of it "
          f"outside the compiled kernels; the whole call is {total / s.sweeps * 1e3:.3f} ms "
          "per sweep")


def _sum_sweeps(stats: Any) -> SweepStats:
    out = SweepStats()
    for s in stats:
        out.sweeps += s.sweeps
        out.passes += s.passes
        out.most_passes = max(out.most_passes, s.most_passes)
        out.rows += s.rows
        out.nodes += s.nodes
        out.seconds += s.seconds
        out.kernel_seconds += s.kernel_seconds
    return out


def print_kernels(profile: Profile, unit: str) -> None:
    """The compiled kernels' own time, each and together, against the rest."""
    scale, digits = (1e3, 2) if unit == "ms" else (1.0, 3)
    total = profile.total_s
    by_name: dict[str, Timing] = {}
    for path in profile.kernels:
        t = profile.phases[path]
        found = by_name.setdefault(path[-1].removeprefix("kernel "), Timing())
        found.calls += t.calls
        found.seconds += t.seconds
    print()
    if not by_name:
        print("  no compiled kernel ran (the numpy kernels are in use)")
        return
    kernels = sum(t.seconds for t in by_name.values())
    rows = [(name, f"{t.calls:,}", t.seconds) for name, t in
            sorted(by_name.items(), key=lambda item: -item[1].seconds)]
    rows += [("all compiled kernels", f"{sum(t.calls for t in by_name.values()):,}", kernels),
             ("Python around them (the total less the kernels)", "", total - kernels)]
    width = max(len(r[0]) for r in rows) + 2
    print(f"  {'compiled kernel (numba dispatcher)':{width}s}{'calls':>8s}{unit:>11s}"
          f"{'share':>8s}")
    for name, calls, seconds in rows:
        print(f"  {name:{width}s}{calls:>8s}{seconds * scale:11.{digits}f}"
              f"{seconds / total:8.1%}")


# --------------------------------------------------------------------------- cases 1-4

def measure(instrument: Instrument, replacements: list[tuple[Any, str, Any]],
            func: Callable[[], Any], repeats: int) -> tuple[float, Profile, Any]:
    """The shortest wall time of ``repeats`` calls and the profile of the fastest of
    ``repeats`` instrumented ones, the two run in turn after one call to warm up (so that
    the machine's load falls on both alike).

    Parameters
    ----------
    instrument : Instrument
        What the wrappers record into.
    replacements : list of (owner, attribute, wrapper)
        Applied for each instrumented call, restored after.
    func : callable
        The call measured.
    repeats : int

    Returns
    -------
    seconds : float
        The uninstrumented best [s].
    profile : Profile
        The fastest instrumented call's, its ``total_s`` the call's wall time [s].
    result : object
        What the warm-up call returned.
    """
    result = func()
    times: list[float] = []
    profiles: list[Profile] = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
        with patched(replacements):
            instrument.profile = Profile()
            start = time.perf_counter()
            func()
            instrument.profile.total_s = time.perf_counter() - start
        profiles.append(instrument.profile)
    return min(times), min(profiles, key=lambda p: p.total_s), result


def outermost(profile: Profile, match: Callable[[str], bool]) -> float:
    """The time of the phases whose name ``match``es, where no phase around them does [s]."""
    return sum(t.seconds for path, t in profile.phases.items()
               if match(path[-1]) and not any(match(name) for name in path[:-1]))


@dataclass
class Summary:
    """One line of the closing summary: a case, its uninstrumented best [s], its target,
    and from its profile the sweeps, their time per sweep [s], and the shares of the
    instrumented total in the sweeps, the compiled kernels, the input checks and the
    results' building."""

    case: str
    seconds: float
    unit: str
    target: str
    sweeps: int
    per_sweep_s: float
    in_sweeps: float
    in_kernels: float
    inputs: float
    results: float


def summarize(case: str, seconds: float, unit: str, target: str, profile: Profile
              ) -> Summary:
    total = profile.total_s
    stats = _sum_sweeps(profile.sweeps.values())
    return Summary(
        case=case, seconds=seconds, unit=unit, target=target, sweeps=stats.sweeps,
        per_sweep_s=stats.seconds / stats.sweeps if stats.sweeps else 0.0,
        in_sweeps=stats.seconds / total, in_kernels=kernel_seconds(profile).get((), 0.0) / total,
        inputs=outermost(profile, lambda n: n.startswith(("input checks:", "inputs:"))) / total,
        results=outermost(profile, lambda n: n.startswith("results:")) / total)


def print_summary(rows: list[Summary]) -> None:
    """The closing summary of cases 1-4."""
    head = ("case", "best", "target", "sweeps", "ms/sweep", "in sweeps", "in kernels",
            "input checks", "results")
    table = [(r.case, f"{r.seconds * 1e3:.2f} ms" if r.unit == "ms" else f"{r.seconds:.3f} s",
              r.target, f"{r.sweeps}", f"{r.per_sweep_s * 1e3:.2f}", f"{r.in_sweeps:.0%}",
              f"{r.in_kernels:.0%}", f"{r.inputs:.0%}", f"{r.results:.0%}") for r in rows]
    widths = [max(len(r[k]) for r in (head, *table)) for k in range(len(head))]
    print("\nsummary (best: uninstrumented; the shares: of the instrumented total)")
    for r in (head, *table):
        print("  " + r[0].ljust(widths[0]) + "".join(
            f"  {c:>{w}s}" for c, w in zip(r[1:], widths[1:], strict=True)))


def flight_cases(cases: set[int], repeats: int, batch_repeats: int, n_batch: int,
                 threshold: float) -> list[Summary]:
    """Run and print cases 1-4 (the cases of ``cases`` among them), then their summary.

    Parameters
    ----------
    cases : set of int
    repeats : int
        Repeats of each single flight (cases 1-3).
    batch_repeats : int
        Repeats of each batch (case 4).
    n_batch : int
        Climbs per batch.
    threshold : float
        See :func:`print_tree`.

    Returns
    -------
    list of Summary
    """
    import perfbox
    from perfbox import compiled
    from perfbox.flight.route import builtin_route

    ac = perfbox.load_aircraft("crj700")
    climb = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
    instrument = Instrument()
    replacements = instrument.flight_replacements()
    print(f"kernels: {compiled.kernel_name()}, {compiled.threads()} thread(s)")
    plain: dict[str, float] = {}
    rows: list[Summary] = []

    def case(key: str, title: str, func: Callable[[], Any], n: int, unit: str,
             describe: Callable[[Any], str], target: str) -> None:
        elapsed, profile, result = measure(instrument, replacements, func, n)
        plain[key] = elapsed
        rows.append(summarize(title.split(" (", 1)[0].replace("standard climb, ", ""), elapsed,
                              unit, target, profile))
        show = (lambda s: f"{s * 1e3:.2f} ms") if unit == "ms" else (lambda s: f"{s:.3f} s")
        print(f"\n{title}")
        print(f"  {describe(result)}")
        print(f"  best of {n} after a warm-up, in turn: {show(elapsed)} uninstrumented, "
              f"{show(profile.total_s)} instrumented (the wrappers' overhead and the machine's "
              f"noise: {show(profile.total_s - elapsed)}){'; target ' + target if target else ''}")
        print_tree(title.split(". ", 1)[1], profile, unit, threshold)
        print_sweeps(profile, unit)
        print_kernels(profile, unit)
        unaccounted = profile.total_s - sum(t.seconds for p, t in profile.phases.items()
                                            if len(p) == 1)
        print(f"  unaccounted (in no phase): {show(unaccounted)}, "
              f"{unaccounted / profile.total_s:.1%} of the instrumented total")

    def one(**kw: Any) -> Callable[[], Any]:
        return lambda: perfbox.fly(ac, climb, mass_kg=MASS_KG, **kw)

    def nodes(result: Any) -> str:
        return (f"5,000 ft -> FL350, 290 KCAS / M 0.77, 30 t: {len(result.history)} history "
                f"nodes, status {result.summary['status']}")

    for number, strategy in ((1, "fixed"), (2, "min_time")):
        if number in cases:
            case(strategy, f"{number}. fly(), standard climb, strategy={strategy!r}",
                 one(strategy=strategy), repeats, "ms", nodes,
                 TARGETS["climb"] if number == 1 else TARGETS["ratio"])
    if 3 in cases:
        route = builtin_route("cyul_kdca_arrival")

        def gate_to_gate(result: Any) -> str:
            s = result.summary
            return (f"{route.length_km:.0f} km, {len(route.waypoints)} waypoints: "
                    f"{len(result.history)} history nodes, TOD at {s['tod_distance_km']:.1f} km, "
                    f"status {s['status']}")

        case("route", "3. fly() along the route cyul_kdca_arrival, gate to gate",
             one(route=route), repeats, "ms", gate_to_gate, "")
    if 4 in cases:
        from draws import climbs  # (benchmarks/draws.py: the climbs bench_fly.py flies)

        frame = climbs(n_batch)
        for strategy in ("fixed", "min_time"):
            def batch(strategy: str = strategy) -> Any:
                return perfbox.fly_batch(ac, frame, strategy=strategy)

            def ok(result: Any) -> str:
                return (f"260-320 KCAS, FL300-350, M 0.72-0.78, 28-33 t: ok "
                        f"{(result['status'] == 'ok').mean():.0%}")

            case(f"batch_{strategy}", f"4. fly_batch, {n_batch:,} climbs, "
                 f"strategy={strategy!r}", batch, batch_repeats, "s", ok,
                 f"{TARGETS[strategy]}: <= {n_batch / RATES[strategy]:.3f} s")
            print(f"  throughput: {n_batch / plain[f'batch_{strategy}']:,.0f} climbs/s "
                  f"uninstrumented (target {TARGETS[strategy]})")
    if "fixed" in plain and "min_time" in plain:
        print(f"\nmin_time against fixed, one climb: {plain['min_time'] / plain['fixed']:.2f}x "
              f"(target {TARGETS['ratio']})")
    print_summary(rows)
    return rows


# --------------------------------------------------------------------------- case 5

def phase_child(out: Path) -> None:
    """Do the work of ``perfbox study run STUDY --out out --force --quiet`` step by step
    (case 5's child process) and print the timeline as JSON on the last line.

    Parameters
    ----------
    out : pathlib.Path
        The study's output directory.
    """
    instrument = Instrument()
    profile = instrument.profile
    first = time.perf_counter()

    def step(name: str, func: Callable[[], Any]) -> Any:
        with instrument.phase(name):
            return func()

    def load(*names: str) -> Callable[[], Any]:
        return lambda: [importlib.import_module(n) for n in names]

    step("import numpy", load("numpy"))
    step("import pandas (and what it loads: pyarrow ...)", load("pandas"))
    step("import scipy.special (the studies' statistics)", load("scipy.special"))
    step("import matplotlib (matplotlib.figure, the Agg canvas)",
         load("matplotlib.figure", "matplotlib.backends.backend_agg"))
    step("import perfbox (the package; its names load on first use)", load("perfbox"))
    step("import perfbox.cli, build its parser (every command's module)",
         lambda: importlib.import_module("perfbox.cli").build_parser())
    step("import perfbox.studies.run (perfbox's flight and study modules)",
         load("perfbox.studies.run"))
    import perfbox
    import perfbox.cli
    from perfbox.plots.figures import figure_to_png
    from perfbox.studies import run

    ac = step("load the aircraft (crj700's tables)", lambda: perfbox.load_aircraft("crj700"))
    if importlib.util.find_spec("numba") is not None:
        step("import numba (the first compiled kernel imports it)", load("numba"))
    captured: dict[str, Any] = {}

    def setup() -> list[tuple[Any, str, Any]]:
        found = [*instrument.flight_replacements(), *instrument.numba_replacements(),
                 *instrument.replacements(study_phases())]
        real = run.run_study

        def keep(*args: Any, **kwargs: Any) -> Any:
            captured["result"] = real(*args, **kwargs)
            return captured["result"]

        found.append((run, "run_study", instrument.wrap("run_study", keep)))
        return found

    replacements = step(f"{EXTRA} the profiler's set-up: wrapping the functions", setup)
    climb = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
    with patched(replacements):
        step("first fly() (numba: cache loading, first dispatch)",
             lambda: perfbox.fly(ac, climb, mass_kg=MASS_KG))
        step(f"{EXTRA} second fly(), warm",
             lambda: perfbox.fly(ac, climb, mass_kg=MASS_KG))
        status = step("perfbox study run (perfbox.cli.main)",
                      lambda: perfbox.cli.main(["study", "run", str(ROOT / STUDY), "--out",
                                                str(out), "--force", "--quiet"]))
    if status:
        raise SystemExit(f"perfbox study run failed with status {status}")
    step_name = (f"{EXTRA} the figures again, one after the other (in a process forked from "
                 "this one)")
    rows = step(step_name, lambda: serial_figures(captured["result"], figure_to_png))
    for name, made_s, drawn_s in rows:
        profile.add((step_name, f"make {name} (its builder)"), made_s, False)
        profile.add((step_name, f"draw {name} (savefig to PNG)"), drawn_s, False)
    profile.total_s = time.perf_counter() - first
    data = {**profile.to_json(), "started": _STARTED, "finished": time.time(),
            "workers": os.cpu_count() or 1}
    print(json.dumps(data))


def serial_figures(result: Any, figure_to_png: Callable[..., bytes]
                   ) -> list[tuple[str, float, float]]:
    """Each figure of a study's result made and drawn one after the other: (name, make
    [s], draw [s]), in a process forked from this one, so that this one holds no figure
    more than the command does when it exits."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the fork: make, draw, report, and leave without the interpreter's exit
        os.close(read)
        try:
            rows = []
            for name in result.figures:
                start = time.perf_counter()
                figure = result.figures[name]
                made = time.perf_counter()
                figure_to_png(figure, dpi=result.study.report.dpi)
                rows.append((name, made - start, time.perf_counter() - made))
            with os.fdopen(write, "w") as stream:
                stream.write(json.dumps(rows))
        finally:
            os._exit(0)
    os.close(write)
    with os.fdopen(read) as stream:
        found = stream.read()
    os.waitpid(pid, 0)
    return [tuple(row) for row in json.loads(found)] if found else []


def print_numba(profile: Profile) -> None:
    """numba's part of each top-level step: the kernel modules' njit, the first calls of
    each signature (loading its machine code from the cache, or compiling it), and the
    compiled kernels' time (those first calls included)."""
    in_kernels = kernel_seconds(profile)
    head = ("step", "njit s", "first calls", "s", "cache loads", "s", "kernels s")
    table = []
    for step in [p for p in profile.phases if len(p) == 1]:
        found = {name: Timing() for name in (NUMBA_JIT, NUMBA_FIRST, NUMBA_LOAD)}
        for path, timing in profile.phases.items():
            if path[0] == step[0] and path[-1] in found:
                found[path[-1]].calls += timing.calls
                found[path[-1]].seconds += timing.seconds
        kernels = in_kernels.get(step, 0.0)
        if not kernels and not any(t.calls for t in found.values()):
            continue
        jit, first, load = found[NUMBA_JIT], found[NUMBA_FIRST], found[NUMBA_LOAD]
        table.append((step[0], f"{jit.seconds:.3f}", f"{first.calls}",
                      f"{first.seconds:.3f}", f"{load.calls}", f"{load.seconds:.3f}",
                      f"{kernels:.3f}"))
    if not table:
        return
    widths = [max(len(r[k]) for r in (head, *table)) for k in range(len(head))]
    print()
    for r in (head, *table):
        print("  " + r[0].ljust(widths[0]) + "".join(
            f"  {c:>{w}s}" for c, w in zip(r[1:], widths[1:], strict=True)))


def study_case(repeats: int, threshold: float, depth: int) -> float:
    """Run and print case 5: the command and the phase child in turn, ``repeats`` times
    each; the command's best wall time and the phases of the child whose work (its wall
    less the extras) was the shortest.

    Parameters
    ----------
    repeats : int
    threshold : float
        See :func:`print_tree`.
    depth : int
        Levels of the child's tree shown.

    Returns
    -------
    float
        The command's best wall time [s].
    """
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    walls: list[float] = []
    children: list[tuple[float, Profile]] = []
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "perfbox", "study", "run", STUDY, "--out",
                   str(Path(tmp) / "run"), "--force", "--quiet"]
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(command, check=True, env=env, cwd=ROOT)
            walls.append(time.perf_counter() - start)
            children.append(_phase_child_run(Path(tmp) / "child", env))
    wall = min(walls)
    work, profile = min(children, key=lambda c: c[0])
    print(f"\n5. perfbox study run {STUDY} --out DIR --force --quiet")
    print(f"  the whole process as a subprocess: {wall:.3f} s (best of {repeats}: "
          f"{', '.join(f'{w:.3f}' for w in walls)} s); target {TARGETS['study']}")
    print(f"  its phases: this script with --phase-child DIR in a child process, the same work "
          f"step by step with the command's default workers (the best of {repeats}, run in "
          "turn with the command)")
    print_tree("the child process (wall)", profile, "s", threshold, depth, in_order=True)
    print("  (render_pngs draws in processes forked from the run, where no phase is timed: the "
          "(extra) step makes and draws the figures again one after the other)")
    print_numba(profile)
    top = sum(t.seconds for p, t in profile.phases.items() if len(p) == 1)
    print(f"  unaccounted (in no phase): {profile.total_s - top:.3f} s, "
          f"{(profile.total_s - top) / profile.total_s:.1%} of the child's wall")
    print(f"  the command's work in the child (its wall less the extras): {work:.3f} s, "
          f"against {wall:.3f} s as the command itself (the runs: "
          f"{', '.join(f'{c[0]:.3f}' for c in children)} s)")
    print_study_summary(profile, work, wall)
    return wall


def print_study_summary(profile: Profile, work: float, wall: float) -> None:
    """Where the command's work in the phase child goes, in a few parts."""
    def named(name: str) -> float:
        return outermost(profile, lambda n: n == name)

    def top(match: Callable[[str], bool]) -> float:
        return sum(t.seconds for p, t in profile.phases.items() if len(p) == 1 and match(p[0]))

    first = top(lambda n: n.startswith("first fly()"))
    second = top(lambda n: n.startswith(f"{EXTRA} second fly()"))
    report = named("write the report")
    drawn = named("render_pngs: make and draw the figures")
    parts = [
        ("Python start-up and the imports (numpy, pandas, scipy, matplotlib, perfbox)",
         top(lambda n: n.startswith(("Python start-up", "import ")) and "numba" not in n)),
        ("loading the aircraft", top(lambda n: n.startswith("load the aircraft"))),
        ("numba: its import, and the first fly()'s cache loading and first dispatch "
         "(the first fly() less the second)",
         top(lambda n: n.startswith("import numba")) + first - second),
        ("the first fly()'s own flying (as long as the warm second one)", second),
        ("flying the study (fly_batch and the chunks)", named("fly the study")),
        ("the example histories (written to histories.csv and read back)",
         named("example histories")),
        ("statistics and the figure set", named("statistics and the figure set")),
        ("making and drawing the figures (render_pngs, forked processes)", drawn),
        ("the report's other files (results.csv, summary.csv, report.md/.html ...)",
         report - drawn),
        ("the interpreter's exit", top(lambda n: n.startswith("interpreter exit"))),
    ]
    rest = work - sum(seconds for _, seconds in parts)
    parts.append(("the rest (argument parsing, the study's reading, the output directory ...)",
                  rest))
    width = max(len(name) for name, _ in parts) + 2
    print(f"\n  where the command's {work:.3f} s go (the child's work; the command itself "
          f"{wall:.3f} s, target {TARGETS['study']})")
    for name, seconds in parts:
        print(f"    {name:{width}s}{seconds:8.3f} s{seconds / work:7.1%}")


def _phase_child_run(out: Path, env: dict[str, str]) -> tuple[float, Profile]:
    """One run of the phase child: its work [s] (its wall less the extras) and its
    phases, the interpreter's start-up and exit added, the total its wall."""
    spawned = time.time()
    done = subprocess.run([sys.executable, __file__, "--phase-child", str(out)],
                          capture_output=True, text=True, env=env, cwd=ROOT)
    ended = time.time()
    if done.returncode:
        raise SystemExit(f"the phase child failed:\n{done.stderr}")
    data = json.loads(done.stdout.strip().splitlines()[-1])
    profile = Profile.from_json(data)
    profile.phases = {
        ("Python start-up (the interpreter, site, this script's first line)",):
            Timing(1, data["started"] - spawned),
        **profile.phases,
        ("interpreter exit (after the last step)",): Timing(1, ended - data["finished"])}
    profile.total_s = ended - spawned
    extras = sum(t.seconds for p, t in profile.phases.items()
                 if len(p) == 1 and p[0].startswith(EXTRA))
    return profile.total_s - extras, profile


# --------------------------------------------------------------------------- main

def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="fewer repeats (the run takes under 3 minutes)")
    parser.add_argument("--cases", default="1,2,3,4,5",
                        help="the cases to run, comma separated (default: all)")
    parser.add_argument("--batch", type=int, default=BATCH_SCENARIOS,
                        help=f"climbs per batch of case 4 (default {BATCH_SCENARIOS:,})")
    parser.add_argument("--threshold", type=float, default=THRESHOLD_PCT,
                        help="phases under this share of the total [%%] are summed into "
                             f"one line per level (default {THRESHOLD_PCT})")
    parser.add_argument("--depth", type=int, default=STUDY_DEPTH,
                        help=f"levels of case 5's tree shown (default {STUDY_DEPTH})")
    parser.add_argument("--phase-child", type=Path, metavar="DIR",
                        help=argparse.SUPPRESS)  # case 5's child process
    args = parser.parse_args()
    if args.phase_child is not None:
        phase_child(args.phase_child)
        return
    cases = {int(c) for c in args.cases.split(",") if c.strip()}
    repeats = QUICK_REPEATS if args.quick else REPEATS
    import numpy as np

    print(f"perfbox profile: Python {platform.python_version()}, numpy {np.__version__}, "
          f"{os.cpu_count()} cores; OMP/OpenBLAS/PERFBOX threads pinned to 1; "
          f"{'quick' if args.quick else 'full'} run")
    threshold = args.threshold / 100.0
    if cases & {1, 2, 3, 4}:
        flight_cases(cases, repeats, 2 if args.quick else 3, args.batch, threshold)
    if 5 in cases:
        study_case(2 if args.quick else 3, threshold, args.depth)


if __name__ == "__main__":
    main()
