"""Checkpoint files: named NumPy arrays plus JSON metadata, replaced atomically.

A checkpoint is one HDF5 file with a group ``/arrays`` holding one dataset per array (bit-exact,
any shape and dtype, 0-length included) and a JSON string attribute ``meta``. It is written to a
temporary file in the same folder, fsynced and renamed onto the target, so a crash while saving
leaves the previous checkpoint intact.
"""

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from soilbin.errors import InputError
from soilbin.io._atomic import atomic_path
from soilbin.io.runfolder import plain_json

FORMAT_NAME = "soilbin-checkpoint"
FORMAT_VERSION = 1


def _encode_meta(meta: Mapping[str, Any]) -> str:
    try:
        return json.dumps(plain_json(dict(meta), strict=False, arrays=False))
    except (TypeError, ValueError) as error:
        raise InputError("meta", meta, f"a JSON-serialisable mapping ({error})") from None


def _check_arrays(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    checked = {}
    for name, value in arrays.items():
        if not isinstance(name, str) or not name or "/" in name:
            raise InputError("arrays name", name, "a non-empty string without '/'")
        array = np.asarray(value)
        if array.dtype.kind not in "biufc":
            raise InputError(f"arrays[{name!r}].dtype", str(array.dtype), "a numeric or bool dtype")
        checked[name] = array
    return checked


def _write_checkpoint_file(file: h5py.File, arrays: dict[str, np.ndarray], meta_json: str) -> None:
    file.attrs["format"] = FORMAT_NAME
    file.attrs["version"] = FORMAT_VERSION
    file.attrs["meta"] = meta_json
    group = file.create_group("arrays", track_order=True)
    for name, array in arrays.items():
        group.create_dataset(name, data=array)


def save_checkpoint(
    path: str | os.PathLike, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]
) -> Path:
    """Save named arrays and metadata to `path`, atomically replacing any previous checkpoint.

    Parameters
    ----------
    path : str or path-like
        The checkpoint file (HDF5; ``.h5`` by convention). Its folder must exist.
    arrays : mapping of str to numpy.ndarray
        Arrays to store bit-exactly (numeric or bool dtype, any shape, 0-length allowed). Names
        must be non-empty and contain no ``/``.
    meta : mapping
        JSON-serialisable metadata (time in s, step count, settings...); NumPy scalars are
        converted to Python numbers.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    soilbin.errors.InputError
        For a bad array name or dtype, or metadata that JSON cannot encode.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "checkpoint.h5"
    >>> _ = save_checkpoint(path, {"positions": np.zeros((2, 3))}, {"time": 0.5})
    >>> arrays, meta = load_checkpoint(path)
    >>> arrays["positions"].shape, meta["time"]
    ((2, 3), 0.5)
    """
    target = Path(path)
    checked = _check_arrays(arrays)
    meta_json = _encode_meta(meta)
    with atomic_path(target) as tmp:
        with h5py.File(tmp, "w") as file:
            _write_checkpoint_file(file, checked, meta_json)
    return target


def load_checkpoint(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load a checkpoint written by :func:`save_checkpoint`.

    Parameters
    ----------
    path : str or path-like
        The checkpoint file.

    Returns
    -------
    arrays : dict of str to numpy.ndarray
        The arrays, bit-identical to those saved (same dtype and shape).
    meta : dict
        The metadata, decoded from JSON.

    Raises
    ------
    soilbin.errors.InputError
        If the file does not exist or is not a soilbin checkpoint.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "checkpoint.h5"
    >>> _ = save_checkpoint(path, {"ids": np.arange(3)}, {"step": 10})
    >>> arrays, meta = load_checkpoint(path)
    >>> arrays["ids"].tolist(), meta
    ([0, 1, 2], {'step': 10})
    """
    source = Path(path)
    if not source.is_file():
        raise InputError("checkpoint path", str(source), "an existing checkpoint file")
    try:
        file = h5py.File(source, "r")
    except OSError:
        raise InputError("checkpoint path", str(source), "an HDF5 checkpoint file") from None
    with file:
        if file.attrs.get("format") != FORMAT_NAME or "arrays" not in file:
            raise InputError("checkpoint path", str(source), "a file written by save_checkpoint")
        version = int(file.attrs["version"])
        if version > FORMAT_VERSION:
            raise InputError("checkpoint version", version, f"at most {FORMAT_VERSION}")
        meta = json.loads(file.attrs["meta"])
        arrays = {name: np.asarray(dataset[()]) for name, dataset in file["arrays"].items()}
    return arrays, meta
