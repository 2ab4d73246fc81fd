"""Checks of the files a job reads and the paths it writes, before any work starts.

Every check raises :class:`~soilbin.errors.InputError` naming the scenario key or the command's
option (``tool.mesh_file``, ``--bed``, ``--out``), the value and what is allowed.
"""

from __future__ import annotations

import json
import math
import os
import typing
import warnings
from pathlib import Path

import trimesh

from soilbin.config import BedConfig, ToolConfig
from soilbin.errors import InputError

TOOL_SIZE_RANGE = (0.005, 5.0)
"""Largest extent a soil-engaging tool may have, m: outside it the mesh's units are wrong."""
BED_GEOMETRY = ("length", "width", "depth", "particle_diameter", "size_min", "size_max",
                "size_distribution")  # fmt: skip
"""The ``[bed]`` keys a reused bed file must match (the bin and its particles)."""


def tool_mesh(tool: ToolConfig) -> trimesh.Trimesh:
    """The tool as the run builds it (metres, scaled), after checking what it is made from:
    a mesh file must exist, be readable, have faces, be closed and be of a tool's size in the
    units ``tool.mesh_units`` says.

    Examples
    --------
    >>> from soilbin.config import ToolConfig
    >>> round(float(tool_mesh(ToolConfig(kind="conventional")).extents[2]), 3)
    0.35
    >>> tool_mesh(ToolConfig(kind="mesh", mesh_file="none.stl"))
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: tool.mesh_file = 'none.stl' is not allowed: must be an existing file
    """
    from soilbin.experiments.subsoiling import build_tool
    from soilbin.geometry.meshes import ToolMeshWarning

    if tool.kind == "mesh":
        field, value = "tool.mesh_file", tool.mesh_file
        if not Path(tool.mesh_file).is_file():
            raise InputError(field, value, "an existing file")
    elif tool.profile is not None:
        field, value = "tool.profile", tool.profile
    else:
        field, value = "tool.kind", tool.kind
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ToolMeshWarning)
            mesh = build_tool(tool)
    except InputError as exc:
        if exc.field.startswith("tool."):  # a dimension of the built shank, named already
            raise
        raise InputError(field, value, exc.allowed) from None
    except Exception as exc:  # a geometry library failing on odd input: still one line
        raise InputError(field, value, f"a tool soilbin can build ({exc})") from None
    if tool.kind == "mesh":
        _check_closed(mesh, value)
        _check_size(mesh, tool)
    return mesh


def _check_closed(mesh: trimesh.Trimesh, path: str) -> None:
    if not mesh.is_watertight:
        open_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
        raise InputError(
            "tool.mesh_file", path,
            f"a closed (watertight) mesh: {open_edges} edges of {len(mesh.faces)} triangles "
            "border one triangle only (close the holes in the CAD export)",
        )  # fmt: skip


def _check_size(mesh: trimesh.Trimesh, tool: ToolConfig) -> None:
    from soilbin.geometry.meshes import UNITS_TO_METRES

    lo, hi = TOOL_SIZE_RANGE
    size = float(mesh.extents.max())  # m, as read in tool.mesh_units and scaled
    if lo <= size <= hi:
        return
    assumed = UNITS_TO_METRES[tool.mesh_units]
    units = typing.get_args(ToolConfig.model_fields["mesh_units"].annotation)
    sizes = {u: size / assumed * UNITS_TO_METRES[u] for u in units if u != tool.mesh_units}
    fits = [f"{u!r} ({s:.3g} m)" for u, s in sizes.items() if lo <= s <= hi]
    hint = f"; set tool.mesh_units to {' or '.join(fits)}" if fits else ""
    raise InputError(
        "tool.mesh_units", tool.mesh_units,
        f"the unit {Path(tool.mesh_file).name} is drawn in: read in {tool.mesh_units!r} "
        f"(assumed) and scaled by tool.scale = {tool.scale:g}, the tool's largest extent is "
        f"{size:.4g} m, outside a tool's {lo:g}–{hi:g} m{hint}",
    )  # fmt: skip


def bed_file_meta(path: str | os.PathLike) -> dict:
    """The metadata of a bed file (``report``, ``engine``, ``bed``), read without its arrays,
    after checking that it is a soilbin bed of the current format.

    Examples
    --------
    >>> bed_file_meta("missing.h5")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: --bed = 'missing.h5' is not allowed: must be an existing bed file ...
    """
    import h5py

    from soilbin.experiments.bed import BED_FORMAT, BED_VERSION
    from soilbin.io.checkpoint import FORMAT_NAME

    path = Path(path)
    rebuild = f"rebuild it with `soilbin bed prepare SCENARIO --out {path}`"
    if not path.is_file():
        raise InputError("--bed", str(path), "an existing bed file (written by soilbin bed "
                         "prepare)")  # fmt: skip
    try:
        file = h5py.File(path, "r")
    except OSError:
        raise InputError("--bed", str(path), "an HDF5 bed file written by soilbin bed "
                         "prepare (this file is not HDF5)") from None  # fmt: skip
    with file:
        if file.attrs.get("format") != FORMAT_NAME or "arrays" not in file:
            raise InputError("--bed", str(path), "a bed file written by soilbin bed prepare "
                             "(this HDF5 file is not soilbin's)")  # fmt: skip
        try:
            meta = json.loads(file.attrs["meta"])
        except (KeyError, TypeError, ValueError):
            raise InputError("--bed", str(path), f"a readable bed file ({rebuild})") from None
        arrays = set(file["arrays"])
    if not isinstance(meta, dict) or meta.get("format") != BED_FORMAT:
        raise InputError("--bed", str(path), "a bed file (this is a soilbin checkpoint of "
                         "another kind, not a prepared bed)")  # fmt: skip
    version = meta.get("version", 1)
    if not isinstance(version, int) or version > BED_VERSION:
        raise InputError("--bed", str(path), f"a bed of format version {BED_VERSION} (this "
                         f"one is version {version}, from a newer soilbin)")  # fmt: skip
    if version < BED_VERSION or "engine" not in meta or "nbr" not in arrays:
        raise InputError("--bed", str(path), "a bed holding the engine's contact history "
                         f"(format version {BED_VERSION}; this one holds particles only, from "
                         f"an older soilbin): {rebuild}")  # fmt: skip
    if not isinstance(meta.get("bed"), dict) or not isinstance(meta.get("report"), dict):
        raise InputError("--bed", str(path), f"a complete bed file ({rebuild})")
    return meta


def check_bed_matches(meta: dict, bed: BedConfig, path: str | os.PathLike) -> None:
    """Refuse a bed file made for another bin, other particles or another soil than *bed*.

    Examples
    --------
    >>> from soilbin.config import BedConfig
    >>> made = {"bed": BedConfig(width=0.4).model_dump(mode="json")}
    >>> check_bed_matches(made, BedConfig(), "bed.h5")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: bed.width = 0.8 is not allowed: must be 0.4 as in the bed ...
    """
    made = meta["bed"]
    wanted = bed.model_dump(mode="json")
    pairs = [(f"bed.{k}", made.get(k), wanted[k]) for k in BED_GEOMETRY]
    soil = made.get("soil", {})
    pairs += [(f"bed.soil.{k}", soil.get(k), v) for k, v in wanted["soil"].items()]
    for field, old, new in pairs:
        if _same(old, new):
            continue
        what = ("a bed prepared with another soil" if field.startswith("bed.soil.") else
                "a bed prepared for another bin or particles")  # fmt: skip
        raise InputError(field, new, f"{old!r} as in the bed file {path} ({what}: prepare one "
                         "for this scenario with soilbin bed prepare, or set the scenario's "
                         "[bed] as the file's)")  # fmt: skip


def _same(a, b) -> bool:
    if isinstance(a, int | float) and isinstance(b, int | float):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def check_output(
    path: str | os.PathLike,
    overwrite: bool = True,
    kind: str = "folder",
    field: str = "--out",
    parents: bool = True,
) -> None:
    """Refuse an output *path* a job could not write at its end: one that exists (unless
    *overwrite*), a folder where a file goes (or the reverse), one whose folder is missing
    (unless the job creates it: *parents*), or whose nearest existing folder is a file or not
    writable.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> check_output(d / "run")
    >>> check_output(d, overwrite=False)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: --out = '...' is not allowed: must be a folder that does not ...
    """
    path = Path(path)
    if path.exists():
        if not overwrite:
            raise InputError(field, str(path), f"a {kind} that does not exist yet (or "
                             "--overwrite)")  # fmt: skip
        if kind == "file" and path.is_dir():
            raise InputError(field, str(path), "a file path (this is a folder)")
        if kind == "folder" and not path.is_dir():
            raise InputError(field, str(path), "a folder path (this is a file)")
    if not parents and not path.parent.is_dir():
        raise InputError(field, str(path), f"a path in an existing folder ({path.parent} does "
                         "not exist)")  # fmt: skip
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(field, str(path), f"a path whose folders can be created ({parent} is "
                         "a file)")  # fmt: skip
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(field, str(path), f"a path in a writable folder ({parent} is not "
                         "writable)")  # fmt: skip


def check_furrow_profile(path: str) -> None:
    """Refuse an ``analysis.furrow_profile`` that the measurement could not read at the end of
    the run (read from the working directory, as ``soilbin run`` does).

    Examples
    --------
    >>> check_furrow_profile("none.csv")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: analysis.furrow_profile = 'none.csv' is not allowed: must be ...
    """
    from soilbin.experiments.subsoiling import measured_profile

    try:
        measured_profile(path)
    except InputError as exc:
        raise InputError("analysis.furrow_profile", path, exc.allowed) from None
    except Exception as exc:  # a table of the wrong shape: still one line
        raise InputError("analysis.furrow_profile", path, f"a pin-profiler CSV ({exc})") from None
