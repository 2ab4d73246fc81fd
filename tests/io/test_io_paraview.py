import doctest
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest
from vtk.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLGenericDataObjectReader, vtkXMLUnstructuredGridReader

import soilbin.io.paraview as paraview
from soilbin.errors import InputError
from soilbin.io.paraview import ParaViewWriter

VTK_VERTEX, VTK_TRIANGLE = 1, 5


def _read(path):
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(path))
    reader.Update()
    return reader.GetOutput()


def _point_array(grid, name):
    return vtk_to_numpy(grid.GetPointData().GetArray(name))


def _pvd_entries(path):
    root = ElementTree.parse(path).getroot()
    assert root.get("type") == "Collection"
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def _particles(count, seed):
    rng = np.random.default_rng(seed)
    return {
        "positions": rng.uniform(-1, 1, size=(count, 3)),
        "radii": rng.uniform(0.0038, 0.0042, size=count),
        "velocities": rng.normal(size=(count, 3)),
        "ids": np.arange(count, dtype=np.int64) + 10,
        "materials": rng.integers(0, 3, size=count, dtype=np.int32),
    }


def test_particle_series_is_read_back_by_vtk(tmp_path):
    times = [0.0, 0.01, 0.025]
    counts = [30, 29, 0]
    states = [_particles(n, k) for k, n in enumerate(counts)]
    spin = [np.random.default_rng(9).normal(size=(n, 3)) for n in counts]
    with ParaViewWriter(tmp_path / "vtk") as writer:
        paths = [
            writer.write_particles(
                t,
                s["positions"],
                s["radii"],
                velocities=s["velocities"],
                ids=s["ids"],
                materials=s["materials"],
                extra={"angular_velocity": w, "touching": s["radii"] > 0.004},
            )
            for t, s, w in zip(times, states, spin, strict=True)
        ]
    assert [p.name for p in paths] == [f"particles_{k:06d}.vtu" for k in range(3)]
    for path, state, w, time in zip(paths, states, spin, times, strict=True):
        grid = _read(path)
        count = len(state["radii"])
        assert grid.GetNumberOfPoints() == count
        assert grid.GetNumberOfCells() == count
        if count:
            np.testing.assert_array_equal(
                vtk_to_numpy(grid.GetPoints().GetData()), state["positions"]
            )
            assert {grid.GetCellType(i) for i in range(count)} == {VTK_VERTEX}
            np.testing.assert_array_equal(_point_array(grid, "radius"), state["radii"])
            np.testing.assert_array_equal(_point_array(grid, "velocity"), state["velocities"])
            np.testing.assert_array_equal(_point_array(grid, "id"), state["ids"])
            np.testing.assert_array_equal(_point_array(grid, "material"), state["materials"])
            np.testing.assert_array_equal(_point_array(grid, "angular_velocity"), w)
            np.testing.assert_array_equal(
                _point_array(grid, "touching"), (state["radii"] > 0.004).astype(np.uint8)
            )
            assert grid.GetPointData().GetVectors().GetName() == "velocity"
        time_value = vtk_to_numpy(grid.GetFieldData().GetArray("TimeValue"))
        assert time_value.tolist() == [time]
    entries = _pvd_entries(tmp_path / "vtk" / "particles.pvd")
    assert entries == [(t, p.name) for t, p in zip(times, paths, strict=True)]


def test_mesh_series_with_face_data_and_generic_reader(tmp_path):
    vertices = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 1, 4]])
    writer = ParaViewWriter(tmp_path)
    for step in range(3):
        shift = np.array([1.34 * 0.01 * step, 0.0, 0.0])
        writer.write_mesh(
            "shank",
            0.01 * step,
            vertices + shift,
            faces,
            point_data={"displacement": np.tile(shift, (5, 1))},
            cell_data={"face_force": np.arange(9.0).reshape(3, 3) * step},
        )
    writer.write_mesh("floor", 0.0, vertices[:4], faces[:2])
    written = writer.close()
    assert sorted(p.name for p in written) == ["floor.pvd", "shank.pvd"]

    reader = vtkXMLGenericDataObjectReader()
    reader.SetFileName(str(tmp_path / "shank_000002.vtu"))
    reader.Update()
    grid = reader.GetOutput()
    assert grid.GetClassName() == "vtkUnstructuredGrid"
    assert grid.GetNumberOfPoints() == 5 and grid.GetNumberOfCells() == 3
    np.testing.assert_allclose(
        vtk_to_numpy(grid.GetPoints().GetData()),
        vertices + np.array([0.0268, 0, 0]),
        rtol=0,
        atol=1e-15,
    )
    for cell, face in enumerate(faces):
        assert grid.GetCellType(cell) == VTK_TRIANGLE
        ids = grid.GetCell(cell).GetPointIds()
        assert [ids.GetId(k) for k in range(3)] == face.tolist()
    np.testing.assert_array_equal(
        vtk_to_numpy(grid.GetCellData().GetArray("face_force")), np.arange(9.0).reshape(3, 3) * 2
    )
    np.testing.assert_array_equal(
        vtk_to_numpy(grid.GetPointData().GetArray("displacement"))[:, 0], 0.0268
    )
    assert _pvd_entries(tmp_path / "shank.pvd") == [
        (0.0, "shank_000000.vtu"),
        (0.01, "shank_000001.vtu"),
        (0.02, "shank_000002.vtu"),
    ]
    assert _pvd_entries(tmp_path / "floor.pvd") == [(0.0, "floor_000000.vtu")]


def test_pvd_keeps_times_exactly(tmp_path):
    times = [0.1 + 0.2, 1 / 3, 12345.678901234567]
    with ParaViewWriter(tmp_path) as writer:
        for t in times:
            writer.write_particles(t, np.zeros((1, 3)), [0.004])
    assert [t for t, _ in _pvd_entries(tmp_path / "particles.pvd")] == times


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda w: w.write_particles(0.0, np.zeros((2, 2)), [1, 1]), "positions.shape"),
        (lambda w: w.write_particles(0.0, np.zeros((2, 3)), [1.0]), "radius.shape"),
        (
            lambda w: w.write_particles(0.0, np.zeros((2, 3)), [1.0, 1.0], velocities=np.zeros(2)),
            "velocity.shape",
        ),
        (
            lambda w: w.write_particles(0.0, np.zeros((1, 3)), [1.0], extra={"s": ["a"]}),
            "s.dtype",
        ),
        (
            lambda w: w.write_particles(0.0, np.zeros((1, 3)), [1.0], extra={"radius": [2.0]}),
            "extra names",
        ),
        (lambda w: w.write_particles(float("inf"), np.zeros((1, 3)), [1.0]), "particles time"),
        (lambda w: w.write_mesh("a b", 0.0, np.zeros((3, 3)), [[0, 1, 2]]), "mesh name"),
        (lambda w: w.write_mesh("particles", 0.0, np.zeros((3, 3)), [[0, 1, 2]]), "mesh name"),
        (
            lambda w: w.write_mesh("tool", 0.0, np.zeros((3, 3)), np.zeros((0, 3), int)),
            "faces.shape",
        ),
        (lambda w: w.write_mesh("tool", 0.0, np.zeros((3, 3)), [[0, 1, 3]]), "faces index"),
        (lambda w: w.write_mesh("tool", 0.0, np.zeros((3, 3)), [[0.0, 1, 2]]), "faces.dtype"),
        (lambda w: w.write_mesh("tool", 0.0, np.zeros((3, 2)), [[0, 1, 2]]), "vertices.shape"),
    ],
)
def test_bad_input_is_refused(tmp_path, call, field):
    writer = ParaViewWriter(tmp_path)
    with pytest.raises(InputError) as error:
        call(writer)
    assert error.value.field == field
    assert writer.close() == []
    assert list(tmp_path.iterdir()) == []


def test_time_must_increase_per_series(tmp_path):
    with ParaViewWriter(tmp_path) as writer:
        writer.write_particles(0.1, np.zeros((1, 3)), [0.004])
        writer.write_mesh("tool", 0.0, np.zeros((3, 3)), [[0, 1, 2]])
        with pytest.raises(InputError, match=r"particles time = 0\.1 is not allowed"):
            writer.write_particles(0.1, np.zeros((1, 3)), [0.004])
    assert len(_pvd_entries(tmp_path / "particles.pvd")) == 1


def test_docstring_examples_run():
    result = doctest.testmod(paraview)
    assert result.attempted > 0 and result.failed == 0
