"""Particle snapshots: one HDF5 file, one group per snapshot.

Layout (readable with any HDF5 tool, no soilbin needed)::

    /                       attrs: format = "soilbin-snapshots", version = 1
    /snapshots/000000       attrs: time (s), time_units = "s"
        positions           (N, 3) float, units "m"
        velocities          (N, 3) float, units "m/s"
        angular_velocities  (N, 3) float, units "rad/s"
        radii               (N,)   float, units "m"
        ids                 (N,)   int,   units "1"
        materials           (N,)   int,   units "1"
        extra/<name>        (N, ...) optional extra per-particle arrays, units as given
    /snapshots/000001       ...

The particle count N may change from one snapshot to the next (particles deleted); ``ids`` tie
particles across snapshots.
"""

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import h5py
import numpy as np

from soilbin.errors import InputError

FORMAT_NAME = "soilbin-snapshots"
FORMAT_VERSION = 1
INDEX_DIGITS = 6
COMPRESSIONS = (None, "gzip", "lzf")

#: Units of the standard per-particle arrays (SI; "1" is dimensionless).
SNAPSHOT_UNITS = MappingProxyType(
    {
        "positions": "m",
        "velocities": "m/s",
        "angular_velocities": "rad/s",
        "radii": "m",
        "ids": "1",
        "materials": "1",
    }
)
_VECTORS = ("positions", "velocities", "angular_velocities")
_INTEGERS = ("ids", "materials")


@dataclass(frozen=True)
class Snapshot:
    """The particles at one time. Arrays are read-only.

    Attributes
    ----------
    index : int
        Position of the snapshot in its file (0, 1, ...).
    time : float
        Simulated time, s.
    positions, velocities, angular_velocities : numpy.ndarray
        (N, 3) centre positions (m), velocities (m/s) and angular velocities (rad/s).
    radii : numpy.ndarray
        (N,) radii, m.
    ids, materials : numpy.ndarray
        (N,) integer particle ids and material ids.
    extra : mapping of str to numpy.ndarray
        Optional extra per-particle arrays, first dimension N.
    extra_units : mapping of str to str
        Units of the extra arrays.
    """

    index: int
    time: float
    positions: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    radii: np.ndarray
    ids: np.ndarray
    materials: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
    extra_units: Mapping[str, str] = field(default_factory=dict)

    @property
    def particle_count(self) -> int:
        """Number of particles N."""
        return int(self.radii.shape[0])


def _check_particle_arrays(arrays: dict[str, np.ndarray]) -> int:
    count = arrays["positions"].shape[0] if arrays["positions"].ndim == 2 else -1
    for name, array in arrays.items():
        expected = (count, 3) if name in _VECTORS else (count,)
        if count < 0 or array.shape != expected:
            shape = "(N, 3)" if name in _VECTORS else "(N,)"
            raise InputError(f"{name}.shape", array.shape, f"{shape} with one N for all arrays")
        if name in _INTEGERS and array.dtype.kind not in "iu":
            raise InputError(f"{name}.dtype", str(array.dtype), "an integer dtype")
        if name not in _INTEGERS and array.dtype.kind != "f":
            raise InputError(f"{name}.dtype", str(array.dtype), "a floating-point dtype")
    return count


class SnapshotWriter:
    """Append particle snapshots to one HDF5 file.

    Parameters
    ----------
    path : str or path-like
        The HDF5 file (``snapshots.h5`` in a run folder).
    append : bool, optional
        False (default) starts a new file, replacing any existing one; True continues an
        existing snapshot file (after a restart), numbering on from its last snapshot.
    compression : {None, "gzip", "lzf"}, optional
        HDF5 compression of the arrays; None (default) is fastest.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "snapshots.h5"
    >>> def state(n):
    ...     zeros = np.zeros((n, 3))
    ...     return zeros, zeros, zeros, np.full(n, 0.004), np.arange(n), np.zeros(n, int)
    >>> with SnapshotWriter(path) as writer:
    ...     writer.write(0.0, *state(2))
    ...     writer.write(0.1, *state(1))
    0
    1
    >>> [(s.time, s.particle_count) for s in read_snapshots(path)]
    [(0.0, 2), (0.1, 1)]
    """

    def __init__(
        self, path: str | os.PathLike, *, append: bool = False, compression: str | None = None
    ):
        if compression not in COMPRESSIONS:
            raise InputError("compression", compression, "one of None, 'gzip', 'lzf'")
        self.path = Path(path)
        self.compression = compression
        if append and self.path.exists():
            self._file = _open_snapshot_file(self.path, "a")
        else:
            self._file = h5py.File(self.path, "w")
            self._file.attrs["format"] = FORMAT_NAME
            self._file.attrs["version"] = FORMAT_VERSION
            self._file.create_group("snapshots")
        self._group = self._file["snapshots"]
        self._find_last()

    def __enter__(self) -> "SnapshotWriter":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._file.id.valid:
            self._file.close()

    @property
    def count(self) -> int:
        """Number of snapshots in the file."""
        return len(self._group)

    @property
    def last_time(self) -> float | None:
        """Time of the last snapshot in the file, s (None when there is none)."""
        return self._last_time

    def write(
        self,
        time: float,
        positions: np.ndarray,
        velocities: np.ndarray,
        angular_velocities: np.ndarray,
        radii: np.ndarray,
        ids: np.ndarray,
        materials: np.ndarray,
        *,
        extra: Mapping[str, np.ndarray] | None = None,
        extra_units: Mapping[str, str] | None = None,
    ) -> int:
        """Append one snapshot and flush it to disk.

        Parameters
        ----------
        time : float
            Simulated time, s; must exceed the previous snapshot's time.
        positions, velocities, angular_velocities : array_like
            (N, 3) floats: m, m/s, rad/s.
        radii : array_like
            (N,) floats, m.
        ids, materials : array_like
            (N,) integers.
        extra : mapping of str to array_like, optional
            More per-particle arrays (first dimension N), e.g. ``{"contact_count": ...}``.
        extra_units : mapping of str to str, optional
            Units of the extra arrays ("1" when missing).

        Returns
        -------
        int
            The index of the snapshot written.

        Raises
        ------
        soilbin.errors.InputError
            For a time that does not increase, a non-finite time, or arrays of the wrong shape or
            dtype.
        """
        time = float(time)
        last = self.last_time
        if not np.isfinite(time) or (last is not None and time <= last):
            after = "a finite time" if last is None else f"a finite time after {last!r} s"
            raise InputError("time", time, after)
        arrays = {
            "positions": np.asarray(positions),
            "velocities": np.asarray(velocities),
            "angular_velocities": np.asarray(angular_velocities),
            "radii": np.asarray(radii),
            "ids": np.asarray(ids),
            "materials": np.asarray(materials),
        }
        count = _check_particle_arrays(arrays)
        extra_arrays = {name: np.asarray(value) for name, value in (extra or {}).items()}
        for name, array in extra_arrays.items():
            if "/" in name or not name:
                raise InputError("extra name", name, "a non-empty string without '/'")
            if array.ndim == 0 or array.shape[0] != count:
                raise InputError(f"extra[{name!r}].shape", array.shape, f"({count}, ...)")
        units = dict(extra_units or {})
        unknown = set(units) - set(extra_arrays)
        if unknown:
            raise InputError("extra_units", sorted(unknown), "names of the extra arrays")

        index = self._next_index
        group = self._group.create_group(f"{index:0{INDEX_DIGITS}d}")
        group.attrs["time"] = time
        group.attrs["time_units"] = "s"
        for name, array in arrays.items():
            self._create(group, name, array).attrs["units"] = SNAPSHOT_UNITS[name]
        if extra_arrays:
            extra_group = group.create_group("extra", track_order=True)
            for name, array in extra_arrays.items():
                self._create(extra_group, name, array).attrs["units"] = units.get(name, "1")
        self._file.flush()
        self._last_time, self._next_index = time, index + 1
        return index

    def discard_after(self, time: float) -> int:
        """Delete the snapshots later than `time` (s), e.g. those written after the checkpoint
        a run restarts from. Returns how many were deleted."""
        late = [name for name in self._group if self._group[name].attrs["time"] > time]
        for name in late:
            del self._group[name]
        self._file.flush()
        self._find_last()
        return len(late)

    def _find_last(self) -> None:
        names = sorted(self._group, key=int)
        self._last_time = float(self._group[names[-1]].attrs["time"]) if names else None
        self._next_index = int(names[-1]) + 1 if names else 0

    def _create(self, group: h5py.Group, name: str, array: np.ndarray) -> h5py.Dataset:
        compression = self.compression if array.size else None
        return group.create_dataset(name, data=array, compression=compression)


def _open_snapshot_file(path: Path, mode: str) -> h5py.File:
    if not path.is_file():
        raise InputError("snapshot path", str(path), "an existing snapshot file")
    try:
        file = h5py.File(path, mode)
    except OSError:
        raise InputError("snapshot path", str(path), "an HDF5 snapshot file") from None
    if file.attrs.get("format") != FORMAT_NAME or "snapshots" not in file:
        file.close()
        raise InputError("snapshot path", str(path), "a file written by SnapshotWriter")
    return file


def _read_group(index: int, group: h5py.Group) -> Snapshot:
    def frozen(dataset: h5py.Dataset) -> np.ndarray:
        array = dataset[()]
        array.setflags(write=False)
        return array

    extra = {name: frozen(d) for name, d in group["extra"].items()} if "extra" in group else {}
    extra_units = {name: str(group["extra"][name].attrs["units"]) for name in extra}
    return Snapshot(
        index=index,
        time=float(group.attrs["time"]),
        **{name: frozen(group[name]) for name in SNAPSHOT_UNITS},
        extra=MappingProxyType(extra),
        extra_units=MappingProxyType(extra_units),
    )


def read_snapshot_times(path: str | os.PathLike) -> np.ndarray:
    """Times of all snapshots in a file, s, in file order.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "snapshots.h5"
    >>> with SnapshotWriter(path) as writer:
    ...     for t in (0.0, 0.5):
    ...         _ = writer.write(t, *[np.zeros((1, 3))] * 3, [0.004], [7], [0])
    >>> read_snapshot_times(path).tolist()
    [0.0, 0.5]
    """
    with _open_snapshot_file(Path(path), "r") as file:
        group = file["snapshots"]
        return np.array([group[name].attrs["time"] for name in sorted(group, key=int)], dtype=float)


def read_snapshots(path: str | os.PathLike) -> list[Snapshot]:
    """All snapshots in a file, in order.

    Parameters
    ----------
    path : str or path-like
        A file written by :class:`SnapshotWriter`.

    Returns
    -------
    list of Snapshot

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "snapshots.h5"
    >>> with SnapshotWriter(path) as writer:
    ...     _ = writer.write(0.2, *[np.ones((3, 3))] * 3, np.full(3, 0.004), [1, 2, 3], [0, 0, 1])
    >>> [s.ids.tolist() for s in read_snapshots(path)]
    [[1, 2, 3]]
    """
    with _open_snapshot_file(Path(path), "r") as file:
        group = file["snapshots"]
        return [_read_group(i, group[name]) for i, name in enumerate(sorted(group, key=int))]


def read_snapshot(path: str | os.PathLike, index_or_time: int | float) -> Snapshot:
    """One snapshot, by index (an int; negative counts from the end) or by time (a float, s).

    A time selects the snapshot nearest to it; times outside the recorded range are refused.

    Parameters
    ----------
    path : str or path-like
        A file written by :class:`SnapshotWriter`.
    index_or_time : int or float
        Snapshot index, or simulated time in s.

    Returns
    -------
    Snapshot

    Raises
    ------
    soilbin.errors.InputError
        For an index or time outside the file.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "snapshots.h5"
    >>> with SnapshotWriter(path) as writer:
    ...     for t in (0.0, 0.1, 0.2):
    ...         _ = writer.write(t, *[np.zeros((1, 3))] * 3, [0.004], [0], [0])
    >>> read_snapshot(path, -1).time, read_snapshot(path, 0.11).index
    (0.2, 1)
    """
    with _open_snapshot_file(Path(path), "r") as file:
        group = file["snapshots"]
        names = sorted(group, key=int)
        if isinstance(index_or_time, bool) or not isinstance(
            index_or_time, int | float | np.integer | np.floating
        ):
            raise InputError("index_or_time", index_or_time, "an int index or a float time in s")
        if isinstance(index_or_time, int | np.integer):
            index = int(index_or_time)
            if not -len(names) <= index < len(names):
                raise InputError("snapshot index", index, f"in [{-len(names)}, {len(names)})")
            index %= len(names)
        else:
            times = np.array([group[name].attrs["time"] for name in names], dtype=float)
            time = float(index_or_time)
            if not names:
                raise InputError("snapshot time", time, "a time in a file with snapshots")
            slack = 1e-9 * (1.0 + abs(times[-1]))
            if not times[0] - slack <= time <= times[-1] + slack:
                raise InputError("snapshot time", time, f"in [{times[0]!r}, {times[-1]!r}] s")
            index = int(np.argmin(np.abs(times - time)))
        return _read_group(index, group[names[index]])
