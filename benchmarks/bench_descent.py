"""Whole flights gate to gate (climb, cruise, descent) against climbs, side by side in one run.

Run with ``python benchmarks/bench_descent.py`` (``--quick`` for 2,000-scenario
batches instead of 10,000; ``--against DIR`` to measure another checkout too, in a
subprocess with ``PYTHONPATH=DIR``, the two alternating ``--rounds`` times, 2 by
default, and print both side by side). BLAS/OpenMP threads are pinned to one
before numpy loads; every figure is the best of several repeats (the batches run
once per round), and each ratio is that of the best times of one checkout.

1. one standard climb (5,000 ft -> FL350, 290 KCAS / M 0.77, 30 t), ``fly()``;
2. the CYUL-KDCA flight along ``cyul_kdca_arrival`` gate to gate (climb, cruise,
   idle descent and approach to KDCA's threshold), ``fly()``, and its ratio to (1);
3. ``fly_batch`` of climbs drawn like the winglet study (260-320 KCAS, FL300-350,
   M 0.72-0.78, 28-33 t), and of the same scenarios flown as whole flights to a
   900 km destination; the ratio of their times.

Target: a whole flight at most 2.5 times a climb.
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from draws import climbs  # noqa: E402  (benchmarks/draws.py)

import perfbox  # noqa: E402
from perfbox.flight.route import builtin_route  # noqa: E402

REPEATS = 7


def best(func, repeats: int = REPEATS) -> float:
    func()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


def measure(quick: bool) -> dict[str, float]:
    """Best times [s] of the four cases, and the whole flight's summary figures."""
    n_batch = 2_000 if quick else 10_000
    ac = perfbox.load_aircraft("crj700")
    route = builtin_route("cyul_kdca_arrival")
    climb = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
    out: dict[str, float] = {}
    out["climb"] = best(lambda: perfbox.fly(ac, climb, mass_kg=30000.0))
    out["whole"] = best(lambda: perfbox.fly(ac, climb, mass_kg=30000.0, route=route))
    whole = perfbox.fly(ac, climb, mass_kg=30000.0, route=route)
    out["climb_nodes"] = len(perfbox.fly(ac, climb, mass_kg=3e4).history)
    out["whole_nodes"] = len(whole.history)
    out["distance_km"] = whole.summary["distance_km"]
    out["tod_km"] = whole.summary["tod_distance_km"]
    frame = climbs(n_batch)
    flights = frame.assign(total_distance_km=900.0, destination_elevation_ft=0.0)
    out["batch_climbs"] = best(lambda: perfbox.fly_batch(ac, frame), repeats=1)
    out["batch_whole"] = best(lambda: perfbox.fly_batch(ac, flights), repeats=1)
    out["ok"] = (perfbox.fly_batch(ac, flights.iloc[:200])["status"] == "ok").mean()
    out["n_batch"] = n_batch
    return out


def _merge(old: dict[str, float] | None, new: dict[str, float]) -> dict[str, float]:
    if old is None:
        return new
    return {k: min(old[k], v) if k in TIMES else v for k, v in new.items()}


TIMES = ("climb", "whole", "batch_climbs", "batch_whole")


def table(m: dict[str, float]) -> list[tuple[str, str, str]]:
    n = int(m["n_batch"])
    return [
        (f"one standard climb, fly() ({m['climb_nodes']:.0f} nodes)",
         f"{m['climb'] * 1e3:.1f} ms", ""),
        (f"CYUL-KDCA gate to gate, fly() ({m['whole_nodes']:.0f} nodes, "
         f"{m['distance_km']:.0f} km, TOD at {m['tod_km']:.0f} km)",
         f"{m['whole'] * 1e3:.1f} ms = {m['whole'] / m['climb']:.2f}x the climb", "<= 2.5x"),
        (f"fly_batch, {n:,} climbs",
         f"{n / m['batch_climbs']:,.0f} /s ({m['batch_climbs']:.2f} s)", ""),
        (f"fly_batch, {n:,} whole flights (900 km, to sea level)",
         f"{n / m['batch_whole']:,.0f} /s ({m['batch_whole']:.2f} s; ok {m['ok']:.0%} of 200)"
         f" = {m['batch_whole'] / m['batch_climbs']:.2f}x the climbs", "<= 2.5x"),
    ]


def main() -> None:
    quick = "--quick" in sys.argv
    if "--json" in sys.argv:  # the other checkout's figures, for --against
        print(json.dumps(measure(quick)))
        return
    against = None
    if "--against" in sys.argv:
        against = Path(sys.argv[sys.argv.index("--against") + 1]).resolve()
    rounds = int(sys.argv[sys.argv.index("--rounds") + 1]) if "--rounds" in sys.argv else 2
    mine: dict[str, float] | None = None
    theirs: dict[str, float] | None = None
    for _ in range(rounds if against is not None else 1):
        # alternate the two checkouts, so that the machine's load affects both alike
        if against is not None:
            done = subprocess.run(
                [sys.executable, __file__, "--json", *(["--quick"] if quick else [])],
                capture_output=True, text=True, check=True,
                env={**os.environ, "PYTHONPATH": str(against)})
            theirs = _merge(theirs, json.loads(done.stdout.strip().splitlines()[-1]))
        mine = _merge(mine, measure(quick))
    assert mine is not None
    rows = table(mine)
    if theirs is None:
        width = max(len(r[0]) for r in rows)
        for what, value, target in rows:
            print(f"{what:<{width}}  {value}  {target}")
        return
    print(f"this checkout against {against}")
    for (what, value, target), (_, before, _) in zip(rows, table(theirs), strict=True):
        print(f"{what}\n    before: {before}\n    after:  {value}  {target}")


if __name__ == "__main__":
    main()
