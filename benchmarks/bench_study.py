"""The shipped studies end to end as whole processes, and their figures, side by side.

Run with ``python benchmarks/bench_study.py`` (this checkout), or with ``--against DIR``
to measure another checkout (a worktree or an export of an earlier commit) in the same
run: every case is a fresh interpreter with ``PYTHONPATH`` set to the tree it measures,
the two trees alternate case by case, and each figure is the best of ``--repeats``
runs (3 by default), so that the load of a shared machine falls on both alike.
BLAS/OpenMP threads are pinned to one. Cases, per study:

1. ``perfbox study run STUDY --out DIR --quiet --force``: everything (start-up,
   imports, flying, statistics, figures and every file), with the default workers
   (the machine's cores) and with ``--workers 1``;
2. the figures alone: the same command on the complete ``DIR`` after deleting its
   figures (``figures.json`` and the PNGs), so nothing is flown and every figure is
   made and drawn again (again with the default workers and with ``--workers 1``);
3. the same command on the complete ``DIR`` as it is (a resume: nothing to draw);
4. ``python -c "import perfbox.cli.study, perfbox.studies.run"``: the imports alone.

``--studies a,b`` picks the studies (default: the three of the issue's table and the
Monte Carlo study cut to ``--mc-scenarios``, 300 by default); ``--quick`` runs one
repeat and only ``winglet_climb_50`` and ``climb_cruise_900km``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
STUDIES = ("winglet_climb_50", "climb_cruise_900km", "cruise_grid", "winglet_climb_mc")
THREADS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _env(tree: Path) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    env.update(dict.fromkeys(THREADS, "1"))
    return env


def _wall(command: Sequence[str], tree: Path) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, env=_env(tree), cwd=tree)
    return time.perf_counter() - start


def _study_command(study: str, out: Path, *extra: str, scenarios: int | None) -> list[str]:
    command = [sys.executable, "-m", "perfbox", "study", "run", study, "--out", str(out),
               "--quiet", *extra]
    if scenarios is not None:
        command += ["--scenarios", str(scenarios)]
    return command


def _forget_figures(out: Path) -> None:
    for path in [out / "figures.json", *out.glob("*.png")]:
        path.unlink(missing_ok=True)


def cases(study: str, out: Path, scenarios: int | None) -> dict[str, tuple]:
    """Case name -> (command, preparation of the directory before the run)."""
    run = lambda *extra: _study_command(study, out, *extra, scenarios=scenarios)  # noqa: E731
    return {
        "run, default workers": (run("--force"), None),
        "run, --workers 1": (run("--force", "--workers", "1"), None),
        "figures again, default workers": (run(), _forget_figures),
        "figures again, --workers 1": (run("--workers", "1"), _forget_figures),
        "resume, nothing to draw": (run(), None),
    }


def measure(trees: dict[str, Path], studies: Sequence[str], repeats: int,
            mc_scenarios: int) -> dict[tuple[str, str, str], float]:
    """Best wall time [s] per (study, case, tree label)."""
    best: dict[tuple[str, str, str], float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        imports = [sys.executable, "-c", "import perfbox.cli.study, perfbox.studies.run"]
        for _ in range(repeats):
            for label, tree in trees.items():
                key = ("(imports)", "import perfbox.cli.study, perfbox.studies.run", label)
                best[key] = min(best.get(key, float("inf")), _wall(imports, tree))
        for study in studies:
            scenarios = mc_scenarios if study == "winglet_climb_mc" else None
            for label, tree in trees.items():  # every directory complete before timing
                out = Path(tmp) / label / study
                subprocess.run(_study_command(study, out, "--force", scenarios=scenarios),
                               check=True, env=_env(tree), cwd=tree)
            for _ in range(repeats):
                for label, tree in trees.items():
                    out = Path(tmp) / label / study
                    for case, (command, prepare) in cases(study, out, scenarios).items():
                        if prepare is not None:
                            prepare(out)
                        key = (study, case, label)
                        best[key] = min(best.get(key, float("inf")), _wall(command, tree))
            for label in trees:
                shutil.rmtree(Path(tmp) / label / study, ignore_errors=True)
    return best


def report(best: dict[tuple[str, str, str], float], labels: Sequence[str],
           mc_scenarios: int) -> None:
    head = f"{'study':24s} {'case':36s}" + "".join(f"{label:>12s}" for label in labels)
    if len(labels) == 2:
        head += f"{'speed-up':>10s}"
    print(head)
    for study, case in dict.fromkeys((s, c) for s, c, _ in best):
        times = [best[(study, case, label)] for label in labels]
        name = f"{study} ({mc_scenarios})" if study == "winglet_climb_mc" else study
        line = f"{name:24s} {case:36s}" + "".join(f"{t:11.2f}s" for t in times)
        if len(times) == 2:
            line += f"{times[0] / times[1]:9.2f}x"
        print(line)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--against", type=Path, metavar="DIR",
                        help="another perfbox checkout, measured first, side by side")
    parser.add_argument("--studies", help="comma-separated shipped study names")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--mc-scenarios", type=int, default=300)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    studies = (args.studies.split(",") if args.studies
               else STUDIES[:2] if args.quick else STUDIES)
    repeats = 1 if args.quick else args.repeats
    trees = {"this": HERE}
    if args.against is not None:
        trees = {"against": args.against.resolve(), "this": HERE}
    print(f"{os.cpu_count()} cores; best of {repeats}; trees: "
          + ", ".join(f"{k} = {v}" for k, v in trees.items()))
    best = measure(trees, studies, repeats, args.mc_scenarios)
    report(best, list(trees), args.mc_scenarios)


if __name__ == "__main__":
    main()
