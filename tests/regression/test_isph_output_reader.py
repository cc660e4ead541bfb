"""scripts/isph_output.py reads the layout of isph::OutputWriter (isph/include/isph/output.h).

Files written here with h5py in that layout are read back exactly. When the C++ unit test
Output.WritesSampleForPythonReader has run, its build/tests/unit/output_sample/ (written by the
real writer, at whatever rank count it ran) is read too and checked against the formulas of
tests/unit/isph/test_output.cpp; and, when pvpython is installed, opened with ParaView's readers.
"""
import importlib.util
import os
import pathlib
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "isph_output.py"
SAMPLE = ROOT / "build" / "tests" / "unit" / "output_sample"

_spec = importlib.util.spec_from_file_location("isph_output", SCRIPT)
isph_output = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(isph_output)

XDMF_TYPES = {("Float", "8"): np.float64, ("Int", "8"): np.int64, ("UChar", "1"): np.uint8}


def make_step(n, seed):
    """Per-particle arrays in the writer's layout, with an extra scalar and vector field."""
    rng = np.random.default_rng(seed)
    return {
        "id": rng.permutation(10 * n)[:n].astype(np.int64),
        "kind": rng.integers(0, 3, n).astype(np.uint8),
        "position": rng.random((n, 3)),
        "velocity": rng.standard_normal((n, 3)),
        "pressure": rng.random(n) * 1e4,
        "porosity": 0.4 + 0.6 * rng.random(n),
        "apparent_density": 1000.0 + rng.random(n),
        "free_surface": rng.integers(0, 2, n).astype(np.uint8),
        "vertex": np.arange(n, dtype=np.int64),
        "piezo_head": rng.random(n),
        "hydraulic_gradient": rng.standard_normal((n, 3)),
    }


def write_h5(path, data, time, step):
    with h5py.File(path, "w") as f:
        for name, values in data.items():
            f.create_dataset(name, data=values)
        f.attrs["time"] = np.float64(time)
        f.attrs["step"] = np.int64(step)


def write_xdmf(path, basename, steps):
    """A .xdmf like OutputWriter's: steps = [(step, time, n, h5 name, field names)]."""
    grids = []
    for step, time, n, h5, fields in steps:
        attributes = "".join(
            f'<Attribute Name="{name}" AttributeType="{"Vector" if vec else "Scalar"}" '
            f'Center="Node"><DataItem Dimensions="{n}{" 3" if vec else ""}" '
            f'NumberType="{kind}" Precision="{size}" Format="HDF">{h5}:/{name}</DataItem>'
            f"</Attribute>" for name, kind, size, vec in fields)
        grids.append(
            f'<Grid Name="step_{step:08d}" GridType="Uniform"><Time Value="{time!r}"/>'
            f'<Topology TopologyType="Polyvertex" NumberOfElements="{n}" NodesPerElement="1">'
            f'<DataItem Dimensions="{n}" NumberType="Int" Precision="8" Format="HDF">'
            f"{h5}:/vertex</DataItem></Topology>"
            f'<Geometry GeometryType="XYZ"><DataItem Dimensions="{n} 3" NumberType="Float" '
            f'Precision="8" Format="HDF">{h5}:/position</DataItem></Geometry>{attributes}</Grid>')
    path.write_text(
        '<?xml version="1.0" ?>\n<Xdmf Version="3.0"><Domain>'
        f'<Grid Name="{basename}" GridType="Collection" CollectionType="Temporal">'
        + "".join(grids) + "</Grid></Domain></Xdmf>\n")


FIELDS = [("id", "Int", 8, False), ("kind", "UChar", 1, False), ("velocity", "Float", 8, True),
          ("pressure", "Float", 8, False), ("hydraulic_gradient", "Float", 8, True)]


@pytest.fixture
def series(tmp_path):
    """fluid steps 20, 3 and 123456789 (written out of order), plus files that are not steps."""
    written = {}
    for step, time, n in [(20, 0.5, 7), (3, 0.075, 4), (123456789, 1e3, 0)]:
        data = make_step(n, seed=step)
        name = f"fluid_{step:08d}.h5"
        write_h5(tmp_path / name, data, time, step)
        written[step] = (time, n, name, data)
    write_h5(tmp_path / "water_00000001.h5", make_step(2, 1), 0.1, 1)  # another series
    write_h5(tmp_path / "fluid_0001.h5", make_step(2, 2), 0.1, 1)  # not 8 digits
    (tmp_path / "fluid_restart.h5").write_bytes(b"")  # not a step
    write_xdmf(tmp_path / "fluid.xdmf", "fluid",
               [(s, t, n, name, FIELDS) for s, (t, n, name, _) in sorted(written.items())])
    return tmp_path, written


def check_xdmf_against_files(xdmf):
    """Every HDF data item of the .xdmf names an existing dataset of the stated shape and type."""
    root = ET.parse(xdmf).getroot()
    series = root.find("Domain/Grid")
    assert series.get("CollectionType") == "Temporal"
    count = 0
    for grid in series.findall("Grid"):
        n = int(grid.find("Topology").get("NumberOfElements"))
        assert grid.find("Topology").get("TopologyType") == "Polyvertex"
        for item in grid.iter("DataItem"):
            assert item.get("Format") == "HDF"
            h5_name, dataset = item.text.strip().rsplit(":", 1)
            dims = tuple(int(d) for d in item.get("Dimensions").split())
            assert dims[0] == n
            with h5py.File(xdmf.parent / h5_name, "r") as f:
                assert f[dataset].shape == dims, (h5_name, dataset)
                expected = XDMF_TYPES[(item.get("NumberType"), item.get("Precision"))]
                assert f[dataset].dtype == expected, (h5_name, dataset)
            count += 1
    return count


def test_read_step_returns_every_dataset_exactly(series):
    directory, written = series
    time, _, name, data = written[20]
    out = isph_output.read_step(directory / name)
    assert set(out) == set(data) | {"time", "step"}
    assert out["time"] == time and isinstance(out["time"], float)
    assert out["step"] == 20 and isinstance(out["step"], int)
    for key, values in data.items():
        assert out[key].dtype == values.dtype, key
        np.testing.assert_array_equal(out[key], values, err_msg=key)


def test_read_step_of_an_empty_step(series):
    directory, written = series
    out = isph_output.read_step(directory / written[123456789][2])
    assert out["position"].shape == (0, 3)
    assert out["id"].shape == (0,)


def test_list_steps_is_sorted_and_skips_other_files(series):
    directory, written = series
    steps = isph_output.list_steps(directory)
    assert [(s, t) for s, t, _ in steps] == [(s, written[s][0]) for s in sorted(written)]
    assert [p.name for _, _, p in steps] == [written[s][2] for s in sorted(written)]
    assert [s for s, _, _ in isph_output.list_steps(directory, "water")] == [1]
    assert isph_output.list_steps(directory, "none") == []


def test_list_steps_from_the_xdmf_agrees(series):
    directory, _ = series
    assert isph_output.list_steps(directory, source="xdmf") == isph_output.list_steps(directory)
    assert check_xdmf_against_files(directory / "fluid.xdmf") > 0


def test_list_steps_refuses_a_mislabelled_file(tmp_path):
    write_h5(tmp_path / "fluid_00000005.h5", make_step(3, 5), 0.1, 6)
    with pytest.raises(ValueError, match="does not match"):
        isph_output.list_steps(tmp_path)


def test_command_line_prints_steps_and_counts(series):
    directory, written = series
    proc = subprocess.run([sys.executable, str(SCRIPT), str(directory)], capture_output=True,
                          text=True, check=True)
    lines = proc.stdout.splitlines()
    assert lines[0].endswith("fluid: 3 steps")
    rows = [line.split() for line in lines[2:]]
    assert [int(r[0]) for r in rows] == sorted(written)
    for row in rows:
        data = written[int(row[0])][3]
        counts = np.bincount(data["kind"], minlength=3)
        assert [int(v) for v in row[2:6]] == [len(data["id"])] + list(counts)
    missing = subprocess.run([sys.executable, str(SCRIPT), str(directory / "nowhere")],
                             capture_output=True, text=True)
    assert missing.returncode != 0


# ---- the file written by the C++ writer (tests/unit/isph/test_output.cpp) ----------------------

needs_sample = pytest.mark.skipif(not (SAMPLE / "fluid.xdmf").exists(),
                                  reason="run isph_unit_tests --gtest_filter=Output* first")


def expected_from_ids(ids):
    """The formulas of tests/unit/isph/test_output.cpp, as functions of the global id."""
    d = ids.astype(np.float64)
    return {
        "kind": (ids % 3).astype(np.uint8),
        "position": np.column_stack([0.5 * d, 0.25 * d - 3.0, 0.001 * d]),
        "velocity": np.column_stack([-d, 0.125 * d, 1e-6 * d]),
        "pressure": 2.5 * d,
        "porosity": 1.0 - 0.001 * d,
        "apparent_density": 1000.0 + 0.5 * d,
        "free_surface": (ids % 2).astype(np.uint8),
        "vertex": np.arange(len(ids), dtype=np.int64),
        "piezo_head": 0.1 * d,
        "hydraulic_gradient": np.column_stack([d, np.zeros_like(d), -d]),
    }


@needs_sample
def test_reads_the_cpp_writer_sample():
    steps = isph_output.list_steps(SAMPLE)
    assert [(s, t) for s, t, _ in steps] == [(0, 0.0), (10, 0.125)]
    assert isph_output.list_steps(SAMPLE, source="xdmf") == steps
    assert check_xdmf_against_files(SAMPLE / "fluid.xdmf") == 2 * 11  # vertex, position, 9 fields
    for step, time, path in steps:
        out = isph_output.read_step(path)
        assert (out["step"], out["time"]) == (step, time)
        ids = out["id"]
        assert ids.dtype == np.int64
        # Rank r owned ids 1000 r + [0, 5 + r), written in rank order; no ghost (negative id).
        ranks = ids // 1000
        nranks = int(ranks.max()) + 1
        np.testing.assert_array_equal(
            ids, np.concatenate([1000 * r + np.arange(5 + r) for r in range(nranks)]))
        for name, expected in expected_from_ids(ids).items():
            assert out[name].dtype == expected.dtype, name
            np.testing.assert_array_equal(out[name], expected, err_msg=name)


PVSCRIPT = r"""
import sys
from paraview.simple import XDMFReader, Xdmf3ReaderS, servermanager
for name, make in (("xdmf2", lambda f: XDMFReader(FileNames=[f])),
                   ("xdmf3", lambda f: Xdmf3ReaderS(FileName=[f]))):
    reader = make(sys.argv[1])
    reader.UpdatePipelineInformation()
    for t in reader.TimestepValues:
        reader.UpdatePipeline(t)
        data = servermanager.Fetch(reader)
        print(name, t, data.GetNumberOfPoints(), data.GetNumberOfCells(),
              data.GetPointData().GetNumberOfArrays())
"""


@needs_sample
@pytest.mark.skipif(shutil.which("pvpython") is None, reason="pvpython (ParaView) not installed")
def test_paraview_opens_the_cpp_writer_sample(tmp_path):
    n = len(isph_output.read_step(SAMPLE / "fluid_00000000.h5")["id"])
    script = tmp_path / "open.py"
    script.write_text(PVSCRIPT)
    proc = subprocess.run(["pvpython", "--force-offscreen-rendering", str(script),
                           str(SAMPLE / "fluid.xdmf")], capture_output=True, text=True,
                          timeout=300, env=dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1",
                                                OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1"))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Error" not in proc.stdout + proc.stderr, proc.stdout + proc.stderr
    rows = [line.split() for line in proc.stdout.splitlines() if line.startswith("xdmf")]
    # Both readers: two times, n points each drawn as n vertex cells, 9 point arrays.
    assert sorted((r[0], float(r[1]), int(r[2]), int(r[3]), int(r[4])) for r in rows) == sorted(
        (reader, t, n, n, 9) for reader in ("xdmf2", "xdmf3") for t in (0.0, 0.125))
