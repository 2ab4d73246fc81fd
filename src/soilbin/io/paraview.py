"""ParaView time series of particles and tool meshes, written with pyevtk.

A :class:`ParaViewWriter` writes into one folder::

    particles_000000.vtu, particles_000001.vtu, ...   particle point clouds (VTK_VERTEX cells)
    <mesh>_000000.vtu, ...                            triangle meshes (VTK_TRIANGLE cells)
    particles.pvd, <mesh>.pvd                         one collection per kind, with the times

Open a ``.pvd`` in ParaView to play the series; show particles with the *Point Gaussian*
representation scaled by ``radius``. Every ``.vtu`` also carries its time (s) as the field array
``TimeValue``. Files are VTK XML unstructured grids with raw appended binary data: pyevtk writes
the XML structure and each data block is written as one contiguous buffer, which keeps large
particle sets fast.
"""

import os
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from pyevtk.evtk import writeBlockSize
from pyevtk.vtk import (
    VtkFile,
    VtkGroup,
    VtkTriangle,
    VtkUnstructuredGrid,
    VtkVertex,
    np_to_vtk,
)

from soilbin.errors import InputError

PARTICLES = "particles"
_NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def _native(name: str, value: object, count: int) -> np.ndarray:
    """A C-contiguous, native-byte-order copy of a per-point or per-cell array."""
    array = np.asarray(value)
    if array.dtype == np.bool_:
        array = array.astype(np.uint8)
    if array.dtype.name not in np_to_vtk:
        raise InputError(f"{name}.dtype", str(array.dtype), "an integer or float32/64 dtype")
    if array.ndim not in (1, 2) or array.shape[0] != count:
        raise InputError(f"{name}.shape", array.shape, f"({count},) or ({count}, k)")
    return np.ascontiguousarray(array, dtype=array.dtype.newbyteorder("="))


def _points(name: str, value: object, rows: str) -> np.ndarray:
    """*value* as native (count, 3) positions, refused as *name* unless shaped (*rows*, 3)."""
    points = np.asarray(value)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"{name}.shape", points.shape, f"({rows}, 3)")
    return _native(name, points, points.shape[0])


def _write_vtu(
    base: Path,
    points: np.ndarray,
    connectivity: np.ndarray,
    offsets: np.ndarray,
    cell_types: np.ndarray,
    time: float,
    point_data: Mapping[str, np.ndarray],
    cell_data: Mapping[str, np.ndarray],
) -> Path:
    """Write a VTK XML unstructured grid; arrays must already be native and contiguous."""
    vtk_file = VtkFile(str(base), VtkUnstructuredGrid)
    blocks: list[np.ndarray] = []

    def declare(name: str, array: np.ndarray) -> None:
        components = 1 if array.ndim == 1 else array.shape[1]
        vtk_file.addHeader(name, array.dtype.name, array.shape[0], components)
        blocks.append(array)

    def declare_section(kind: str, data: Mapping[str, np.ndarray]) -> None:
        if not data:
            return
        scalars = next((n for n, a in data.items() if a.ndim == 1), None)
        vectors = next((n for n, a in data.items() if a.ndim == 2 and a.shape[1] == 3), None)
        vtk_file.openData(kind, scalars=scalars, vectors=vectors)
        for name, array in data.items():
            declare(name, array)
        vtk_file.closeData(kind)

    vtk_file.openGrid()
    # Field arrays need NumberOfTuples, which pyevtk's addHeader does not write.
    time_value = np.array([time], dtype=np.float64)
    vtk_file.openData("Field")
    vtk_file.xml.openElement("DataArray").addAttributes(
        Name="TimeValue",
        NumberOfTuples=1,
        NumberOfComponents=1,
        type="Float64",
        format="appended",
        offset=vtk_file.offset,
    ).closeElement()
    vtk_file.offset += time_value.nbytes + 8
    blocks.append(time_value)
    vtk_file.closeData("Field")
    # Counts as strings: pyevtk tests them for truth, which would refuse an empty piece.
    vtk_file.openPiece(ncells=str(len(cell_types)), npoints=str(len(points)))
    vtk_file.openElement("Points")
    declare("points", points)
    vtk_file.closeElement("Points")
    vtk_file.openElement("Cells")
    declare("connectivity", connectivity)
    declare("offsets", offsets)
    declare("types", cell_types)
    vtk_file.closeElement("Cells")
    declare_section("Point", point_data)
    declare_section("Cell", cell_data)
    vtk_file.closePiece()
    vtk_file.closeGrid()
    vtk_file.openAppendedData()
    stream = vtk_file.xml.stream
    for array in blocks:
        writeBlockSize(stream, array.nbytes)
        stream.write(array.tobytes())
    vtk_file.save()
    return Path(vtk_file.getFileName())


class ParaViewWriter:
    """Write particles and triangle meshes as a ParaView time series.

    Parameters
    ----------
    folder : str or path-like
        Output folder (``vtk/`` in a run folder); created if missing.

    Notes
    -----
    Call :meth:`close` (or use the writer as a context manager) to write the ``.pvd``
    collections; the ``.vtu`` files are complete as soon as each write returns.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    >>> with ParaViewWriter(folder) as writer:
    ...     for step, time in enumerate([0.0, 0.01]):
    ...         _ = writer.write_particles(time, np.full((2, 3), step), [0.004, 0.004])
    ...         _ = writer.write_mesh("shank", time, square, [[0, 1, 2], [0, 2, 3]])
    >>> sorted(path.name for path in folder.glob("*.pvd"))
    ['particles.pvd', 'shank.pvd']
    """

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._series: dict[str, list[tuple[float, Path]]] = {}

    def __enter__(self) -> "ParaViewWriter":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _write_step(
        self,
        series: str,
        time: float,
        points: np.ndarray,
        connectivity: np.ndarray,
        offsets: np.ndarray,
        cell_types: np.ndarray,
        point_data: Mapping[str, np.ndarray],
        cell_data: Mapping[str, np.ndarray],
    ) -> Path:
        """Write the next ``.vtu`` of *series*, at a *time* after its last, and list it."""
        time = float(time)
        entries = self._series.get(series, [])
        if not np.isfinite(time) or (entries and time <= entries[-1][0]):
            after = f" after {entries[-1][0]!r} s" if entries else ""
            raise InputError(f"{series} time", time, f"a finite time{after}")
        base = self.folder / f"{series}_{len(entries):06d}"
        path = _write_vtu(base, points, connectivity, offsets, cell_types, time, point_data,
                          cell_data)  # fmt: skip
        self._series.setdefault(series, []).append((time, path))
        return path

    def write_particles(
        self,
        time: float,
        positions: np.ndarray,
        radii: np.ndarray,
        *,
        velocities: np.ndarray | None = None,
        ids: np.ndarray | None = None,
        materials: np.ndarray | None = None,
        extra: Mapping[str, np.ndarray] | None = None,
    ) -> Path:
        """Write the particles at one time as a point cloud.

        Parameters
        ----------
        time : float
            Simulated time, s; must increase from call to call.
        positions : array_like
            (N, 3) centre positions, m.
        radii : array_like
            (N,) radii, m (point array ``radius``).
        velocities : array_like, optional
            (N, 3) velocities, m/s (point array ``velocity``).
        ids, materials : array_like, optional
            (N,) integers (point arrays ``id`` and ``material``).
        extra : mapping of str to array_like, optional
            More point arrays, each (N,) or (N, k), e.g. ``{"angular_velocity": w}``.

        Returns
        -------
        pathlib.Path
            The file written, ``particles_NNNNNN.vtu``.

        Raises
        ------
        soilbin.errors.InputError
            For a time that does not increase or arrays of the wrong shape or dtype.
        """
        points = _points("positions", positions, "N")
        count = points.shape[0]
        named = {"radius": radii, "velocity": velocities, "id": ids, "material": materials}
        clashes = sorted(set(extra or {}) & set(named))
        if clashes:
            raise InputError(
                "extra names", clashes, "names other than radius, velocity, id, material"
            )
        named.update(extra or {})
        data = {
            name: _native(name, value, count) for name, value in named.items() if value is not None
        }
        if "velocity" in data and data["velocity"].shape != (count, 3):
            raise InputError("velocity.shape", data["velocity"].shape, f"({count}, 3)")
        return self._write_step(
            PARTICLES,
            time,
            points,
            np.arange(count, dtype=np.int64),
            np.arange(1, count + 1, dtype=np.int64),
            np.full(count, VtkVertex.tid, dtype=np.uint8),
            data,
            {},
        )

    def write_mesh(
        self,
        name: str,
        time: float,
        vertices: np.ndarray,
        faces: np.ndarray,
        *,
        point_data: Mapping[str, np.ndarray] | None = None,
        cell_data: Mapping[str, np.ndarray] | None = None,
    ) -> Path:
        """Write a triangle mesh (a tool, a wall) at one time, in its current position.

        Parameters
        ----------
        name : str
            The mesh's series name (letters, digits, ``_``, ``-``, ``.``; not "particles"); it
            names the files and the ``<name>.pvd`` collection.
        time : float
            Simulated time, s; must increase from call to call for this name.
        vertices : array_like
            (V, 3) vertex positions, m.
        faces : array_like
            (F, 3) vertex indices of the triangles, F ≥ 1.
        point_data, cell_data : mapping of str to array_like, optional
            Arrays per vertex ((V,) or (V, k)) and per triangle ((F,) or (F, k)), e.g. the
            contact force on each triangle.

        Returns
        -------
        pathlib.Path
            The file written, ``<name>_NNNNNN.vtu``.

        Raises
        ------
        soilbin.errors.InputError
            For a bad name, a time that does not increase, no faces, or a face index outside
            the vertices.
        """
        if not isinstance(name, str) or not _NAME_PATTERN.fullmatch(name) or name == PARTICLES:
            allowed = "letters, digits, '_', '-', '.' (not 'particles')"
            raise InputError("mesh name", name, allowed)
        points = _points("vertices", vertices, "V")
        triangles = np.asarray(faces)
        if triangles.ndim != 2 or triangles.shape[1] != 3 or triangles.shape[0] == 0:
            raise InputError("faces.shape", triangles.shape, "(F, 3) with F ≥ 1")
        if triangles.dtype.kind not in "iu":
            raise InputError("faces.dtype", str(triangles.dtype), "an integer dtype")
        if triangles.min() < 0 or triangles.max() >= len(points):
            bad = int(triangles.min() if triangles.min() < 0 else triangles.max())
            raise InputError("faces index", bad, f"in [0, {len(points) - 1}]")
        vertex_arrays = {
            key: _native(key, value, len(points)) for key, value in (point_data or {}).items()
        }
        face_arrays = {
            key: _native(key, value, len(triangles)) for key, value in (cell_data or {}).items()
        }
        return self._write_step(
            name,
            time,
            points,
            triangles.astype(np.int64).ravel(),
            np.arange(3, 3 * len(triangles) + 1, 3, dtype=np.int64),
            np.full(len(triangles), VtkTriangle.tid, dtype=np.uint8),
            vertex_arrays,
            face_arrays,
        )

    def close(self) -> list[Path]:
        """Write one ``.pvd`` collection per series (particles and each mesh).

        Returns
        -------
        list of pathlib.Path
            The ``.pvd`` files written; calling again rewrites them.
        """
        written = []
        for series, entries in self._series.items():
            group = VtkGroup(str(self.folder / series))
            for time, path in entries:
                group.addFile(filepath=str(path), sim_time=repr(time))
            group.save()
            written.append(self.folder / f"{series}.pvd")
        return written
