"""Run folders that appear only when complete, and the small files a run writes into them.

A run writes into a hidden temporary folder beside its final folder and renames it when it is
complete, so a folder with the final name is always a finished run::

    with run_folder(Path("runs/shank_a")) as tmp:   # tmp = runs/.shank_a.partial-XXXX
        ...                                        # write scenario.toml, snapshots.h5, vtk/ ...
    # now runs/shank_a exists and is_complete(runs/shank_a) is True

On an error the temporary folder is removed. With ``keep_partial_on_error=True`` the run works
in ``runs/.shank_a.partial`` itself (locked while it runs), so that after any interruption — an
error, Ctrl-C, a killed process, a power cut — the next ``run_folder(...,
keep_partial_on_error=True)`` resumes in it (from the checkpoint the run left there).

:func:`run_test_in_folder` runs a virtual test (repose, packing) into such a folder,
:func:`plain_json` is the one way soilbin makes results strict JSON (NumPy scalars plain,
non-finite numbers null), and :func:`write_json` writes such a document atomically.
"""

import json
import math
import os
import shutil
import tempfile
import uuid
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from soilbin.errors import InputError
from soilbin.io._atomic import atomic_path, fsync_directory

COMPLETE_MARKER = ".complete"
LOCK_FILE = ".lock"
METRICS_FILE = "metrics.json"


def partial_dir(final_dir: str | os.PathLike) -> Path:
    """The folder an interrupted run is kept in: ``<parent>/.<name>.partial``.

    Examples
    --------
    >>> partial_dir("runs/shank_a").as_posix()
    'runs/.shank_a.partial'
    """
    final = Path(final_dir)
    return final.parent / f".{final.name}.partial"


def is_complete(run_dir: str | os.PathLike, marker: str = COMPLETE_MARKER) -> bool:
    """True when `run_dir` is a finished run folder: it holds its *marker* file, and a
    ``.json`` marker reads as JSON.

    A :class:`RunFolder` marks itself with ``.complete``; a study's run and bed folders are
    marked by their ``metrics.json`` and ``bed.json``, written last before the rename.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> final = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> with run_folder(final) as tmp:
    ...     is_complete(tmp)
    False
    >>> is_complete(final), is_complete(final, "metrics.json")
    (True, False)
    """
    path = Path(run_dir) / marker
    if not path.is_file():
        return False
    if path.suffix != ".json":
        return True
    try:
        json.loads(path.read_text())
    except (OSError, ValueError):
        return False
    return True


class RunFolder:
    """Context manager: yield a temporary folder, rename it to `final_dir` on success.

    Parameters
    ----------
    final_dir : str or path-like
        The run's folder; its parent is created if missing.
    overwrite : bool, optional
        Replace an existing `final_dir` when the run completes (default False: an existing
        `final_dir` is refused before the run starts).
    keep_partial_on_error : bool, optional
        On an error keep the temporary folder as :func:`partial_dir` instead of removing it, and
        on entry resume in such a kept folder if there is one (default False).

    Attributes
    ----------
    final_dir : pathlib.Path
        The final folder.
    path : pathlib.Path or None
        The temporary folder while the block runs.
    resumed : bool
        True when the block runs in a folder kept by an earlier interrupted run.

    Raises
    ------
    soilbin.errors.InputError
        When `final_dir` exists and `overwrite` is False.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> final = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> folder = RunFolder(final, keep_partial_on_error=True)
    >>> try:
    ...     with folder as tmp:
    ...         _ = (tmp / "checkpoint.h5").write_bytes(b"state")
    ...         raise RuntimeError("power cut")
    ... except RuntimeError:
    ...     pass
    >>> with RunFolder(final, keep_partial_on_error=True) as tmp:
    ...     (tmp / "checkpoint.h5").read_bytes()
    b'state'
    >>> sorted(p.name for p in final.iterdir())
    ['.complete', 'checkpoint.h5']
    """

    def __init__(
        self,
        final_dir: str | os.PathLike,
        *,
        overwrite: bool = False,
        keep_partial_on_error: bool = False,
    ):
        self.final_dir = Path(final_dir)
        self.overwrite = overwrite
        self.keep_partial_on_error = keep_partial_on_error
        self.path: Path | None = None
        self.resumed = False

    def _refuse_existing(self, kept_in: Path | None = None) -> None:
        allowed = "a folder that does not exist yet (or overwrite=True)"
        if kept_in is not None:
            allowed += f"; the finished run is kept in {kept_in}"
        raise InputError("run folder", str(self.final_dir), allowed)

    def __enter__(self) -> Path:
        final = self.final_dir
        if final.exists() and not self.overwrite:
            self._refuse_existing()
        final.parent.mkdir(parents=True, exist_ok=True)
        self.resumed = False
        if self.keep_partial_on_error:
            # work in the kept folder itself, so that an interruption of any kind (an error, a
            # signal, a power cut) leaves it where the next run resumes
            tmp = partial_dir(final)
            self.resumed = tmp.is_dir()
            tmp.mkdir(exist_ok=True)
            self._lock = _lock_folder(tmp)
        else:
            tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.partial-", dir=final.parent))
        self.path = tmp
        return tmp

    def __exit__(self, exc_type: type[BaseException] | None, *exc_info: object) -> None:
        tmp, final = self.path, self.final_dir
        assert tmp is not None
        self.path = None
        lock = getattr(self, "_lock", None)
        try:
            if exc_type is not None:
                if not self.keep_partial_on_error:
                    shutil.rmtree(tmp, ignore_errors=True)
                return
            (tmp / LOCK_FILE).unlink(missing_ok=True)
            (tmp / COMPLETE_MARKER).write_text(datetime.now(UTC).isoformat() + "\n")
            replaced = None
            if final.exists():
                if not self.overwrite:
                    self._refuse_existing(kept_in=tmp)
                replaced = final.parent / f".{final.name}.replaced-{uuid.uuid4().hex[:8]}"
                os.rename(final, replaced)
            os.rename(tmp, final)
            fsync_directory(final.parent)
            if replaced is not None:
                shutil.rmtree(replaced, ignore_errors=True)
        finally:
            if lock is not None:
                lock.close()
                self._lock = None


def _lock_folder(folder: Path):
    """Hold an exclusive lock on *folder* (POSIX), refusing a second process resuming it."""
    handle = open(folder / LOCK_FILE, "w")  # held until the run ends
    if os.name == "posix":
        import fcntl

        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            raise InputError("run folder", str(folder),
                             "not in use by another running soilbin process") from None  # fmt: skip
    return handle


def run_folder(
    final_dir: str | os.PathLike, *, overwrite: bool = False, keep_partial_on_error: bool = False
) -> RunFolder:
    """A :class:`RunFolder` for `final_dir`: ``with run_folder(final_dir) as tmp: ...``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> final = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> with run_folder(final) as tmp:
    ...     _ = (tmp / "forces.csv").write_text("time,draft_force\\n")
    >>> (final / "forces.csv").exists()
    True
    """
    return RunFolder(final_dir, overwrite=overwrite, keep_partial_on_error=keep_partial_on_error)


def _json_value(name: str, value: Any) -> Any:
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Sequence):
        return [_json_value(name, item) for item in value]
    raise InputError(f"metrics[{name!r}]", value, "a number, string, bool, None or list of them")


def write_metrics(
    run_dir: str | os.PathLike, metrics: Mapping[str, Any], units: Mapping[str, str]
) -> Path:
    """Write ``metrics.json`` into a run folder: every metric as a top-level key, plus a
    ``units`` map (so ``json.load(f)["draft_force"]`` is the value in SI).

    Parameters
    ----------
    run_dir : str or path-like
        The run folder (the temporary one while the run is going).
    metrics : mapping of str to value
        Scalar results in SI units (numbers, strings, bools, None, or lists of them; NumPy
        scalars and arrays are converted). Non-finite numbers are written as ``null``.
    units : mapping of str to str
        The unit of every metric ("1" for dimensionless), and of nothing else.

    Returns
    -------
    pathlib.Path
        The file written (atomically).

    Raises
    ------
    soilbin.errors.InputError
        For a metric without a unit, a unit without a metric, or a value JSON cannot hold.

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> _ = write_metrics(folder, {"draft_force": 1234.5}, {"draft_force": "N"})
    >>> read_metrics(folder)
    ({'draft_force': 1234.5}, {'draft_force': 'N'})
    """
    missing = [name for name in metrics if name not in units]
    if missing:
        raise InputError("units", missing, "a unit for every metric")
    extra = [name for name in units if name not in metrics]
    if extra:
        raise InputError("units", extra, "units of given metrics only")
    if "units" in metrics:
        raise InputError("metrics", "units", "metric names other than 'units'")
    document = {str(name): _json_value(name, value) for name, value in metrics.items()}
    document["units"] = {str(name): str(unit) for name, unit in units.items()}
    path = Path(run_dir) / METRICS_FILE
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(document, indent=2, allow_nan=False) + "\n")
    return path


def read_metrics(run_dir: str | os.PathLike) -> tuple[dict[str, Any], dict[str, str]]:
    """Read ``metrics.json`` from a run folder; returns ``(metrics, units)``.

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.mkdtemp()
    >>> _ = write_metrics(folder, {"ridge_height": 0.031}, {"ridge_height": "m"})
    >>> read_metrics(folder)[1]
    {'ridge_height': 'm'}
    """
    path = Path(run_dir) / METRICS_FILE
    if not path.is_file():
        raise InputError("metrics file", str(path), "an existing metrics.json")
    document = json.loads(path.read_text())
    units = document.pop("units")
    return document, units


def plain_json(value, strict: bool = True, arrays: bool = True):
    """*value* with NumPy scalars and (if *arrays*) arrays made plain Python numbers and
    lists, paths made strings and, if *strict*, non-finite floats made None (strict JSON): the
    one JSON encoding of soilbin's results. Any other type raises ``TypeError``.
    ``strict=False, arrays=False`` keeps NaN and ±inf (as Python's ``json`` writes them) and
    refuses arrays, for metadata that must read back unchanged (checkpoints).

    Examples
    --------
    >>> plain_json({"a": [np.float64(1.5), float("nan")], "b": np.arange(2)})
    {'a': [1.5, None], 'b': [0, 1]}
    >>> plain_json([np.float32(np.inf)], strict=False)
    [inf]
    """
    if isinstance(value, dict):
        return {str(k): plain_json(v, strict, arrays) for k, v in value.items()}
    if isinstance(value, np.ndarray) and arrays:
        value = value.tolist()
    if isinstance(value, list | tuple):
        return [plain_json(v, strict, arrays) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    if value is not None and not isinstance(value, str | int | float):
        raise TypeError(f"a value of type {type(value).__name__} is not JSON-serialisable")
    if strict and isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_text_atomically(path: str | os.PathLike, text: str) -> Path:
    """Write *text* to *path* (its folder created) so that the file is either the old one or
    the whole new one, never a partial write.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = write_text_atomically(pathlib.Path(tempfile.mkdtemp()) / "a" / "note.txt", "soil")
    >>> path.read_text()
    'soil'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def write_json(path: str | os.PathLike, document: Any) -> Path:
    """Write *document* as indented strict JSON (:func:`plain_json`), atomically.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = write_json(pathlib.Path(tempfile.mkdtemp()) / "c.json", {"error": float("nan")})
    >>> json.loads(path.read_text())
    {'error': None}
    """
    return write_text_atomically(path, json.dumps(plain_json(document), indent=2) + "\n")


def run_test_in_folder(
    scenario, run_test, document_file: str, out_dir: str | Path,
    source: str | Path | None = None, overwrite: bool = False,
):  # fmt: skip
    """Run a virtual test into a run folder that appears only when complete.

    The folder holds ``scenario.toml`` (a copy of *source* when given), ``metrics.json``,
    *document_file* (the scenario's name, the scenario and the result, as strict JSON) and what
    *run_test* writes.

    Parameters
    ----------
    scenario : pydantic model
        The test's scenario, with a ``name``.
    run_test : callable
        ``run_test(folder)``: runs the test, may write more files into the (temporary) run
        folder, and returns the result, an object with ``metrics()`` (values and units) and
        ``to_dict()``.
    document_file : str
        Name of the JSON document, e.g. ``pile.json``.
    out_dir, source, overwrite
        The run folder, the scenario file and whether an existing folder is replaced.

    Returns
    -------
    (pathlib.Path, result)
        The run folder and what *run_test* returned.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from pydantic import BaseModel
    >>> class Scenario(BaseModel):
    ...     name: str = "repose"
    >>> class Result:
    ...     def metrics(self):
    ...         return {"pile_height": 0.05}, {"pile_height": "m"}
    ...     def to_dict(self):
    ...         return {"pile_height": 0.05}
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> folder, _ = run_test_in_folder(Scenario(), lambda f: Result(), "pile.json", out)
    >>> sorted(p.name for p in folder.iterdir())
    ['.complete', 'metrics.json', 'pile.json']
    """
    with run_folder(out_dir, overwrite=overwrite) as tmp:
        if source is not None:
            shutil.copyfile(source, tmp / "scenario.toml")
        result = run_test(tmp)
        write_metrics(tmp, *result.metrics())
        document = {"name": scenario.name, "scenario": scenario.model_dump(), **result.to_dict()}
        (tmp / document_file).write_text(json.dumps(plain_json(document), indent=2) + "\n")
    return Path(out_dir), result


def write_time_series_csv(path: str | os.PathLike, columns: Mapping[str, np.ndarray]) -> Path:
    """Write equal-length columns (e.g. ``forces.csv``: time and forces) as CSV, atomically.

    Parameters
    ----------
    path : str or path-like
        The CSV file.
    columns : mapping of str to array_like
        Column name to 1-D values, all the same length, SI units (name the quantity, e.g.
        ``time``, ``draft_force``; the values round-trip exactly).

    Returns
    -------
    pathlib.Path
        The CSV file, ``path``, one column per name.

    Raises
    ------
    soilbin.errors.InputError
        For no columns, a column that is not 1-D, or columns of different lengths.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "forces.csv"
    >>> _ = write_time_series_csv(path, {"time": [0.0, 0.001], "draft_force": [0.0, 12.5]})
    >>> print(path.read_text(), end="")
    time,draft_force
    0.0,0.0
    0.001,12.5
    """
    if not columns:
        raise InputError("columns", dict(columns), "at least one column")
    arrays = {str(name): np.asarray(values) for name, values in columns.items()}
    length = None
    for name, array in arrays.items():
        if array.ndim != 1:
            raise InputError(f"columns[{name!r}].shape", array.shape, "a 1-D column")
        length = len(array) if length is None else length
        if len(array) != length:
            raise InputError(f"columns[{name!r}] length", len(array), f"{length}, like the first")
    target = Path(path)
    with atomic_path(target) as tmp:
        pd.DataFrame(arrays).to_csv(tmp, index=False, na_rep="nan")
    return target


def read_time_series_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_time_series_csv` back into columns.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "forces.csv"
    >>> _ = write_time_series_csv(path, {"time": [0.0, 0.1], "contact_count": [3, 4]})
    >>> read_time_series_csv(path)["contact_count"].tolist()
    [3, 4]
    """
    source = Path(path)
    if not source.is_file():
        raise InputError("time series path", str(source), "an existing CSV file")
    # Read text and let NumPy parse it: exact for every float whatever the pandas version.
    frame = pd.read_csv(source, dtype=str, keep_default_na=False)
    columns = {}
    for name in frame.columns:
        text = frame[name].to_numpy(dtype=str)
        try:
            columns[str(name)] = text.astype(np.int64)
        except ValueError:
            columns[str(name)] = text.astype(np.float64)
    return columns
