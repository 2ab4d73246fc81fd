"""Tool mesh import and export: units, warnings, errors."""

import warnings

import numpy as np
import pytest
import trimesh

from soilbin.errors import InputError
from soilbin.geometry import (
    build_conventional_shank,
    describe_tool_mesh,
    load_tool_mesh,
    save_tool_mesh,
)
from soilbin.geometry.meshes import ToolMeshWarning


@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply"])
def test_mm_file_is_converted_to_metres(tmp_path, suffix):
    path = tmp_path / f"tool{suffix}"
    trimesh.creation.box((100.0, 20.0, 300.0)).export(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        mesh = load_tool_mesh(path, units="mm")
    assert np.allclose(mesh.extents, [0.1, 0.02, 0.3])
    assert mesh.volume == pytest.approx(0.1 * 0.02 * 0.3)


def test_round_trip_keeps_the_shank(tmp_path):
    shank = build_conventional_shank(35.0)
    path = save_tool_mesh(shank, tmp_path / "sub" / "shank.stl")
    again = load_tool_mesh(path)
    assert again.is_watertight
    assert again.volume == pytest.approx(shank.volume, rel=1e-6)
    assert describe_tool_mesh(again)["triangles"] == len(shank.faces)


def test_open_mesh_warns(tmp_path):
    box = trimesh.creation.box()
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2])
    path = tmp_path / "open.stl"
    open_box.export(path)
    with pytest.warns(ToolMeshWarning, match="not watertight"):
        mesh = load_tool_mesh(path)
    assert describe_tool_mesh(mesh)["volume_m3"] is None


def test_inward_normals_are_flipped_with_a_warning(tmp_path):
    box = trimesh.creation.box()
    path = tmp_path / "inside_out.ply"
    trimesh.Trimesh(box.vertices, box.faces[:, ::-1]).export(path)
    with pytest.warns(ToolMeshWarning, match="inward"):
        mesh = load_tool_mesh(path)
    assert mesh.volume == pytest.approx(1.0)


def test_mesh_without_faces_is_an_error(tmp_path):
    path = tmp_path / "points.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
    )
    with pytest.raises(InputError, match="triangle faces"):
        load_tool_mesh(path)


@pytest.mark.parametrize(
    ("name", "units", "field"),
    [
        ("tool.stl", "furlong", "units"),
        ("tool.step", "m", "mesh file"),
        ("none.stl", "m", "mesh file"),
    ],
)
def test_bad_mesh_inputs(tmp_path, name, units, field):
    if name == "tool.step":
        (tmp_path / name).write_text("ISO-10303-21;")
    with pytest.raises(InputError) as err:
        load_tool_mesh(tmp_path / name, units=units)
    assert err.value.field == field


def test_save_refuses_unknown_suffix(tmp_path):
    with pytest.raises(InputError):
        save_tool_mesh(trimesh.creation.box(), tmp_path / "box.step")
