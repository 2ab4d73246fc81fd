"""Tool meshes in and out: any STL, OBJ or PLY through trimesh, converted to metres.

A user's CAD tool comes in whatever unit it was drawn in; ``units`` says which, and the mesh is
scaled to metres. A mesh without faces is refused; one that is not watertight is accepted with
a warning (contact works on its triangles, but its volume and the check for outward normals do
not), and a closed mesh whose normals point inwards is turned outside out.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import trimesh

from soilbin.errors import InputError

UNITS_TO_METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
"""Length units a tool file may be drawn in, and their size in metres."""

MESH_SUFFIXES = (".stl", ".obj", ".ply")


class ToolMeshWarning(UserWarning):
    """A tool mesh was accepted but has a defect worth knowing about."""


def load_tool_mesh(path: str | Path, units: str = "m") -> trimesh.Trimesh:
    """Read a tool mesh and return it in metres.

    Parameters
    ----------
    path : str or pathlib.Path
        An STL, OBJ or PLY file; a scene of several parts is merged into one mesh.
    units : str
        The unit the file's coordinates are in: one of ``m``, ``cm``, ``mm``, ``in``, ``ft``.

    Returns
    -------
    trimesh.Trimesh
        The mesh, coordinates in metres.

    Warns
    -----
    ToolMeshWarning
        If the mesh is not watertight, or if its normals pointed inwards (then flipped).

    Examples
    --------
    >>> import tempfile, os, trimesh
    >>> path = os.path.join(tempfile.mkdtemp(), "box.stl")
    >>> _ = trimesh.creation.box((10.0, 20.0, 30.0)).export(path)
    >>> [round(float(e), 3) for e in load_tool_mesh(path, units="mm").extents]
    [0.01, 0.02, 0.03]
    """
    if units not in UNITS_TO_METRES:
        raise InputError("units", units, f"one of {', '.join(UNITS_TO_METRES)}")
    path = Path(path)
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError("mesh file", str(path), f"a file ending in {', '.join(MESH_SUFFIXES)}")
    if not path.is_file():
        raise InputError("mesh file", str(path), "an existing file")
    try:
        loaded = trimesh.load(path, force="mesh", process=True)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise InputError("mesh file", str(path), f"a readable mesh ({exc})") from exc
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise InputError("mesh file", str(path), "a mesh with triangle faces")
    mesh = loaded.copy()
    mesh.apply_scale(UNITS_TO_METRES[units])
    if not mesh.is_watertight:
        warnings.warn(
            f"{path.name} is not watertight: its volume and normal directions cannot be checked",
            ToolMeshWarning,
            stacklevel=2,
        )
    elif mesh.volume < 0:
        mesh.invert()
        warnings.warn(
            f"{path.name} had inward normals; they were flipped", ToolMeshWarning, stacklevel=2
        )
    return mesh


def save_tool_mesh(mesh: trimesh.Trimesh, path: str | Path) -> Path:
    """Write a tool mesh (metres) as STL, OBJ or PLY, chosen by the file's suffix.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The mesh [m].
    path : str or pathlib.Path
        Where to write; parent folders are created.

    Returns
    -------
    pathlib.Path
        The mesh file, ``path``, in the format its suffix names.

    Examples
    --------
    >>> import tempfile, os, trimesh
    >>> out = save_tool_mesh(trimesh.creation.box(), os.path.join(tempfile.mkdtemp(), "b.ply"))
    >>> out.suffix
    '.ply'
    """
    path = Path(path)
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError("output file", str(path), f"a file ending in {', '.join(MESH_SUFFIXES)}")
    if len(mesh.faces) == 0:
        raise InputError("mesh", "no faces", "a mesh with triangle faces")
    path.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(path)
    return path


def describe_tool_mesh(mesh: trimesh.Trimesh) -> dict:
    """Summary of a tool mesh: size, triangle count, closedness, volume and surface area.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The mesh [m].

    Returns
    -------
    dict
        ``triangles``, ``watertight``, ``volume_m3`` (None unless watertight), ``area_m2``,
        ``bounds_min_m``, ``bounds_max_m``.

    Examples
    --------
    >>> import trimesh
    >>> describe_tool_mesh(trimesh.creation.box((1.0, 2.0, 3.0)))["volume_m3"]
    6.0
    """
    watertight = bool(mesh.is_watertight)
    return {
        "triangles": len(mesh.faces),
        "watertight": watertight,
        "volume_m3": float(mesh.volume) if watertight else None,
        "area_m2": float(mesh.area),
        "bounds_min_m": [float(v) for v in mesh.bounds[0]],
        "bounds_max_m": [float(v) for v in mesh.bounds[1]],
    }
