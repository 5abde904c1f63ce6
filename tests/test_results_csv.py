"""results.csv written while a study runs (perfbox.studies.outputs.ResultsCsv) against the
file written afterwards from the chunks (write_results_csv): the same bytes, whatever the
order the chunks come in; a chunk in other columns sends the run back to the chunks."""

from __future__ import annotations

import numpy as np
import pandas as pd

from perfbox.studies.outputs import ResultsCsv, write_results_csv


def _chunk(first: int, size: int, *, extra: bool = True) -> pd.DataFrame:
    rng = np.random.default_rng(first)
    frame = pd.DataFrame({
        "scenario_id": np.arange(first, first + size),
        "strategy": ["fixed", "min_time"] * (size // 2),
        "time_s": rng.uniform(600.0, 900.0, size),
        "status": ["ok"] * (size - 1) + ["failed"],
        "error": [""] * (size - 1) + ['no trim, "quoted", a comma'],
    }, index=np.arange(10 * first, 10 * first + size))  # a run_id index, dropped
    if extra:
        frame["nox_kg"] = rng.uniform(1.0, 2.0, size) / 3.0  # not exact in decimal
    return frame


def test_chunks_in_any_order_give_the_file_written_from_them(tmp_path):
    chunks = {first: _chunk(first, 6) for first in (0, 3, 6, 9)}
    expected = write_results_csv(tmp_path / "expected.csv",
                                 (chunks[f].reset_index(drop=True) for f in sorted(chunks)))
    written = ResultsCsv(tmp_path / "results.csv", sorted(chunks))
    for first in (3, 9, 0, 6):  # as a pool's workers may finish them
        assert not written.ready()
        written.add(first, chunks[first])
    assert written.ready()
    written.commit()
    assert (tmp_path / "results.csv").read_bytes() == expected.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["expected.csv", "results.csv"]


def test_a_chunk_in_other_columns_discards_the_file(tmp_path):
    written = ResultsCsv(tmp_path / "results.csv", [0, 3])
    written.add(0, _chunk(0, 6))
    written.add(3, _chunk(3, 6, extra=False))  # a chunk recorded as failed lacks columns
    assert not written.ready()
    assert list(tmp_path.iterdir()) == []  # no temporary file left, no results.csv


def test_chunks_waiting_beyond_the_bound_discard_the_file(tmp_path, monkeypatch):
    # the first chunk comes last (retried after the others): the others are not held
    monkeypatch.setattr(ResultsCsv, "MAX_WAITING", 2)
    written = ResultsCsv(tmp_path / "results.csv", [0, 3, 6, 9])
    for first in (3, 6, 9):
        written.add(first, _chunk(first, 6))
    assert written._waiting == {}
    written.add(0, _chunk(0, 6))
    assert not written.ready()
    assert list(tmp_path.iterdir()) == []


def test_an_unfinished_file_is_removed(tmp_path):
    written = ResultsCsv(tmp_path / "results.csv", [0, 3])
    written.add(3, _chunk(3, 6))  # the first chunk never came
    assert not written.ready()
    written.discard()
    assert list(tmp_path.iterdir()) == []


def _run(tmp_path, raw, **kwargs):
    from test_studies import AIRCRAFT, FakeFlight

    from perfbox.studies.run import run_study

    return run_study(raw, aircraft=AIRCRAFT, fly_batch=FakeFlight(), out=tmp_path, **kwargs)


def test_a_run_writes_results_csv_on_the_way_as_from_its_chunks(tmp_path):
    """A run (on one worker and on two, where the chunks come in the order the workers
    finish them) leaves the results.csv its chunks give and no temporary file; so does a
    run whose chunks raise (their rows recorded as failed)."""
    from test_studies import RAISING_CG, small_study

    failing = small_study(n_scenarios=3)
    failing["scenario"]["cg_pct_mac"] = [25, RAISING_CG]
    for name, raw, workers in (("one", small_study(), 1), ("two", small_study(), 2),
                               ("failing", failing, 1)):
        out = tmp_path / name
        result = _run(out, raw, workers=workers)
        expected = write_results_csv(tmp_path / f"{name}.csv", result.iter_results())
        assert (out / "results.csv").read_bytes() == expected.read_bytes(), name
        assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")], name
