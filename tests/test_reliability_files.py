"""Files read only where they belong, shipped names unambiguous, implausible data refused.

Regression tests of issue #18, defects 3, 4, 9 and the file/boundary parts of 10
(the reproducers are the issue's), and a property-based fuzz of the file readers
whose only allowed exceptions are :class:`perfbox.errors.PerfboxError` subclasses.
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from perfbox import files
from perfbox.aircraft.model import load_aircraft
from perfbox.aircraft.winglet.data import load_winglet_data
from perfbox.apdb.build import build_apdb
from perfbox.apdb.database import load_apdb
from perfbox.apdb.io import read_apdb
from perfbox.errors import FileAccessError, LockError, PerfboxError, StudyError, TableError
from perfbox.flight.route import Route
from perfbox.flight.wind import load_wind
from perfbox.resources import data_dir
from perfbox.studies.run import load_study, read_study_file, run_study
from perfbox.tables import load_manifest, load_table, read_toml

AERO = data_dir("aero_tables") / "crj700"
ENGINE = data_dir("engine_tables") / "crj700"
ROUTE = data_dir("studies") / "routes" / "cyul_kdca.csv"

STUDY = """
[study]
name = "{name}"
aircraft = "crj700"
kind = "cruise"
strategies = ["fixed", "min_fuel"]
[run]
{run}
[report]
dpi = {dpi}
[scenario]
mass_kg = 30000
cruise_alt_ft = 35000
cruise_distance_km = 200
"""


def _study(tmp_path: Path, *, run: str = "", dpi: int = 30, name: str = "s") -> Path:
    path = tmp_path / "study.toml"
    path.write_text(STUDY.format(run=run, dpi=dpi, name=name))
    return path


def _aircraft_copy(tmp_path: Path) -> Path:
    """An aircraft directory (both manifests side by side) to tamper with."""
    target = tmp_path / "ac"
    shutil.copytree(AERO, target)
    for item in ENGINE.iterdir():
        shutil.copy(item, target / item.name)
    return target


# ------------------------------------------------------------- defect 3: names
def test_a_folder_named_like_a_shipped_aircraft_does_not_replace_it(tmp_path, monkeypatch):
    (tmp_path / "crj700").mkdir()
    (tmp_path / "crj700" / "apdb.toml").write_text("[apdb]\n")
    monkeypatch.chdir(tmp_path)
    ac = load_aircraft("crj700")
    assert ac.aero_dir == AERO
    with pytest.raises(TableError, match="not an aircraft directory"):
        load_aircraft("./crj700")
    with pytest.raises(TableError, match="not an aircraft directory"):
        load_aircraft(Path("crj700"))
    with pytest.raises(PerfboxError, match="given as a path"):
        load_aircraft("nosuch")


def test_a_bare_study_name_is_the_shipped_study(tmp_path, monkeypatch):
    (tmp_path / "winglet_climb_50").write_text("not toml [")
    monkeypatch.chdir(tmp_path)
    raw, path = read_study_file("winglet_climb_50")
    assert path == data_dir("studies") / "winglet_climb_50.toml" and "study" in raw
    with pytest.raises(StudyError, match="no shipped study"):
        read_study_file("nosuch_study")


# -------------------------------------------------------- defect 4: safe reading
def test_manifest_file_entries_stay_in_the_manifest_folder(tmp_path):
    ac = _aircraft_copy(tmp_path)
    manifest = ac / "airframe.toml"
    text = manifest.read_text()
    outside = tmp_path / "outside.csv"
    shutil.copy(AERO / "downwash.csv", outside)
    for entry in ('"/etc/hostname"', '"../outside.csv"', f'"{outside}"'):
        manifest.write_text(text.replace('file = "downwash.csv"', f"file = {entry}"))
        with pytest.raises(FileAccessError, match="outside its folder"):
            load_aircraft(ac)
    (ac / "link.csv").symlink_to(outside)
    manifest.write_text(text.replace('file = "downwash.csv"', 'file = "link.csv"'))
    with pytest.raises(FileAccessError, match="outside its folder"):
        load_aircraft(ac)


def test_a_winglet_file_linked_outside_is_refused(tmp_path):
    ac = _aircraft_copy(tmp_path)
    outside = tmp_path / "w.csv"
    (ac / "winglet_twist.csv").rename(outside)
    (ac / "winglet_twist.csv").symlink_to(outside)
    with pytest.raises(FileAccessError, match="outside its folder"):
        load_aircraft(ac)


@pytest.mark.parametrize("route", ["/proc/self/environ", "../../../etc/shadow",
                                   "/etc/hostname"])
def test_study_files_outside_the_study_folder_are_refused_without_echo(tmp_path, route):
    study = _study(tmp_path, run=f'route = "{route}"')
    with pytest.raises(StudyError, match="outside its folder") as info:
        load_study(study)
    message = str(info.value)
    assert os.environ.get("PATH", "@@") not in message and "root:" not in message


def test_a_wind_file_escaping_the_study_folder_is_refused(tmp_path):
    (tmp_path / "sub").mkdir()
    study = tmp_path / "sub" / "study.toml"
    study.write_text(STUDY.format(run='wind_file = "../w.csv"', dpi=30, name="s"))
    (tmp_path / "w.csv").write_text("altitude_ft,tail_kt\n0,0\n40000,10\n")
    with pytest.raises(StudyError, match="run.wind_file"):
        load_study(study)


@pytest.mark.parametrize("special", ["fifo", "dev_zero", "link_to_fifo", "directory"])
def test_special_files_are_refused_before_reading(tmp_path, special):
    target = tmp_path / "route.csv"
    if special == "fifo":
        os.mkfifo(target)
    elif special == "dev_zero":
        target.symlink_to("/dev/zero")
    elif special == "link_to_fifo":
        os.mkfifo(tmp_path / "pipe")
        target.symlink_to(tmp_path / "pipe")
    else:
        target.mkdir()
    start = time.perf_counter()
    for read in (Route.from_csv, load_wind, lambda p: load_table(p, axes=["a"], output="b")):
        with pytest.raises(FileAccessError, match="only regular files are read"):
            read(target)
    assert time.perf_counter() - start < 5.0  # nothing blocked on the FIFO


def test_reads_are_bounded_and_decoded_with_named_errors(tmp_path):
    big = tmp_path / "big.csv"
    big.write_bytes(b"x" * 1000)
    with pytest.raises(FileAccessError, match="at most 100"):
        files.read_bytes(big, max_bytes=100)
    assert files.MAX_READ_BYTES == 64 * 1024 * 1024
    bad = tmp_path / "bad.csv"
    bad.write_bytes(b"ident,lat,lon\n\xff\xfe,1,2\n")
    for read in (Route.from_csv, load_wind, read_toml,
                 lambda p: load_table(p, axes=["a"], output="b")):
        with pytest.raises(FileAccessError, match="not UTF-8 text") as info:
            read(bad)
        assert "\\xff" not in str(info.value)


def test_apdb_and_study_paths_of_the_wrong_kind_are_perfbox_errors(tmp_path):
    afile = tmp_path / "apdb.toml"
    afile.write_text("[apdb]\n")
    with pytest.raises(PerfboxError, match="not a directory"):
        load_apdb(afile)
    with pytest.raises(StudyError, match="a directory"):
        run_study(tmp_path)


# ------------------------------------------------------- defect 9: plausibility
def _edit_csv(path: Path, column: str, value: float) -> None:
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    frame = pd.read_csv(path, comment=None, skiprows=start)
    frame[column] = value
    path.write_text("\n".join(lines[:start]) + "\n" + frame.to_csv(index=False))


@pytest.mark.parametrize(("file", "column", "value", "match"), [
    ("engine_map.csv", "fuel_flow_kgps", 0.0, "fuel flow = 0 kg/s.*at every node"),
    ("engine_map.csv", "fuel_flow_kgps", -0.1, "fuel flow"),
    ("wing_body.csv", "CD", 0.0, "drag coefficient CD = 0"),
    ("wing_body.csv", "CD", -0.01, "drag coefficient CD"),
])
def test_implausible_tables_are_refused_on_load(tmp_path, file, column, value, match):
    ac = _aircraft_copy(tmp_path)
    _edit_csv(ac / file, column, value)
    with pytest.raises(TableError, match=match):
        load_aircraft(ac, winglet=False)


@pytest.mark.parametrize(("old", "new", "match"), [
    ("count = 2", "count = 1000000", "count = 1000000 is implausible.*1 to 8"),
    ("mass_min_kg = 20069.0", "mass_min_kg = 19051.0", "below oew_kg = 20069"),
])
def test_implausible_manifest_values_are_refused(tmp_path, old, new, match):
    ac = _aircraft_copy(tmp_path)
    for name in ("engine.toml", "airframe.toml"):
        text = (ac / name).read_text()
        (ac / name).write_text(text.replace(old, new))
    with pytest.raises(TableError, match=match):
        load_aircraft(ac, winglet=False)


def test_the_shipped_airframe_keeps_mass_min_at_or_above_the_oew():
    af = load_aircraft("crj700").airframe
    assert af.oew_kg is not None and af.mass_min_kg >= af.oew_kg


@pytest.fixture(scope="module")
def tiny_apdb(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("apdb")
    build_apdb("crj700", altitude_ft=[20000, 30000], cas_kt=[260, 300], climb_mach=[0.72, 0.76],
               cruise_mach=[0.72, 0.76], mass_kg=[24000, 30000], isa_dev_K=[0, 10]).save(out)
    return out


def test_an_apdb_with_negative_fuel_flow_is_refused(tiny_apdb, tmp_path):
    target = tmp_path / "db"
    shutil.copytree(tiny_apdb, target)
    csv = target / "cruise.csv"
    lines = csv.read_text().splitlines()
    header = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    cells = lines[header + 1].split(",")
    cells[4] = "-0.5"  # fuel_flow_kgps, after the four axes
    lines[header + 1] = ",".join(cells)
    csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(TableError, match="fuel_flow_kgps = -0.5 .* implausible"):
        load_apdb(target)


def test_an_apdb_table_linked_outside_is_refused(tiny_apdb, tmp_path):
    target = tmp_path / "db"
    shutil.copytree(tiny_apdb, target)
    (target / "cruise.csv").rename(tmp_path / "cruise.csv")
    (target / "cruise.csv").symlink_to(tmp_path / "cruise.csv")
    with pytest.raises(FileAccessError, match="outside its folder"):
        load_apdb(target)


# ----------------------------------------------------- defect 10: study boundary
def test_report_dpi_and_scenario_count_are_bounded(tmp_path):
    with pytest.raises(StudyError, match=r"report.dpi: 10000 is above 600"):
        load_study(_study(tmp_path, dpi=10000))
    path = tmp_path / "many.toml"
    path.write_text(STUDY.format(run="", dpi=30, name="m").replace(
        "mass_kg = 30000", 'mass_kg = {distribution = "uniform", low = 25000, high = 30000}')
        .replace('strategies = ["fixed", "min_fuel"]',
                 'strategies = ["fixed", "min_fuel"]\nn_scenarios = 10000000'))
    start = time.perf_counter()
    with pytest.raises(StudyError, match="at most 1000000"):
        load_study(path)
    assert time.perf_counter() - start < 5.0


def test_report_md_escapes_html_in_the_study_name(tmp_path):
    from perfbox.studies import render

    text = render.render_markdown("Study <script>alert(1)</script>",
                                  [render.ReportSection(title="<b>", paragraphs=("a<b",))],
                                  figure_files={})
    assert "<script>" not in text and "&lt;script&gt;" in text and "<b>" not in text


def test_a_second_run_into_a_locked_directory_is_refused(tmp_path):
    out = tmp_path / "out"
    with files.DirectoryLock(out), pytest.raises(LockError, match="in use by another run"):
        run_study(_study(tmp_path), out=out, fly_batch=_never)
    with files.DirectoryLock(out):  # released when the holder leaves
        pass


def _never(*args, **kwargs):  # pragma: no cover - the lock refuses first
    raise AssertionError("flew although the directory was locked")


# ----------------------------------------------------------------- reader fuzz
def _readers(root: Path) -> dict:
    return {
        "table": lambda p: load_table(p, axes=["alpha_deg", "mach"], output="CL"),
        "manifest": load_manifest,
        "route": Route.from_csv,
        "wind": load_wind,
        "study": lambda p: load_study(p),
        "winglet": load_winglet_data,
        "apdb": lambda p: read_apdb(p.parent),
    }


SEEDS = {
    "table": b"# t\nalpha_deg,mach,CL\n0,0.2,0.1\n2,0.2,0.3\n0,0.4,0.1\n2,0.4,0.3\n",
    "manifest": b'[tables.t]\nfile = "f.csv"\naxes = ["a_deg"]\noutput = "CL"\n',
    "route": b"ident,lat,lon\nA,45.5,-73.6\nB,38.9,-77.0\n",
    "wind": b"altitude_ft,tail_kt\n0,0\n40000,20\n",
    "study": STUDY.format(run="", dpi=30, name="f").encode(),
    "winglet": b"mach,alpha_deg,twist_deg,dCL,dCD,dCM\n0.5,0,0,0,0,0\n",
    "apdb": b"[apdb]\nformat = 1\n[limits]\n[tables]\n",
}

CONTENT = st.one_of(
    st.binary(max_size=400),
    st.sampled_from(sorted(SEEDS)).flatmap(lambda k: st.tuples(
        st.just(SEEDS[k]), st.integers(0, len(SEEDS[k])), st.binary(max_size=12)
    ).map(lambda t: t[0][:t[1]] + t[2] + t[0][t[1]:])),
    st.text(alphabet=st.sampled_from(list("0123456789,.-e\n#[]=\"abc nan inf")), max_size=300)
    .map(str.encode),
)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=CONTENT, reader=st.sampled_from(sorted(SEEDS)))
def test_file_readers_raise_only_perfbox_errors(tmp_path, content, reader):
    name = {"manifest": "m.toml", "study": "s.toml", "apdb": "apdb.toml"}.get(reader, "f.csv")
    path = tmp_path / reader / name
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(content)
    try:
        _readers(tmp_path)[reader](path)
    except PerfboxError:
        pass
