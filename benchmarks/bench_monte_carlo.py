"""Monte Carlo studies at scale: whole-process time, scaling, workers, peak memory.

Run with plain Python (the cases run with cwd = the temporary directory)::

    OMP_NUM_THREADS=1 python benchmarks/bench_monte_carlo.py [--sizes 1000 10000] [--full]
    python benchmarks/bench_monte_carlo.py --no-real --stand-in-sizes 10000 \
        --skip-controls --against /path/to/other/checkout --rounds 2

Every case runs in a fresh interpreter (``--case``), so that its wall time
includes the start-up, the study check, the sampling, the flights on the
worker pool, the Parquet chunks, the statistics, the figures and the report.
Its peak memory is that of the whole process tree (the run, its workers and the
processes forked to draw the figures), given twice: the resident sizes summed
(RSS, which counts a page shared by several processes in each: the libraries, and
the pages a forked process shares with its parent), sampled every 0.1 s with
psutil, and the proportional sizes summed (PSS, which counts a shared page once,
split among the processes that map it: the physical memory the tree uses; Linux
only, else NaN), sampled every second (see :data:`PSS_EVERY_S`). Beside them,
the peaks of the run alone and of its largest child (``ru_maxrss``, RSS; a forked
child's counts the run's pages it shares). ``--against DIR`` runs every case also
with the perfbox of another checkout (``PYTHONPATH``), alternating, ``--rounds``
times each (best of).

Cases:

- ``winglet_climb_mc`` (3 strategies, the real engine) cut to each of
  ``--sizes`` scenarios on 2 workers (``--full`` adds 100,000), each split into
  the time before the first flight (start-up, study check), the flights and
  the statistics and report after the last chunk;
- ``--one-worker`` scenarios (default: the largest size) on 1 worker, for the
  2-worker speed-up, side by side with the same size on 2;
- the study pipeline alone: the same study with a stand-in ``fly_batch`` (a
  closed-form function of the inputs, no trim) at each size and at
  ``--stream`` scenarios (default 1,000,000; the whole run: sampling, chunks,
  statistics, figures, results.csv and the report): the time outside the
  flights and the peak memory of a million-scenario study (flying a million
  climbs × 3 strategies with the real engine would take hours here).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
OUTPUTS = ("climb_time_s", "climb_distance_km", "climb_fuel_kg", "cruise_time_s",
           "cruise_distance_km", "cruise_fuel_kg", "time_s", "distance_km", "fuel_kg",
           "crossover_alt_ft", "toc_alt_ft", "toc_distance_km", "final_mass_kg")


def stand_in_fly_batch(aircraft, scenarios, **options):
    """Closed-form climb outputs of the inputs (no trim): a stand-in for fly_batch."""
    n = len(scenarios)
    climb_t = (scenarios["cruise_alt_ft"].to_numpy() - 5000.0) / 2000.0 * 60.0
    out = pd.DataFrame({name: climb_t for name in OUTPUTS}, index=scenarios.index)
    out["status"] = np.full(n, "ok")
    out["error"] = np.full(n, "")
    return out


def _peak_mb() -> tuple[float, float]:
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    return own, child


def case_study(n: int, workers: int, stand_in: int = 0, chunk: int = 0) -> dict:
    from dataclasses import replace

    from perfbox.studies.run import load_study, run_study

    start = time.perf_counter()
    marks: list[float] = []

    def progress(done: int, total: int) -> None:
        marks.append(time.perf_counter())

    study = load_study("winglet_climb_mc")
    if n > study.total_scenarios:
        study = replace(study, n_scenarios=n)
    if chunk:
        study = replace(study, run=replace(study.run, chunk_size=chunk))
    with tempfile.TemporaryDirectory() as folder:
        result = run_study(study, out=Path(folder) / "out", max_scenarios=n,
                           workers=workers, progress=progress,
                           **({"fly_batch": stand_in_fly_batch} if stand_in else {}))
        failures = len(result.failures)
        size = sum(p.stat().st_size for p in (Path(folder) / "out").rglob("*")) / 1e6
    end = time.perf_counter()
    own, child = _peak_mb()
    return {"seconds": end - start, "before_s": marks[0] - start,
            "flights_s": marks[-1] - marks[0], "after_s": end - marks[-1],
            "failures": failures, "rss_mb": own, "child_rss_mb": child, "out_mb": size}


FLY_CONTROL = """
import time
from perfbox.aircraft.model import load_aircraft
from perfbox.flight.profile import fly_batch
from perfbox.studies.run import expand_runs, load_study, sample_scenarios
from perfbox.studies.flights import flight_frame
study = load_study("winglet_climb_mc")
frame = flight_frame(expand_runs(study, sample_scenarios(study, max_scenarios=300)))
aircraft = load_aircraft("crj700")
fly_batch(aircraft, frame.iloc[:30])
start = time.perf_counter()
fly_batch(aircraft, frame)
print(time.perf_counter() - start)
"""


def case_cpu(processes: int, flights: int) -> dict:
    """Time of a fixed job run in ``processes`` independent processes at once: a
    pure-Python loop, or (``flights``) one fly_batch call of 900 climbs."""
    code = FLY_CONTROL if flights else "import time\nt = time.perf_counter()\nx = 0\n" \
        "for i in range(20_000_000): x += i * i\nprint(time.perf_counter() - t)"
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1")
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                              text=True) for _ in range(processes)]
    seconds = [float(proc.communicate()[0].split()[-1]) for proc in procs]
    return {"seconds": max(seconds)}


RSS_EVERY_S = 0.1
"""Interval of the process tree's resident sizes (cheap: the kernel's counters)."""
PSS_EVERY_S = 1.0
"""Interval of its proportional sizes: reading one walks the process's page tables
(measured: 3.4 ms for a process holding numba's kernels), which every 0.1 s for the
four processes of a two-worker run takes about 14 % of a core from the workers on two
cores; once a second, about 1.4 %."""


def _rss(members: list) -> float:
    """The resident sizes (RSS) of processes, summed [MB]."""
    total = 0.0
    for member in members:
        try:
            total += member.memory_info().rss
        except Exception:  # a process that ended
            pass
    return total / 2**20


def _pss(members: list) -> float:
    """The proportional sizes (PSS) of processes, summed [MB]: ``/proc/PID/smaps_rollup``
    where the system has it (Linux), else NaN.

    RSS counts a page shared by several processes (the libraries, the pages a forked
    process shares with its parent until either writes them) in each of them; PSS
    counts such a page once, split among the processes that map it, so the PSS of
    the tree is the physical memory it uses."""
    total = 0.0
    for member in members:
        try:
            text = Path(f"/proc/{member.pid}/smaps_rollup").read_text()
        except FileNotFoundError:
            if not Path("/proc/self/smaps_rollup").exists():
                return float("nan")
            continue  # a process that ended
        except OSError:
            continue
        for line in text.splitlines():
            if line.startswith("Pss:"):
                total += float(line.split()[1]) * 1024.0
                break
    return total / 2**20


def _spawn(*args: str, tree: Path = ROOT) -> dict:
    """Run a case in a fresh interpreter importing perfbox from ``tree``; add the peak
    resident (RSS) and proportional (PSS) sizes of its process tree, summed over the
    run and its workers (including the processes forked to draw the figures)."""
    env = dict(os.environ, PYTHONPATH=str(tree), OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MPLBACKEND="Agg")
    proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--case",
                             *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tempfile.gettempdir())
    tree_rss = tree_pss = 0.0
    try:
        import psutil  # optional: the benchmark's own need
    except ImportError:
        psutil = None
    if psutil is not None:
        parent = psutil.Process(proc.pid)
        next_pss = time.perf_counter()
        while proc.poll() is None:
            try:
                members = [parent, *parent.children(recursive=True)]
                tree_rss = max(tree_rss, _rss(members))
                if time.perf_counter() >= next_pss:
                    tree_pss = max(tree_pss, _pss(members))
                    next_pss = time.perf_counter() + PSS_EVERY_S
            except psutil.Error:
                pass
            time.sleep(RSS_EVERY_S)
    out, err = proc.communicate()
    if proc.returncode:
        raise RuntimeError(f"case {args} failed:\n{err}")
    result = json.loads(out.strip().splitlines()[-1])
    nan = float("nan")
    result["tree_mb"] = tree_rss if psutil is not None else nan
    result["tree_pss_mb"] = tree_pss if psutil is not None else nan
    return result


def _best(*args: str, trees: list[Path], rounds: int) -> dict[Path, dict]:
    """Each tree's case, ``rounds`` times alternating between the trees; per tree the
    round of the shortest wall time, with the smallest peaks over its rounds."""
    runs: dict[Path, list[dict]] = {tree: [] for tree in trees}
    for _ in range(rounds):
        for tree in trees:
            runs[tree].append(_spawn(*args, tree=tree))
    best = {}
    for tree, results in runs.items():
        chosen = dict(min(results, key=lambda r: r["seconds"]))
        for key in ("tree_mb", "tree_pss_mb", "rss_mb", "child_rss_mb"):
            chosen[key] = min(r[key] for r in results)
        best[tree] = chosen
    return best


def _row(n: int, workers: int, r: dict, what: str, tree: str = "") -> str:
    return (f"{what:<9} {tree:<6} {n:>10,} {workers:>3} {r['seconds']:>8.1f} "
            f"{1e3 * r['seconds'] / n:>9.3f} {r['before_s']:>7.1f} {r['flights_s']:>8.1f} "
            f"{r['after_s']:>7.1f} {r['tree_mb']:>8.0f} {r['tree_pss_mb']:>8.0f} "
            f"{r['rss_mb']:>7.0f} {r['child_rss_mb']:>7.0f} {r['failures']:>6}")


HEADER = (f"{'fly_batch':<9} {'tree':<6} {'scenarios':>10} {'wk':>3} {'wall [s]':>8} "
          f"{'ms/scen.':>9} {'pre [s]':>7} {'fly [s]':>8} {'post [s]':>7} {'RSS MB':>8} "
          f"{'PSS MB':>8} {'run MB':>7} {'wkr MB':>7} {'not ok':>6}")


def _scaling(label: str, timings: dict[int, float]) -> None:
    sizes = sorted(timings)
    small, large = sizes[0], sizes[-1]
    per = {n: timings[n] / n for n in sizes}
    print(f"{label}: time per scenario " + ", ".join(
        f"{n:,}: {1e3 * per[n]:.3f} ms" for n in sizes)
        + f"; {large:,} against {small:,}: x{per[large] / per[small]:.2f} "
        "(1.00 = proportional, within 20 % if 0.80-1.20)")
    if len(sizes) > 2:
        slope, fixed = np.polyfit(np.array(sizes, float), [timings[n] for n in sizes], 1)
        worst = max(abs(timings[n] - (fixed + slope * n)) / timings[n] for n in sizes)
        print(f"  fit t = a + b N: a = {fixed:.1f} s (fixed: start-up, check, report), "
              f"b = {1e3 * slope:.3f} ms per scenario; largest deviation {100 * worst:.1f} %")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000])
    parser.add_argument("--full", action="store_true", help="also fly 100,000 scenarios")
    parser.add_argument("--stream", type=int, default=1_000_000)
    parser.add_argument("--stream-chunk", type=int, default=5000)
    parser.add_argument("--one-worker", type=int, help="size of the 1-worker case "
                        "(default: the largest of --sizes)")
    parser.add_argument("--skip-controls", action="store_true")
    parser.add_argument("--stand-in-sizes", type=int, nargs="+",
                        help="sizes of the pipeline-alone cases (default: --sizes)")
    parser.add_argument("--no-real", action="store_true",
                        help="only the pipeline with the stand-in fly_batch")
    parser.add_argument("--against", type=Path, help="another checkout whose perfbox is "
                        "measured side by side (each case alternately in both)")
    parser.add_argument("--rounds", type=int, default=1,
                        help="alternating rounds per case (best of)")
    parser.add_argument("--case", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.case:
        kind, *rest = args.case
        values = [int(v) for v in rest]
        cases = {"study": case_study, "cpu": case_cpu}
        print(json.dumps(cases[kind](*values)))
        return

    trees = [ROOT, *([args.against.resolve()] if args.against else [])]
    names = {ROOT: "this", **({trees[1]: "other"} if args.against else {})}
    print(f"cores: {os.cpu_count()}, OMP_NUM_THREADS=1, study winglet_climb_mc "
          "(3 strategies), whole process per case; pre = before the first flight, post = "
          "after the last chunk (statistics, figures, results.csv, report). Peak memory of "
          "the run and its workers (and the processes forked to draw the figures) "
          "together: RSS MB sums their resident sizes (a page shared by several "
          "processes, a library or a forked process's pages, counts in each; sampled "
          "every 0.1 s), PSS MB their proportional sizes (a shared page counted once: the "
          "physical memory used; sampled every second); run MB and wkr MB are the run's "
          "and its largest child's own peak (ru_maxrss, RSS)")
    if args.against:
        print(f"this = {ROOT}, other = {trees[1]}; best of {args.rounds} alternating "
              "round(s) (shortest wall time; smallest peaks)")
    if not args.skip_controls:
        for flights, job in ((0, "a pure-Python loop"), (1, "fly_batch of 900 climbs")):
            alone = _spawn("cpu", "1", str(flights))["seconds"]
            pair = _spawn("cpu", "2", str(flights))["seconds"]
            print(f"hardware control, {job}: 2 independent processes at once give "
                  f"{2 * alone / pair:.2f}x the throughput of 1 ({alone:.2f} s alone, "
                  f"{pair:.2f} s each as a pair): the ceiling of a 2-worker speed-up here")
    sizes = sorted(set(args.sizes) | ({100_000} if args.full else set()))
    print(HEADER)
    real, fake, runs = {}, {}, {}

    def case(what: str, n: int, workers: int, *extra: str, note: str = "") -> dict:
        best = _best("study", str(n), str(workers), *extra, trees=trees, rounds=args.rounds)
        for tree in trees:
            print(_row(n, workers, best[tree], what, names[tree]) + note, flush=True)
        if args.against:
            this, other = best[ROOT], best[trees[1]]
            print(f"{'':<9} this/other: wall x{this['seconds'] / other['seconds']:.2f}, "
                  f"RSS x{this['tree_mb'] / other['tree_mb']:.2f}, "
                  f"PSS x{this['tree_pss_mb'] / other['tree_pss_mb']:.2f}, "
                  f"run x{this['rss_mb'] / other['rss_mb']:.2f}", flush=True)
        return best[ROOT]

    m = args.one_worker or sizes[-1]
    if not args.no_real:
        for n in sizes:
            runs[n] = r = case("real", n, 2)
            real[n] = r["seconds"]
        if m not in real:
            runs[m] = case("real", m, 2)
        one = case("real", m, 1)
    for n in sorted(args.stand_in_sizes or sizes):
        fake[n] = case("stand-in", n, 2, "1")["seconds"]
    big = case("stand-in", args.stream, 2, "1", str(args.stream_chunk),
               note=f"  (chunks of {args.stream_chunk:,})")
    print(f"{args.stream:,} scenarios: {big['out_mb']:.0f} MB written")
    if not args.no_real:
        print(f"speed-up 2 workers / 1 at {m:,}: {one['seconds'] / runs[m]['seconds']:.2f}x "
              f"whole process, {one['flights_s'] / runs[m]['flights_s']:.2f}x the flights")
        _scaling("real engine, 2 workers", real)
    _scaling("stand-in fly_batch (the pipeline alone), 2 workers", fake)
    if 100_000 not in real and not args.no_real:
        print("100,000 scenarios x 3 strategies with the real engine: not measured "
              "(run with --full)")


if __name__ == "__main__":
    main()
