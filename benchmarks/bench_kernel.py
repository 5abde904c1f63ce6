"""The compiled kernels (``perfbox[fast]``, numba) against numpy, side by side.

``perfbox.set_kernel`` switches all of them at once: the trim solver, the winglet twist
search and the table lookups.

Run with ``python benchmarks/bench_kernel.py`` (``--quick``: 10^5 trim points instead of
10^6 and no 10,000-climb batches). BLAS/OpenMP threads are pinned to one before numpy
loads. Each case runs with ``perfbox.set_kernel("numpy")`` and ``("numba")`` in turn,
``--rounds`` times (2 by default), and the best time of each is shown with the speed-up.
Cases:

1. ``trim_climb`` of 10^4 and 10^6 points (the draw of ``bench_fly.py``), and the peak
   memory of the 10^6-point call: the growth of the peak resident set (VmHWM, Linux) of a
   fresh process over its peak after a warm-up (the kernel's arrays are numba's, which
   tracemalloc does not see);
2. ``fly_batch`` of 2,000 and 10,000 climbs (``bench_fly.climbs``), ``fixed`` and
   ``min_time``;
3. one standard climb, ``fly()``, ``min_time`` and ``fixed``;
4. one-off costs, each in a fresh process: ``import numba``; what the first solve with
   the kernels takes beyond the second (numba imported, the trim kernel and the table
   lookups loaded from numba's cache), then the first ``min_time`` flight beyond the
   second (the twist search loaded); and the same without a cache (an empty
   ``NUMBA_CACHE_DIR``: compiled).
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy as np  # noqa: E402
from bench_fly import climbs, trim_points  # noqa: E402

import perfbox  # noqa: E402
from perfbox.trim import kernel  # noqa: E402

KERNELS = ("numpy", "numba")


def best(func, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


def fresh(code: str, **env: str) -> dict:
    """Run ``code`` in a fresh interpreter (this checkout first on the path); its last
    stdout line is JSON."""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True, env={**os.environ, "PYTHONPATH": str(ROOT), **env})
    return json.loads(done.stdout.strip().splitlines()[-1])


MEMORY = r"""
import json, numpy as np, perfbox
from perfbox.trim import kernel

def peak_mb():  # the process's peak resident set (VmHWM: of this program, not its parent's)
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmHWM")) / 1024

kernel.set_kernel({kernel!r})
ac = perfbox.load_aircraft("crj700")
rng = np.random.default_rng(0)
n = {n}
h, m = rng.uniform(10000.0, 35000.0, n), rng.uniform(28000.0, 33000.0, n)
perfbox.trim_climb(ac, altitude_ft=h[:20000], cas_kt=280.0, mass_kg=m[:20000])
before = peak_mb()
perfbox.trim_climb(ac, altitude_ft=h, cas_kt=280.0, mass_kg=m)
print(json.dumps({{"peak_growth_MB": peak_mb() - before}}))
"""

LOAD = r"""
import json, time, perfbox
from perfbox.trim import kernel
ac = perfbox.load_aircraft("crj700")
kernel.set_kernel("numpy")
trim = lambda: perfbox.trim_climb(ac, altitude_ft=10000.0, cas_kt=280.0, mass_kg=30000.0)
trim()
kernel.set_kernel("numba")
start = time.perf_counter()
trim()  # numba imported, the kernel loaded (or compiled)
first = time.perf_counter() - start
start = time.perf_counter()
trim()
trim_load = first - (time.perf_counter() - start)
climb = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
fly = lambda: perfbox.fly(ac, climb, mass_kg=30000.0, strategy="min_time")
start = time.perf_counter()
fly()  # the twist search loaded (or compiled)
first = time.perf_counter() - start
start = time.perf_counter()
fly()
print(json.dumps({"seconds": trim_load,
                  "search_seconds": first - (time.perf_counter() - start)}))
"""

IMPORT = r"""
import json, time
start = time.perf_counter()
import numba
print(json.dumps({"seconds": time.perf_counter() - start}))
"""


def measure(quick: bool, rounds: int) -> list[tuple[str, str, dict[str, float]]]:
    """Every case: (case, unit, {kernel: value}), rates in /s, times in ms."""
    ac = perfbox.load_aircraft("crj700")
    climb = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
    n_trim = 100_000 if quick else 1_000_000
    cases = []
    for n in (10_000, n_trim):
        h, m = trim_points(n)
        cases.append((f"trim_climb, {n:,} points", "/s", n, 5 if n <= 10_000 else 1,
                      lambda h=h, m=m: perfbox.trim_climb(ac, altitude_ft=h, cas_kt=280.0,
                                                          mass_kg=m)))
    for n in (2_000,) if quick else (2_000, 10_000):
        frame = climbs(n)
        for strategy in ("fixed", "min_time"):
            cases.append((f"fly_batch, {n:,} climbs, {strategy}", "/s", n, 1,
                          lambda f=frame, s=strategy: perfbox.fly_batch(ac, f, strategy=s)))
    cases.append(("one standard climb, fly(), min_time", "ms", 0, 7,
                  lambda: perfbox.fly(ac, climb, mass_kg=30000.0, strategy="min_time")))
    cases.append(("one standard climb, fly()", "ms", 0, 7,
                  lambda: perfbox.fly(ac, climb, mass_kg=30000.0)))
    for name in KERNELS:  # warm both paths (the kernels' first calls load them)
        kernel.set_kernel(name)
        for _, _, _, _, func in cases[:1] + cases[-2:]:
            func()
    results: dict[str, dict[str, float]] = {}
    for _ in range(rounds):
        for case, unit, n, repeats, func in cases:
            for name in KERNELS:
                kernel.set_kernel(name)
                t = best(func, repeats)
                value = n / t if unit == "/s" else t * 1e3
                old = results.setdefault(case, {}).get(name)
                better = old is None or (value > old if unit == "/s" else value < old)
                results[case][name] = value if better else old
    rows = [(case, unit, results[case]) for case, unit, *_ in cases]
    memory = {name: fresh(MEMORY.format(kernel=name, n=n_trim))["peak_growth_MB"]
              for name in KERNELS}
    rows.insert(2, (f"trim_climb, {n_trim:,} points, peak memory growth", "MB", memory))
    with tempfile.TemporaryDirectory() as empty:
        once = {
            "import numba": fresh(IMPORT)["seconds"],
            **{f"first {what}, {how}": value
               for how, run in (("from the cache (import included)", fresh(LOAD)),
                                ("without a cache (compiled)",
                                 fresh(LOAD, NUMBA_CACHE_DIR=empty)))
               for what, value in (("solve (trim kernel, table lookups)", run["seconds"]),
                                   ("min_time flight (twist search)",
                                    run["search_seconds"]))},
        }
    for case, seconds in once.items():
        rows.append((f"one-off: {case}", "s", {"numba": seconds}))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    if not kernel.numba_available():
        raise SystemExit("numba is not installed: pip install 'perfbox[fast]'")
    import numba

    print(f"perfbox {perfbox.__version__}, numpy {np.__version__}, numba {numba.__version__}, "
          f"{os.cpu_count()} cores, threads pinned to 1")
    print(f"{'case':58s} {'numpy':>12s} {'numba':>12s} {'speed-up':>9s}")
    for case, unit, values in measure(args.quick, args.rounds):
        cells = []
        for name in KERNELS:
            v = values.get(name)
            cells.append(f"{'':>12s}" if v is None else f"{v:>9,.{0 if unit == '/s' else 2}f}"
                         f" {unit:2s}")
        ratio = ""
        if len(values) == 2:
            a, b = values["numpy"], values["numba"]
            ratio = f"x{(b / a if unit == '/s' else a / b):.2f}" if unit != "MB" else ""
        print(f"{case:58s} {cells[0]} {cells[1]} {ratio:>9s}")


if __name__ == "__main__":
    main()
