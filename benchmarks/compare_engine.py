"""Results of this checkout against another one, over a varied scenario set.

Run with ``python benchmarks/compare_engine.py --against /path/to/other/checkout``
(for example a worktree of the main branch). The same scenarios are flown by
both (the other checkout in a subprocess with its own ``PYTHONPATH``) and every
numeric summary column is compared; the largest relative difference
``|a - b| / max(|b|, 1)`` per case is printed, and the script exits with 1 when
any exceeds ``--rtol`` (1e-9 by default) or a status differs.

The set: climbs and climb + cruise flights over the study ranges, with ΔISA,
CG, tail wind and its gradient, crosswind, a step climb, a dV/dt acceleration,
a cruise below the crossover, a ceiling, every strategy and both integrators,
and a route with a wind model that needs the course; whole flights that descend
to a destination (idle, a descending deceleration, the strategies, the
CYUL-KDCA arrival, VNAV constraints).
"""

from __future__ import annotations

import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import pickle  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def scenarios(n: int = 40, seed: int = 11) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    frame = pd.DataFrame({
        "cas2_kt": rng.uniform(260.0, 320.0, n),
        "mach": rng.uniform(0.72, 0.78, n),
        "cruise_alt_ft": rng.choice([28000.0, 31000.0, 33000.0, 35000.0, 37000.0], n),
        "mass_kg": rng.uniform(26000.0, 34000.0, n),
        "isa_dev_K": rng.normal(0.0, 6.0, n).clip(-15, 15),
        "cg_pct_mac": rng.uniform(15.0, 30.0, n),
        "wind_tail_kt": rng.normal(0.0, 20.0, n),
        "wind_gradient_kt_per_ft": rng.normal(0.0, 5e-4, n),
        "wind_cross_kt": rng.uniform(0.0, 15.0, n),
        "total_distance_km": np.where(rng.random(n) < 0.5, 900.0, np.nan),
    })
    frame.loc[3, "cruise_alt_ft"] = 24000.0  # a cruise below the crossover: level accel
    frame.loc[5, "mass_kg"] = 37000.0  # heavy and high: a ceiling
    frame.loc[5, "cruise_alt_ft"] = 41000.0
    frame["accel_dvdt_kt_per_s"] = np.nan
    frame.loc[7, "accel_dvdt_kt_per_s"] = 0.8
    return frame


def flights() -> dict[str, pd.DataFrame]:
    import perfbox
    from perfbox.flight.route import Route
    from perfbox.flight.wind import WindTable, WindVector

    ac = perfbox.load_aircraft("crj700")
    base = scenarios()
    out: dict[str, pd.DataFrame] = {}
    for strategy in ("fixed", "min_time", "max_distance", "min_fuel", "min_cost"):
        frame = base.assign(cost_index_kg_min=10.0) if strategy == "min_cost" else base
        out[strategy] = perfbox.fly_batch(ac, frame, strategy=strategy)
    out["euler"] = perfbox.fly_batch(ac, base, integrator="euler")
    mixed = ("fixed", "min_time", "max_distance", "min_fuel", "min_cost")
    out["mixed"] = perfbox.fly_batch(ac, base.assign(
        strategy=[mixed[i % 5] for i in range(len(base))], cost_index_kg_min=10.0))
    steps = base.iloc[:6].assign(total_distance_km=900.0,
                                 step_climbs=[((400.0, 37000.0),)] * 6)
    out["step_climb"] = perfbox.fly_batch(ac, steps)
    route = Route(["A", "B", "C"], [45.47, 44.0, 42.5], [-73.74, -75.5, -76.0], name="abc")
    calm = base.iloc[:8].drop(columns=["total_distance_km", "wind_tail_kt",
                                       "wind_gradient_kt_per_ft", "wind_cross_kt"])
    vector = WindVector(altitude_ft=(0.0, 20000.0, 40000.0), direction_deg=(250.0, 270.0, 280.0),
                        speed_kt=(10.0, 50.0, 80.0))
    out["route_vector"], out["waypoints_vec"] = perfbox.fly_batch(ac, calm, route=route,
                                                                  wind=vector, waypoints=True)
    table = WindTable(altitude_ft=(0.0, 40000.0), tail_kt=(-5.0, 30.0), cross_kt=(0.0, 10.0))
    out["route_table"], out["waypoints_tab"] = perfbox.fly_batch(ac, calm, route=route,
                                                                 wind=table, waypoints=True)
    # waypoints inside the cruise and the climb, on and off the nodes
    route2 = Route(["A", "B", "C", "D"], [45.47, 45.0, 44.0, 42.5], [-73.74, -74.3, -75.5, -76.0],
                   name="abcd")
    out["route_linear"], out["waypoints_lin"] = perfbox.fly_batch(ac, base.iloc[:8].drop(
        columns=["total_distance_km"]), route=route2, waypoints=True)
    out.update(descents(ac, base))
    return out


ARRIVAL = """ident,lat,lon,alt_constraint,speed_kt,elevation_ft
CYUL,N45°27.80,W73°45.90,,,
SLK,N44°23.07,W74°12.27,,,
RKA,N42°27.48,W75°14.35,,,
LVZ,N41°16.37,W75°41.37,,,
TESTA,39.45,-76.55,{constraint},{speed},
KDCA,N38°51.13,W77°02.26,,,15
"""


def descents(ac: object, base: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """Whole flights: descents to a destination (idle, a descending deceleration, the
    strategies), the CYUL-KDCA arrival, and routes with VNAV constraints on its last leg."""
    import perfbox
    from perfbox.flight.route import Route, builtin_route

    out: dict[str, pd.DataFrame] = {}
    mixed = ("fixed", "min_time", "max_distance", "min_fuel", "min_cost")
    elevation = np.array([0.0, 300.0, 1000.0])[np.arange(len(base)) % 3]
    flights = base.drop(index=5).assign(total_distance_km=900.0,
                                        destination_elevation_ft=elevation[:len(base) - 1])
    out["descent"] = perfbox.fly_batch(ac, flights)
    out["descent_mix"] = perfbox.fly_batch(ac, flights.iloc[:15].assign(
        strategy=[mixed[i % 5] for i in range(15)], cost_index_kg_min=10.0))
    out["descent_vs"] = perfbox.fly_batch(ac, flights.iloc[:8].assign(
        cruise_alt_ft=27000.0, descent_cas_kt=300.0, descent_decel_vs_fpm=-1000.0))
    calm = base.drop(index=5).iloc[:6].drop(columns=["total_distance_km", "wind_tail_kt",
                                       "wind_gradient_kt_per_ft", "wind_cross_kt"])
    out["kdca"] = perfbox.fly_batch(ac, calm, route=builtin_route("cyul_kdca_arrival"))
    with tempfile.TemporaryDirectory() as tmp:
        for name, constraint, speed in (("vnav_below", "below 9000", "240"),
                                        ("vnav_above", "above 11000", "")):
            path = Path(tmp) / f"{name}.csv"
            path.write_text(ARRIVAL.format(constraint=constraint, speed=speed),
                            encoding="utf-8")
            out[name] = perfbox.fly_batch(ac, calm, route=Route.from_csv(path))
    return out


def compare(mine: dict[str, pd.DataFrame], theirs: dict[str, pd.DataFrame]) -> float:
    worst = 0.0
    for case, a in mine.items():
        if case not in theirs:
            print(f"{case:14s} only here")
            continue
        b = theirs[case]
        same_status = ("status" not in a or
                       bool((a["status"].to_numpy() == b["status"].to_numpy()).all()))
        numeric = [c for c in a.columns if c in b.columns and a[c].dtype.kind == "f"]
        x, y = a[numeric].to_numpy(float), b[numeric].to_numpy(float)
        both = np.isfinite(x) & np.isfinite(y)
        nan_same = bool((np.isfinite(x) == np.isfinite(y)).all())
        rel = np.abs(x - y)[both] / np.maximum(np.abs(y[both]), 1.0)
        top = float(rel.max(initial=0.0))
        j = np.unravel_index(np.argmax(np.where(both, np.abs(x - y) / np.maximum(
            np.abs(y), 1.0), 0.0)), x.shape)
        worst = max(worst, top, 0.0 if same_status and nan_same else np.inf)
        ok = int((a["status"] == "ok").sum()) if "status" in a else len(a)
        print(f"{case:14s} runs {len(a):3d}  ok {ok:3d}  "
              f"status same {same_status}  NaN same {nan_same}  max rel diff {top:.2e}"
              f"  ({numeric[j[1]]})")
    return worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, help="the other checkout")
    parser.add_argument("--rtol", type=float, default=1e-9)
    parser.add_argument("--dump", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.dump is not None:
        args.dump.write_bytes(pickle.dumps(flights()))
        return
    if args.against is None:
        parser.error("--against is required")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout
    with tempfile.TemporaryDirectory() as tmp:
        dump = Path(tmp) / "theirs.pkl"
        subprocess.run([sys.executable, __file__, "--dump", str(dump)], check=True,
                       env={**os.environ, "PYTHONPATH": str(args.against.resolve())})
        theirs = pickle.loads(dump.read_bytes())
    worst = compare(flights(), theirs)
    print(f"largest relative difference {worst:.2e} (tolerance {args.rtol:g})")
    sys.exit(0 if worst <= args.rtol else 1)


if __name__ == "__main__":
    main()
