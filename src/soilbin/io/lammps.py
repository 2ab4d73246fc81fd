"""LAMMPS data files of sphere packings, for side-by-side benchmarks against LAMMPS.

The file is read by ``read_data`` with ``atom_style sphere`` and ``units si``: the values are
SI (m, kg/m³). Each line of the ``Atoms # sphere`` section is ``atom-ID atom-type diameter
density x y z``; ids run from 1 in the order given.
"""

import os
from pathlib import Path

import numpy as np

from soilbin.errors import InputError


def write_lammps_data(
    path: str | os.PathLike,
    positions: np.ndarray,
    radii: np.ndarray,
    density: float | np.ndarray,
    box: np.ndarray,
    *,
    atom_types: np.ndarray | None = None,
) -> Path:
    """Write a LAMMPS data file for ``atom_style sphere``.

    Parameters
    ----------
    path : str or path-like
        The data file.
    positions : array_like
        (N, 3) centre positions, m; each inside the box (lo ≤ x < hi).
    radii : array_like
        (N,) radii, m (written as diameters), each > 0.
    density : float or array_like
        Particle density, kg/m³: one value for all or (N,), each > 0.
    box : array_like
        (3, 2) box bounds ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]``, m, with lo < hi.
    atom_types : array_like, optional
        (N,) LAMMPS atom types, integers ≥ 1 (default: all 1). The header declares
        ``max(atom_types)`` types.

    Returns
    -------
    pathlib.Path
        The data file, ``path``, ready for LAMMPS's ``read_data``.

    Raises
    ------
    soilbin.errors.InputError
        For arrays of the wrong shape, radii or densities ≤ 0, an empty box, particles outside
        the box or atom types < 1.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "bed.data"
    >>> _ = write_lammps_data(path, [[0.0, 0.0, 0.004]], [0.004], 2600.0,
    ...                       [[-0.1, 0.1], [-0.1, 0.1], [0.0, 0.2]])
    >>> print(path.read_text().split("Atoms # sphere")[1].strip())
    1 1 0.008 2600.0 0.0 0.0 0.004
    """
    points = np.asarray(positions, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError("positions.shape", points.shape, "(N, 3)")
    count = len(points)
    radius = np.asarray(radii, dtype=float)
    if radius.shape != (count,):
        raise InputError("radii.shape", radius.shape, f"({count},)")
    if count and not radius.min() > 0:
        raise InputError("radii", float(radius.min()), "> 0 m")
    densities = np.asarray(density, dtype=float)
    if densities.ndim == 0:
        densities = np.full(count, float(densities))
    if densities.shape != (count,):
        raise InputError("density.shape", densities.shape, f"() or ({count},)")
    if count and not densities.min() > 0:
        raise InputError("density", float(densities.min()), "> 0 kg/m³")
    bounds = np.asarray(box, dtype=float)
    if bounds.shape != (3, 2) or not np.all(bounds[:, 0] < bounds[:, 1]):
        raise InputError(
            "box", bounds.tolist(), "[[xlo, xhi], [ylo, yhi], [zlo, zhi]] with lo < hi"
        )
    outside = ~np.all((points >= bounds[:, 0]) & (points < bounds[:, 1]), axis=1)
    if outside.any():
        first = int(np.argmax(outside))
        raise InputError(f"positions[{first}]", points[first].tolist(), "inside the box")
    if atom_types is None:
        types = np.ones(count, dtype=np.int64)
    else:
        types = np.asarray(atom_types)
        if types.shape != (count,) or types.dtype.kind not in "iu":
            raise InputError("atom_types", types.shape, f"({count},) integers")
        if count and types.min() < 1:
            raise InputError("atom_types", int(types.min()), "≥ 1")
    type_count = int(types.max()) if count else 1

    header = [
        "LAMMPS data file for atom_style sphere, units si (m, kg/m^3), written by soilbin",
        "",
        f"{count} atoms",
        f"{type_count} atom types",
        "",
        *(
            f"{lo!r} {hi!r} {axis}lo {axis}hi"
            for axis, (lo, hi) in zip("xyz", bounds.tolist(), strict=True)
        ),
        "",
        "Atoms # sphere",
        "",
    ]
    # Python's float repr is the shortest text that reads back to the same float64.
    rows = zip(
        range(1, count + 1),
        types.tolist(),
        (2.0 * radius).tolist(),
        densities.tolist(),
        *points.T.tolist(),
        strict=True,
    )
    lines = [f"{i} {t} {d!r} {rho!r} {x!r} {y!r} {z!r}\n" for i, t, d, rho, x, y, z in rows]
    target = Path(path)
    with target.open("w") as file:
        file.write("\n".join(header) + "\n")
        file.writelines(lines)
    return target
