"""A whole flight's approach (flaps, gear, speedbrakes) against a climb, and the kernels'
first compile, for one or two checkouts side by side.

Run with ``python benchmarks/bench_approach.py`` (``--against DIR``: another checkout
too; ``--rounds N``, 3 by default; ``--compile``: the first-compile figures as well). Each
figure is measured in fresh processes, ``PYTHONPATH`` switching the checkout, the two
checkouts alternating round by round so that the machine's load affects both alike; BLAS
and OpenMP threads are pinned to one. Run it from outside the checkouts (``cd /tmp``) so
that ``PYTHONPATH`` alone picks the package.

1. ``fly()`` of one standard climb (5,000 ft -> FL350, 290 KCAS / M 0.77, 30 t), best of
   ``REPEATS`` per process and of the rounds;
2. ``fly()`` of the CYUL-KDCA flight along ``cyul_kdca_arrival`` gate to gate, the same
   way, and within its best run the time of the approach (``approach_backward``: the
   ``approach_decel`` and ``final`` segments, flown with flaps and gear) and of the
   Newton solves of the trims with a configuration (``perfbox.trim.assembly._newton``
   with ``inputs.config`` set), both measured by wrapping those functions;
3. with ``--compile``: a first ``trim_climb`` in a fresh process with an empty numba
   cache (``NUMBA_CACHE_DIR``), which compiles the trim kernel and the table lookups, and
   the first whole flight after it.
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

REPEATS = 7
ROOT = Path(__file__).resolve().parents[1]


def _timed(module: object, name: str, totals: dict[str, float], key: str,
           only: object = None) -> None:
    """Wrap ``module.name`` so that its calls add their time to ``totals[key]`` (those
    for which ``only(*args)`` is true, when given)."""
    func = getattr(module, name)

    def wrapper(*args: object, **kwargs: object) -> object:
        start = time.perf_counter()
        try:
            return func(*args, **kwargs)
        finally:
            if only is None or only(*args):
                totals[key] += time.perf_counter() - start

    setattr(module, name, wrapper)


def measure() -> dict[str, float]:
    """Best times [s] of the climb and the whole flight, and the approach's share."""
    import perfbox
    from perfbox.flight import tod, vnavpath
    from perfbox.flight.route import builtin_route
    from perfbox.trim import assembly

    totals = {"approach": 0.0, "configured": 0.0}
    for module in (tod, vnavpath):
        _timed(module, "approach_backward", totals, "approach")
    _timed(assembly, "_newton", totals, "configured",
           only=lambda problem, *_: problem.s.config is not None)
    ac = perfbox.load_aircraft("crj700")
    climb = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
    route = builtin_route("cyul_kdca_arrival")
    out = {"climb": float("inf"), "whole": float("inf")}
    perfbox.fly(ac, climb, mass_kg=30000.0, route=route)  # warm up
    for _ in range(REPEATS):
        start = time.perf_counter()
        perfbox.fly(ac, climb, mass_kg=30000.0)
        out["climb"] = min(out["climb"], time.perf_counter() - start)
    for _ in range(REPEATS):
        totals.update(approach=0.0, configured=0.0)
        start = time.perf_counter()
        perfbox.fly(ac, climb, mass_kg=30000.0, route=route)
        elapsed = time.perf_counter() - start
        if elapsed < out["whole"]:
            out.update(whole=elapsed, approach=totals["approach"],
                       configured=totals["configured"])
    out["kernel"] = perfbox.set_kernel(None) == "numba"
    return out


def first_compile() -> dict[str, float]:
    """The first trim_climb and the first whole flight of a fresh process [s]."""
    start = time.perf_counter()
    import perfbox
    from perfbox.flight.route import builtin_route

    ac = perfbox.load_aircraft("crj700")
    loaded = time.perf_counter()
    perfbox.trim_climb(ac, altitude_ft=10000.0, cas_kt=250.0, mass_kg=30000.0)
    climbed = time.perf_counter()
    profile = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
    perfbox.fly(ac, profile, mass_kg=30000.0, route=builtin_route("cyul_kdca_arrival"))
    flown = time.perf_counter()
    return {"import": loaded - start, "first_trim": climbed - loaded,
            "first_flight": flown - climbed}


def _run(tree: Path, what: str, env: dict[str, str] | None = None) -> dict[str, float]:
    done = subprocess.run([sys.executable, __file__, f"--{what}-json"], capture_output=True,
                          text=True, check=True, cwd=tempfile.gettempdir(),
                          env={**os.environ, **(env or {}), "PYTHONPATH": str(tree)})
    return json.loads(done.stdout.strip().splitlines()[-1])


def _best(old: dict[str, float] | None, new: dict[str, float], key: str) -> dict[str, float]:
    return new if old is None or new[key] < old[key] else old


def main() -> None:
    if "--measure-json" in sys.argv:
        print(json.dumps(measure()))
        return
    if "--compile-json" in sys.argv:
        print(json.dumps(first_compile()))
        return
    parser = argparse.ArgumentParser()
    parser.add_argument("--against", type=Path)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--compile", action="store_true")
    args = parser.parse_args()
    trees = [ROOT] + ([args.against.resolve()] if args.against else [])
    flights: dict[Path, dict[str, float]] = {}
    climbs: dict[Path, float] = {}
    compiles: dict[Path, dict[str, float]] = {}
    for _ in range(args.rounds):
        for tree in trees:
            m = _run(tree, "measure")
            flights[tree] = _best(flights.get(tree), m, "whole")
            climbs[tree] = min(climbs.get(tree, m["climb"]), m["climb"])
            if args.compile:
                with tempfile.TemporaryDirectory() as cache:
                    c = _run(tree, "compile", {"NUMBA_CACHE_DIR": cache})
                compiles[tree] = _best(compiles.get(tree), c, "first_trim")
    for tree in trees:
        f = flights[tree]
        print(f"{tree} (compiled kernels: {bool(f['kernel'])})")
        print(f"    one standard climb, fly():   {climbs[tree] * 1e3:7.1f} ms")
        print(f"    CYUL-KDCA gate to gate:      {f['whole'] * 1e3:7.1f} ms = "
              f"{f['whole'] / climbs[tree]:.2f}x the climb")
        print(f"      of which the approach:     {f['approach'] * 1e3:7.1f} ms "
              f"(Newton solves of the configured trims {f['configured'] * 1e3:.1f} ms)")
        if tree in compiles:
            c = compiles[tree]
            print(f"    first trim_climb, empty numba cache: {c['first_trim']:.1f} s, "
                  f"then the first whole flight {c['first_flight']:.1f} s")
    if len(trees) == 2:
        mine, theirs = (flights[t]["whole"] for t in trees)
        print(f"whole flight: {theirs / mine:.2f}x faster in {trees[0]}; climb "
              f"{climbs[trees[1]] / climbs[trees[0]]:.2f}x")


if __name__ == "__main__":
    main()
