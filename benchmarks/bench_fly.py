"""Flight throughput against the trajectory-engine targets, measured side by side in one run.

Run with ``python benchmarks/bench_fly.py`` (``--quick`` for 2,000-scenario
batches and 10^5 trim points instead of 10,000 and 10^6; ``--against DIR`` to
measure another checkout first, in a subprocess with ``PYTHONPATH=DIR``, and
print both side by side with the speed-up; the two alternate ``--rounds`` times,
2 by default, and the best of each is shown; ``--no-studies`` leaves out the
whole-process study runs). BLAS/OpenMP
threads are pinned to one before numpy loads. Every figure is the best of
several repeats (wall time; the batches and whole processes are run once or
twice). Cases:

1. one standard climb (5,000 ft -> FL350, 290 KCAS / M 0.77, 30 t), ``fly()``,
   trapezoidal (the default) and Euler;
2. the same climb + cruise to 900 km, ``fly()``;
3. ``min_time`` against ``fixed``, one climb, as a ratio;
4. ``fly_batch`` of climbs drawn like the winglet study (260-320 KCAS,
   FL300-350, M 0.72-0.78, 28-33 t), ``fixed`` and ``min_time``;
5. ``trim_climb`` of 10^4 and 10^6 points, and its peak traced memory
   (tracemalloc, measured in a separate call);
6. whole processes: ``perfbox study run`` of the shipped studies
   ``winglet_climb_50``, ``climb_cruise_900km`` and ``cruise_grid``
   (``--quiet --force`` into a temporary directory);
7. peers, where they are installed: pyBADA's BADA3 climb and OpenAP's
   kinematic climb, timed in their own environment, never a perfbox
   dependency. Make it once with::

       python -m venv /tmp/peers && /tmp/peers/bin/pip install pybada openap

   (or point ``PERFBOX_PEERS_PYTHON`` at another interpreter); without it the
   row says "not installed".
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

if "--json" not in sys.argv:  # this checkout (the other one comes by PYTHONPATH)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from draws import climbs  # noqa: E402  (benchmarks/draws.py)

import perfbox  # noqa: E402
from perfbox.resources import data_dir  # noqa: E402

REPEATS = 7
STUDIES = ("winglet_climb_50", "climb_cruise_900km", "cruise_grid")
PEERS_PYTHON = os.environ.get("PERFBOX_PEERS_PYTHON", "/tmp/peers/bin/python")

PEER_SCRIPT = r"""
import json, time
out = {}
def best(f, n=5):
    f(); ts = []
    for _ in range(n):
        t0 = time.perf_counter(); f(); ts.append(time.perf_counter() - t0)
    return min(ts)
try:
    from openap import FlightGenerator
    for ac in ("e190", "a320"):
        try:
            gen = FlightGenerator(ac=ac)
            break
        except Exception:
            continue
    out["openap"] = (best(lambda: gen.climb(dt=10, random=False)),
                     f"FlightGenerator('{ac}').climb(dt=10)")
except Exception as exc:
    out["openap"] = (None, f"{type(exc).__name__}: {exc}")
try:
    from pyBADA import atmosphere as atm, conversions as conv
    from pyBADA import trajectorySegments as ts
    from pyBADA.bada3 import Bada3Aircraft
    ac = Bada3Aircraft(badaVersion="DUMMY", acName="J2M")  # the shipped dummy twin jet
    cross = conv.m2ft(atm.crossOver(cas=conv.kt2ms(290.0), Mach=0.77))

    def climb():
        # the standard climb chain: 250 KCAS to FL100, 290 KCAS to the crossover, M 0.77 to
        # FL350, each a constant-speed climb at the climb rating
        m = ac.MREF
        for kind, v, h0, h1 in (("CAS", 250.0, 5000.0, 10000.0), ("CAS", 290.0, 10000.0, cross),
                                ("M", 0.77, cross, 35000.0)):
            seg = ts.constantSpeedRating(AC=ac, speedType=kind, v=v, Hp_init=h0, Hp_final=h1,
                                         m_init=m, deltaTemp=0)
            m = seg["mass"].iloc[-1]
        return m
    out["pybada"] = (best(climb), "BADA3 DUMMY J2M, trajectorySegments.constantSpeedRating x 3")
except Exception as exc:
    out["pybada"] = (None, f"{type(exc).__name__}: {exc}")
print(json.dumps(out))
"""


def best(func, repeats: int = REPEATS) -> float:
    func()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


def trim_points(n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    return rng.uniform(10000.0, 35000.0, n), rng.uniform(28000.0, 33000.0, n)


def study_time(name: str) -> float:
    study = data_dir("studies") / f"{name}.toml"
    with tempfile.TemporaryDirectory() as out:
        command = [sys.executable, "-m", "perfbox", "study", "run", str(study), "--out",
                   str(Path(out) / "run"), "--quiet", "--force"]
        start = time.perf_counter()
        subprocess.run(command, check=True, env={**os.environ, "PYTHONPATH": str(
            Path(perfbox.__file__).resolve().parents[1])})
        return time.perf_counter() - start


def peers() -> dict[str, tuple[float | None, str]]:
    if not Path(PEERS_PYTHON).exists():
        return {"pybada": (None, "not installed"), "openap": (None, "not installed")}
    import json

    done = subprocess.run([PEERS_PYTHON, "-c", PEER_SCRIPT], capture_output=True, text=True,
                          timeout=600)
    if done.returncode:
        return {k: (None, done.stderr.strip().splitlines()[-1]) for k in ("pybada", "openap")}
    return {k: tuple(v) for k, v in json.loads(done.stdout.strip().splitlines()[-1]).items()}


def measure(quick: bool, studies: bool = True) -> list[tuple[str, float, str, str, str]]:
    """Every case: (case, value, unit, detail, target); rates in /s, times in s."""
    n_batch = 2_000 if quick else 10_000
    n_trim = 100_000 if quick else 1_000_000
    ac = perfbox.load_aircraft("crj700")
    climb = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
    flight = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0,
                                   total_distance_km=900.0)
    rows: list[tuple[str, float, str, str, str]] = []

    def fly(profile, **kw):
        return lambda: perfbox.fly(ac, profile, mass_kg=30000.0, **kw)

    t_trap = best(fly(climb))
    t_euler = best(fly(climb, integrator="euler"))
    t_900 = best(fly(flight))
    t_min = best(fly(climb, strategy="min_time"))
    nodes = len(perfbox.fly(ac, climb, mass_kg=30000.0).history)
    rows.append((f"one standard climb, fly(), trapezoidal ({nodes} nodes)", t_trap, "ms", "",
                 "<= 5 ms"))
    rows.append(("one standard climb, fly(), Euler", t_euler, "ms", "", ""))
    rows.append(("climb + 900 km cruise, fly()", t_900, "ms", "", "<= 8 ms"))
    rows.append(("one standard climb, fly(), min_time", t_min, "ms", "", ""))
    rows.append(("min_time against fixed, one climb", t_min / t_trap, "x", "", "<= 2x"))

    frame = climbs(n_batch)
    for strategy, target in (("fixed", ">= 50,000 /s"), ("min_time", ">= 20,000 /s")):
        elapsed = best(lambda s=strategy: perfbox.fly_batch(ac, frame, strategy=s), repeats=1)
        ok = (perfbox.fly_batch(ac, frame.iloc[:200], strategy=strategy)["status"] == "ok").mean()
        rows.append((f"fly_batch, {n_batch:,} climbs, {strategy}", n_batch / elapsed, "/s",
                     f"{elapsed:.2f} s; ok {ok:.0%} of 200", target))

    for n in (10_000, n_trim):
        h, m = trim_points(n)

        def trim(h=h, m=m):
            return perfbox.trim_climb(ac, altitude_ft=h, cas_kt=280.0, mass_kg=m)

        elapsed = best(trim, repeats=5 if n <= 10_000 else 1)
        tracemalloc.start()
        trim()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        rows.append((f"trim_climb, {n:,} points", n / elapsed, "/s",
                     f"peak {peak / 1e6:,.0f} MB", ">= 1,000,000 /s, bounded"))

    if studies:
        for name in STUDIES:
            target = "<= 1.5 s" if name == "winglet_climb_50" else "<= 2 s"
            rows.append((f"perfbox study run {name} (whole process)", study_time(name), "s",
                         "", target))
    return rows


def _better(old: float | None, new: float, unit: str) -> float:
    """The better of two measurements: the larger rate, else the shorter time (or ratio)."""
    if old is None:
        return new
    return max(old, new) if unit == "/s" else min(old, new)


def _show(value: float, unit: str) -> str:
    if unit == "ms":
        return f"{value * 1e3:.1f} ms"
    if unit == "/s":
        return f"{value:,.0f} /s"
    if unit == "x":
        return f"{value:.2f}x"
    return f"{value:.2f} s"


def main() -> None:
    quick = "--quick" in sys.argv
    if "--json" in sys.argv:  # the other checkout's figures, for --against
        import json

        print(json.dumps(measure(quick, studies="--no-studies" not in sys.argv)))
        return
    against = None
    if "--against" in sys.argv:
        against = Path(sys.argv[sys.argv.index("--against") + 1]).resolve()
    rounds = int(sys.argv[sys.argv.index("--rounds") + 1]) if "--rounds" in sys.argv else 2
    theirs: dict[str, float] = {}
    rows: list[tuple[str, float, str, str, str]] = []
    for _ in range(rounds if against is not None else 1):
        # alternate the two checkouts, so that the machine's load affects both alike
        if against is not None:
            import json

            done = subprocess.run(
                [sys.executable, __file__, "--json", *(["--quick"] if quick else []),
                 *(["--no-studies"] if "--no-studies" in sys.argv else [])],
                capture_output=True, text=True, check=True,
                env={**os.environ, "PYTHONPATH": str(against)})
            for r in json.loads(done.stdout.strip().splitlines()[-1]):
                theirs[r[0]] = _better(theirs.get(r[0]), r[1], r[2])
        fresh = measure(quick, studies="--no-studies" not in sys.argv)
        rows = fresh if not rows else [
            (c, _better(old[1], v, u), u, d, t)
            for old, (c, v, u, d, t) in zip(rows, fresh, strict=True)]
    t_trap = rows[0][1]
    table: list[tuple[str, ...]] = []
    for case, value, unit, detail, target in rows:
        shown = _show(value, unit) + (f" ({detail})" if detail else "")
        if against is not None:
            old = theirs.get(case)
            before = "-" if old is None else _show(old, unit)
            gain = "-" if old is None else (f"{old / value:.2f}x" if unit in ("ms", "s")
                                            else f"{value / old:.2f}x")
            if unit == "x":
                gain = ""
            table.append((case, before, shown, gain, target))
        else:
            table.append((case, shown, target))
    for name, (seconds, what) in peers().items():
        label = {"pybada": "pyBADA climb", "openap": "OpenAP climb"}[name]
        value = f"{seconds * 1e3:.1f} ms ({what})" if seconds is not None else what
        row = (label, value, f"perfbox climb: {t_trap * 1e3:.1f} ms")
        table.append((row[0], "", row[1], "", row[2]) if against is not None else row)
    head = (("case", f"before ({against})", "now", "speed-up", "target") if against is not None
            else ("case", "measured", "target"))
    widths = [max(len(r[k]) for r in (head, *table)) for k in range(len(head))]
    for r in (head, *table):
        print("  ".join(f"{c:{w}s}" for c, w in zip(r, widths, strict=True)).rstrip())


if __name__ == "__main__":
    main()
