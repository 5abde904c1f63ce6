"""The compiled kernels' threads (:func:`perfbox.compiled.set_threads`): a large
call split into parts solved in threads gives the one-thread results bit for bit (every
point is solved on its own), and leaves no thread behind."""

from __future__ import annotations

import threading

import numpy as np
import pandas as pd
import pytest

import perfbox
from perfbox import compiled
from perfbox.errors import PerfboxError
from perfbox.studies.execution import WORKER_THREADS


@pytest.fixture
def threads_choice(monkeypatch):
    """Undo a test's ``set_threads`` (the choice is process-wide)."""
    monkeypatch.setattr(compiled, "_threads", compiled._threads)
    monkeypatch.delenv(compiled.THREADS_ENVIRONMENT, raising=False)


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "two", "0"])
def test_a_thread_count_is_a_whole_number_of_at_least_one(threads_choice, bad) -> None:
    with pytest.raises(PerfboxError, match="at least 1"):
        perfbox.set_threads(bad)


def test_the_choice_the_environment_and_the_cores(threads_choice, monkeypatch) -> None:
    assert perfbox.set_threads(3) == compiled.threads() == 3
    assert perfbox.set_threads(np.int64(2)) == 2  # any integer
    assert perfbox.set_threads(3) == 3
    monkeypatch.setenv(compiled.THREADS_ENVIRONMENT, "5")
    assert compiled.threads() == 3  # set_threads wins
    assert perfbox.set_threads(None) == 5
    monkeypatch.setenv(compiled.THREADS_ENVIRONMENT, "many")
    with pytest.raises(PerfboxError, match="PERFBOX_THREADS"):
        compiled.threads()
    monkeypatch.delenv(compiled.THREADS_ENVIRONMENT)
    assert compiled.threads() >= 1
    # the study's pool workers start with one (the pool takes the cores)
    assert compiled.THREADS_ENVIRONMENT in WORKER_THREADS


@pytest.mark.parametrize(("threads", "n", "parts"), [(1, 10**6, 1), (2, 3999, 1),
                                                     (2, 4000, 2), (3, 7000, 3),
                                                     (8, 9000, 4)])
def test_the_parts_cover_the_points_in_order(threads_choice, threads, n, parts) -> None:
    perfbox.set_threads(threads)
    found = compiled.split(n)
    assert len(found) == parts
    assert found[0][0] == 0 and found[-1][1] == n
    assert all(a[1] == b[0] for a, b in zip(found[:-1], found[1:], strict=True))
    if parts > 1:
        assert min(b - a for a, b in found) >= compiled.MIN_POINTS_PER_THREAD


def test_a_failing_part_raises_and_no_thread_is_left(threads_choice) -> None:
    perfbox.set_threads(4)
    before = threading.active_count()

    def solve(a: int, b: int) -> int:
        if a > 0:
            raise ValueError(f"part {a}")
        return b - a

    with pytest.raises(ValueError, match="part"):
        compiled.run_split(solve, 4 * compiled.MIN_POINTS_PER_THREAD)
    assert compiled.run_split(lambda a, b: (a, b), 10) == [(0, 10)]
    assert threading.active_count() == before


@pytest.mark.parametrize("strategy", ["fixed", "min_time", "max_distance"])
def test_a_batch_flown_in_threads_is_the_one_thread_batch(threads_choice, monkeypatch,
                                                           strategy) -> None:
    # parts of 50 nodes: every sweep's trims and twist searches of 24 climbs with a
    # cruise are split (in 2 and 3 threads), the results identical to one thread's
    monkeypatch.setattr(compiled, "MIN_POINTS_PER_THREAD", 50)
    ac = perfbox.load_aircraft("crj700")
    rng = np.random.default_rng(4)
    n = 24
    frame = pd.DataFrame({"cas2_kt": rng.uniform(260, 320, n),
                          "cruise_alt_ft": rng.uniform(30000, 35000, n),
                          "mach": rng.uniform(0.72, 0.78, n),
                          "mass_kg": rng.uniform(28000, 33000, n),
                          "cruise_distance_km": 300.0})
    calls = []
    solve = compiled.run_split

    def counted(fn, count):
        calls.append(len(compiled.split(count)))
        return solve(fn, count)

    monkeypatch.setattr(compiled, "run_split", counted)
    flown = {}
    for threads in (1, 2, 3):
        perfbox.set_threads(threads)
        flown[threads] = perfbox.fly_batch(ac, frame, strategy=strategy)
    if compiled.kernel_name() == "numba":  # (the numpy path is not split)
        assert max(calls) == 3  # the calls were split
    for threads in (2, 3):
        pd.testing.assert_frame_equal(flown[threads], flown[1], check_exact=True)


def test_a_study_runs_its_kernels_on_its_workers(threads_choice, monkeypatch) -> None:
    # in-process chunks take the study's workers as the kernels' threads (one worker:
    # one core), and the choice before is restored after
    from perfbox.studies import execution

    seen = []
    monkeypatch.setattr(execution, "fly_chunk",
                        lambda fly, aircraft, runs, study: seen.append(compiled.threads())
                        or runs)
    chunk = execution.Chunk(first=0, stop=1, runs=pd.DataFrame({"a": [1.0]}))
    done = []
    perfbox.set_threads(3)
    for workers in (1, 2):
        execution.run_chunks([chunk], fly=None, aircraft=None, study=None,
                             on_done=lambda c, frame, ok: done.append(ok), workers=workers)
    assert seen == [1, 2] and done == [True, True]
    assert compiled.threads() == 3
