"""The Python module against the CLI it mirrors: the same bits on the same points, its errors, the
GIL released during every computation, Ctrl-C, and files read and written back."""
import _thread
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import lsproj

ROOT = Path(__file__).resolve().parents[2]
LSPROJ = os.environ.get("LSPROJ_BINARY") or shutil.which("lsproj") or str(ROOT / "build" / "lsproj")
PDAL = Path(os.environ.get("LSPROJ_PDAL_DIR", ROOT.parent / "shared" / "data" / "pdal-las"))
E57 = Path(os.environ.get("LSPROJ_E57_DIR", ROOT.parent / "shared" / "data" / "e57"))


def cli(*args):
    subprocess.run([LSPROJ, *map(str, args), "--quiet"] if args[0] != "--version" else [LSPROJ, *args],
                   check=True, capture_output=True)


def wave(n, sigma=0.004, seed=3):
    """A noisy height field z = 0.1 sin 2pi x sin 2pi y on the unit square."""
    rng = np.random.default_rng(seed)
    u, v = rng.random(n), rng.random(n)
    z = 0.1 * np.sin(2 * np.pi * u) * np.sin(2 * np.pi * v) + sigma * rng.standard_normal(n)
    return np.column_stack([u, v, z])


@pytest.fixture(scope="module")
def scan(tmp_path_factory):
    d = tmp_path_factory.mktemp("scan")
    xyz = wave(4000)
    lsproj.write(d / "scan.ply", xyz)
    return d, xyz


def test_version_is_the_clis():
    out = subprocess.run([LSPROJ, "--version"], check=True, capture_output=True, text=True).stdout
    assert out.strip() == "lsproj " + lsproj.__version__


def test_thin_gives_the_clis_bits_on_any_thread_count(scan):
    d, xyz = scan
    cli("thin", d / "scan.ply", "-o", d / "thin.ply")
    expected, _ = lsproj.read(d / "thin.ply")
    got = lsproj.thin(xyz)
    assert got.shape == xyz.shape and got.dtype == np.float64
    assert np.array_equal(got, expected)
    assert np.array_equal(lsproj.thin(xyz, threads=1), got)
    assert not np.array_equal(got, xyz)  # points did move
    # Explicit parameters by the CLI's names.
    cli("thin", d / "scan.ply", "-o", d / "thin-m.ply", "--min-support", "24", "--scale", "0.03", "--fit", "mean")
    expected, _ = lsproj.read(d / "thin-m.ply")
    assert np.array_equal(lsproj.thin(xyz, min_support=24, scale=0.03, fit="mean"), expected)
    cli("thin", d / "scan.ply", "-o", d / "thin-p.ply", "--preset", "paper", "--scale", "0.05")
    expected, _ = lsproj.read(d / "thin-p.ply")
    assert np.array_equal(lsproj.thin(xyz, preset="paper", scale=0.05), expected)


def test_float32_and_strided_inputs_are_converted():
    # C-contiguous float64 is read where it lies, the rest converted once: the same bits either way.
    xyz = wave(3000)
    f32 = xyz.astype(np.float32)
    assert np.array_equal(lsproj.thin(f32), lsproj.thin(f32.astype(np.float64)))
    fortran = np.asfortranarray(xyz)
    assert np.array_equal(lsproj.thin(fortran), lsproj.thin(xyz))
    queries = xyz[::7] + 0.01
    assert np.array_equal(lsproj.project(xyz, queries), lsproj.project(fortran, np.asfortranarray(queries)))
    assert np.array_equal(lsproj.normals(xyz), lsproj.normals(fortran))
    assert np.array_equal(xyz, wave(3000))  # the input is not modified


def test_project_gives_the_clis_columns_and_an_index_is_reused(scan):
    d, xyz = scan
    queries = wave(500, sigma=0.02, seed=4)
    lsproj.write(d / "q.xyz", queries)
    for direction in (None, (0.0, 0.0, 1.0)):
        extra = [] if direction is None else ["--direction", "0,0,1"]
        cli("project", "--cloud", d / "scan.ply", "--queries", d / "q.xyz", "-o", d / "p.ply", *extra)
        points, attrs = lsproj.read(d / "p.ply")
        got, info = lsproj.project(xyz, queries, direction=direction, info=True)
        assert np.array_equal(got, points)
        assert np.array_equal(info["normal"], np.column_stack([attrs["nx"], attrs["ny"], attrs["nz"]]))
        for name in ("t", "iterations", "support", "stop"):
            assert np.array_equal(info[name], attrs[name]), name
        index = lsproj.Index(xyz)
        assert len(index) == len(xyz)
        assert np.array_equal(lsproj.project(index, queries, direction=direction), got)
        assert np.array_equal(lsproj.project(index, queries[:10], direction=direction), got[:10])


def test_normals_are_the_clis(scan):
    d, xyz = scan
    cli("normals", d / "scan.ply", "-o", d / "n.ply")
    _, attrs = lsproj.read(d / "n.ply")
    n = lsproj.normals(xyz)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.array_equal(n.astype(np.float32), np.column_stack([attrs["nx"], attrs["ny"], attrs["nz"]]))
    assert lsproj.normals(xyz, method="pca", orient="none").shape == xyz.shape


def test_bad_arrays_and_parameters_are_value_and_type_errors():
    xyz = wave(100)
    with pytest.raises(ValueError, match="shape"):
        lsproj.thin(xyz[:, :2])
    with pytest.raises(ValueError, match="float64 or float32"):
        lsproj.thin(xyz.astype(np.int64))
    bad = xyz.copy()
    bad[5, 1] = np.nan
    with pytest.raises(ValueError, match="row 5"):
        lsproj.thin(bad)
    bad[5, 1] = np.inf
    with pytest.raises(ValueError, match="row 5"):
        lsproj.project(xyz, bad)
    with pytest.raises(TypeError):
        lsproj.thin(xyz.tolist())
    with pytest.raises(TypeError, match="unexpected keyword argument 'min_suport'"):
        lsproj.thin(xyz, min_suport=3)
    with pytest.raises(ValueError):
        lsproj.thin(xyz, scale=-1.0)
    with pytest.raises(ValueError, match="unknown fit"):
        lsproj.thin(xyz, fit="cubic")
    with pytest.raises(ValueError):
        lsproj.thin(xyz, min_support=-1)
    with pytest.raises(ValueError):
        lsproj.thin(xyz, threads=0)
    with pytest.raises(ValueError, match="no points"):
        lsproj.thin(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="direction"):
        lsproj.project(xyz, xyz, direction=(0, 0, 0))


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        lsproj.read(tmp_path / "none.ply")
    with pytest.raises(FileNotFoundError):
        lsproj.thin_file(tmp_path / "none.ply", tmp_path / "out.ply")
    bad = tmp_path / "bad.ply"
    bad.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\n"
                    b"property double x\nproperty double y\nproperty double z\nend_header\n\0\0\0")
    with pytest.raises(lsproj.FormatError) as e:
        lsproj.read(bad)
    assert isinstance(e.value, ValueError) and str(bad) in str(e.value)
    with pytest.raises(lsproj.FormatError):
        lsproj.thin_file(bad, tmp_path / "out.ply")
    assert not (tmp_path / "out.ply").exists()
    with pytest.raises(OSError):
        lsproj.write(tmp_path / "no-such-dir" / "x.ply", wave(10))


def test_attributes_round_trip_and_a_las_file_keeps_its_bytes(tmp_path):
    xyz = wave(1000)
    attrs = {"red": (np.arange(1000) % 256).astype(np.uint8), "quality": np.linspace(0, 1, 1000, dtype=np.float32)}
    lsproj.write(tmp_path / "a.ply", xyz, attrs)
    back, got = lsproj.read(tmp_path / "a.ply")
    assert np.array_equal(back, xyz)
    assert list(got) == ["red", "quality"]
    assert got["red"].dtype == np.uint8 and np.array_equal(got["red"], attrs["red"])
    assert np.array_equal(got["quality"], attrs["quality"])
    if not PDAL.is_dir():
        if os.environ.get("CI") == "true":
            pytest.fail(f"the PDAL reference files are not at {PDAL}")
        pytest.skip(f"the PDAL reference files are not at {PDAL}")
    # (test1_4.las keeps its records, VLRs and EVLRs but not its header's stale legacy count, which
    # the writer recomputes: tests/cli/test_translate.cpp.)
    for name in ("simple.las", "1.2-with-color.las", "extrabytes.las", "100-points.las", "basefile.las"):
        xyz, attrs = lsproj.read(PDAL / name)
        lsproj.write(tmp_path / name, xyz, attrs)
        assert (tmp_path / name).read_bytes() == (PDAL / name).read_bytes(), name
    xyz, attrs = lsproj.read(PDAL / "simple.las")
    assert len(xyz) == 1065 and "intensity" in attrs and "classification" in attrs


def test_an_e57_scan_is_read_by_number_as_the_cli_reads_it(tmp_path):
    if not (E57 / "A_B.e57").is_file():
        if os.environ.get("CI") == "true":
            pytest.fail(f"the E57 reference files are not at {E57}")
        pytest.skip(f"the E57 reference files are not at {E57}")
    merged, _ = lsproj.read(E57 / "A_B.e57")
    a4, a4_attrs = lsproj.read(E57 / "A4.e57")
    scan1, attrs = lsproj.read(E57 / "A_B.e57", scan=1)
    assert len(merged) == 6 and np.array_equal(scan1, a4) and np.array_equal(attrs["green"], a4_attrs["green"])
    with pytest.raises(ValueError, match="holds 2 scans"):
        lsproj.read(E57 / "A_B.e57", scan=2)
    with pytest.raises(ValueError, match="only E57"):
        lsproj.write(tmp_path / "a.ply", a4)
        lsproj.read(tmp_path / "a.ply", scan=0)
    lsproj.translate_file(E57 / "A_B.e57", tmp_path / "py.ply", scan=0)
    cli("translate", "--scan", "0", E57 / "A_B.e57", "-o", tmp_path / "cli.ply")
    assert (tmp_path / "py.ply").read_bytes() == (tmp_path / "cli.ply").read_bytes()


def test_thin_file_out_of_core_gives_the_clis_bytes_with_progress(tmp_path):
    xyz = wave(40000)
    lsproj.write(tmp_path / "scan.ply", xyz)
    cli("thin", tmp_path / "scan.ply", "-o", tmp_path / "cli.ply")
    stages = set()
    report = lsproj.thin_file(tmp_path / "scan.ply", tmp_path / "ooc.ply", memory="40M", threads=2,
                              chunk_size=5000, report=tmp_path / "r.json",
                              progress=lambda stage, done, total: stages.add(stage))
    assert "out_of_core" in report and report["threads"] == 2 and report["threads_from"] == "threads"
    assert json.loads((tmp_path / "r.json").read_text()) == report
    assert (tmp_path / "ooc.ply").read_bytes() == (tmp_path / "cli.ply").read_bytes()
    assert stages == {"reading", "indexing (subtrees)", "projecting", "writing"}
    r = lsproj.translate_file(tmp_path / "scan.ply", tmp_path / "scan.las")
    assert r["points"] == 40000
    with pytest.raises(ZeroDivisionError):  # a callback's exception stops the job and is raised
        lsproj.thin_file(tmp_path / "scan.ply", tmp_path / "x.ply", progress=lambda *a: 1 / 0)
    assert not (tmp_path / "x.ply").exists()


def test_threads_come_from_omp_num_threads_when_not_given(tmp_path):
    lsproj.write(tmp_path / "scan.ply", wave(3000))
    code = ("import lsproj, sys; r = lsproj.thin_file(sys.argv[1], sys.argv[2]); "
            "print(r['threads'], r['threads_from'])")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "scan.ply"), str(tmp_path / "o.ply")],
                         env=env, check=True, capture_output=True, text=True).stdout
    assert out.split() == ["1", "OMP_NUM_THREADS"]


def test_the_gil_is_released_during_a_long_call():
    xyz = wave(200000)
    ticks = 0
    running = threading.Event()
    done = threading.Event()

    def count():
        nonlocal ticks
        running.set()
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    running.wait()
    start = ticks
    began = time.monotonic()
    lsproj.thin(xyz)
    seconds = time.monotonic() - began
    during = ticks - start
    done.set()
    t.join()
    # A thread that kept the GIL would let the counter tick only at the call's edges.
    assert seconds > 0.2 and during > 0.2 * seconds / 0.002, (seconds, during)


def test_ctrl_c_raises_keyboard_interrupt_within_a_second_and_leaves_no_output(tmp_path):
    xyz = wave(400000)
    lsproj.write(tmp_path / "big.ply", xyz)
    for call in (lambda: lsproj.thin(xyz),
                 lambda: lsproj.thin_file(tmp_path / "big.ply", tmp_path / "out.ply", chunk_size=10000)):
        timer = threading.Timer(0.3, _thread.interrupt_main)
        began = time.monotonic()
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            call()
            time.sleep(5)  # the call ended before the interrupt: fail below, not here
        timer.join()
        assert time.monotonic() - began < 1.3
    assert not (tmp_path / "out.ply").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.ply"]


def test_help_says_what_the_clis_help_says():
    out = subprocess.run([LSPROJ, "thin", "--help"], check=True, capture_output=True, text=True).stdout
    doc = lsproj.thin.__doc__
    for option, keyword in (("--min-support", "min_support"), ("--scale-factor", "scale_factor"),
                            ("--normal-weights", "normal_weights"), ("--fit", "fit")):
        assert option in out and f"  {keyword} (" in doc
    # The help text itself, a phrase of --min-support's.
    assert "stop before the working set drops below M points" in out
    assert "stop before the working set drops below M points" in doc
    assert "min_support" in lsproj.thin_file.__doc__


def test_fit_surface_equals_the_clis_patch_and_refuses_a_bad_boundary(tmp_path):
    xyz = wave(20000, seed=5)
    side = np.linspace(0, 1, 30, endpoint=False)
    outline = np.concatenate([np.column_stack([side, 0 * side]), np.column_stack([1 + 0 * side, side]),
                              np.column_stack([1 - side, 1 + 0 * side]), np.column_stack([0 * side, 1 - side])])
    boundary = np.column_stack([outline, np.zeros(len(outline))])
    r = lsproj.fit_surface(xyz, boundary, threads=2)
    assert r["report"]["fold_overs"] == 0
    assert 0.8 * 0.004 < r["report"]["rms"] < 1.2 * 0.004
    assert r["control_points"].shape == (len(r["knots_u"]) - 4, len(r["knots_v"]) - 4, 3)
    assert len(r["used"]) == r["report"]["points_used"] == len(r["u"]) == len(r["distance"])
    lsproj.write(tmp_path / "cloud.ply", xyz)
    lsproj.write(tmp_path / "outline.xyz", boundary)
    cli("surface", "--cloud", tmp_path / "cloud.ply", "--boundary", tmp_path / "outline.xyz",
        "-o", tmp_path / "patch.json")
    patch = json.loads((tmp_path / "patch.json").read_text())
    # The file's numbers are the call's rounded to the 10 digits a STEP file keeps.
    assert np.allclose(np.array(patch["control_points"]), r["control_points"], rtol=1e-9, atol=1e-12)
    assert patch["report"]["points_used"] == r["report"]["points_used"]
    with pytest.raises(ValueError, match="open"):
        lsproj.fit_surface(xyz, boundary[:100])
    with pytest.raises(ValueError, match="4 corners"):
        lsproj.fit_surface(xyz, boundary, corners=[0, 30, 60])
