"""Cost of per-step twist optimisation: a climb with each strategy against fixed.

Run with ``python benchmarks/bench_strategy.py``. The same standard climb
(5,000 ft to FL350, 290 KCAS / M 0.77, 30 t) is flown with every strategy,
one flight at a time and as a batch of 200 scenarios, interleaved so that the
machine's load affects all alike; the ratio to ``fixed`` is printed. Then
``min_time`` with a twist actuator rate limit (``--rates``, deg/s) against the
same strategy without one, alike: the cost of following the schedule.
"""

from __future__ import annotations

import argparse
import os
import time

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import perfbox  # noqa: E402

STRATEGIES = ("fixed", "min_time", "max_distance", "min_fuel", "min_cost")
REPEATS = 5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", type=float, nargs="*", default=[1.0, 0.1, 0.01],
                        help="twist actuator rates to time min_time with [deg/s]")
    args = parser.parse_args()
    ac = perfbox.load_aircraft("crj700")
    profile = perfbox.FlightProfile(cas2_kt=290.0, mach=0.77, cruise_alt_ft=35000.0)
    rng = np.random.default_rng(2)
    n = 200
    frame = pd.DataFrame({"cas2_kt": rng.uniform(260.0, 320.0, n),
                          "cruise_alt_ft": rng.uniform(30000.0, 35000.0, n),
                          "mach": rng.uniform(0.72, 0.78, n),
                          "mass_kg": rng.uniform(28000.0, 33000.0, n)})
    single = {s: [] for s in STRATEGIES}
    batch = {s: [] for s in STRATEGIES}
    for s in STRATEGIES:  # warm-up
        perfbox.fly(ac, profile, mass_kg=30000.0, strategy=s)
    for _ in range(REPEATS):
        for s in STRATEGIES:
            t0 = time.perf_counter()
            perfbox.fly(ac, profile, mass_kg=30000.0, strategy=s)
            single[s].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            perfbox.fly_batch(ac, frame.assign(strategy=s))
            batch[s].append(time.perf_counter() - t0)
    base_single, base_batch = min(single["fixed"]), min(batch["fixed"])
    print(f"{'strategy':14s} {'one climb [ms]':>15s} {'ratio':>6s} {'200 climbs [s]':>15s} "
          f"{'ratio':>6s}")
    for s in STRATEGIES:
        print(f"{s:14s} {min(single[s]) * 1e3:15.1f} {min(single[s]) / base_single:6.2f} "
              f"{min(batch[s]):15.3f} {min(batch[s]) / base_batch:6.2f}")
    rate_limits(ac, profile, frame, args.rates)


def rate_limits(ac, profile, frame, rates) -> None:
    """min_time with each twist actuator rate against min_time without a limit."""
    cases = [np.inf, *rates]
    single = {r: [] for r in cases}
    batch = {r: [] for r in cases}
    results = {}
    for r in cases:  # warm-up
        results[r] = perfbox.fly(ac, profile, mass_kg=30000.0, strategy="min_time",
                                 twist_rate_deg_per_s=r).summary
    for _ in range(REPEATS):
        for r in cases:
            t0 = time.perf_counter()
            perfbox.fly(ac, profile, mass_kg=30000.0, strategy="min_time",
                        twist_rate_deg_per_s=r)
            single[r].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            perfbox.fly_batch(ac, frame.assign(strategy="min_time", twist_rate_deg_per_s=r))
            batch[r].append(time.perf_counter() - t0)
    base_single, base_batch = min(single[np.inf]), min(batch[np.inf])
    print(f"\n{'min_time, rate':14s} {'one climb [ms]':>15s} {'ratio':>6s} "
          f"{'200 climbs [s]':>15s} {'ratio':>6s} {'climb time [s]':>15s} {'on limit [s]':>13s}")
    for r in cases:
        held = results[r].get("twist_limited_time_s", 0.0)
        label = "no limit" if not np.isfinite(r) else f"{r:g} deg/s"
        print(f"{label:14s} {min(single[r]) * 1e3:15.1f} {min(single[r]) / base_single:6.2f} "
              f"{min(batch[r]):15.3f} {min(batch[r]) / base_batch:6.2f} "
              f"{results[r]['time_s']:15.1f} {held:13.1f}")


if __name__ == "__main__":
    main()
