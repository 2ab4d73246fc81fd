import doctest
import os

import h5py
import numpy as np
import pytest

import soilbin.io.checkpoint as checkpoint
from soilbin.errors import InputError
from soilbin.io.checkpoint import load_checkpoint, save_checkpoint


def _arrays():
    rng = np.random.default_rng(7)
    return {
        "positions": rng.normal(size=(50, 3)),
        "radius": rng.uniform(0.0038, 0.0042, size=50),
        "ids": np.arange(50, dtype=np.int64),
        "material": rng.integers(0, 3, size=50, dtype=np.int32),
        "history": rng.normal(size=(50, 16, 3)),
        "empty_vectors": np.zeros((0, 3)),
        "empty_ints": np.zeros(0, dtype=np.int64),
        "time_step": np.float64(1.25e-6),
        "active": rng.random(50) > 0.5,
        "special": np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324, np.finfo(float).max]),
    }


def test_round_trip_is_bit_exact(tmp_path):
    arrays = _arrays()
    meta = {"time": 0.123456789, "step": np.int64(98765), "law": "hscm", "nested": {"a": [1, 2]}}
    save_checkpoint(tmp_path / "c.h5", arrays, meta)
    loaded, loaded_meta = load_checkpoint(tmp_path / "c.h5")
    assert list(loaded) == list(arrays)
    for name, array in arrays.items():
        array = np.asarray(array)
        assert loaded[name].dtype == array.dtype, name
        assert loaded[name].shape == array.shape, name
        assert loaded[name].tobytes() == array.tobytes(), name
    assert loaded_meta == {
        "time": 0.123456789,
        "step": 98765,
        "law": "hscm",
        "nested": {"a": [1, 2]},
    }


def test_save_replaces_previous_checkpoint(tmp_path):
    path = tmp_path / "c.h5"
    save_checkpoint(path, {"x": np.ones(3)}, {"step": 1})
    save_checkpoint(path, {"y": np.zeros(2)}, {"step": 2})
    arrays, meta = load_checkpoint(path)
    assert list(arrays) == ["y"] and meta == {"step": 2}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.h5"]


def test_interrupted_write_keeps_previous_checkpoint_and_no_temp_file(tmp_path, monkeypatch):
    path = tmp_path / "c.h5"
    save_checkpoint(path, {"x": np.arange(4.0)}, {"step": 1})
    original = checkpoint._write_checkpoint_file

    def write_half_then_fail(file, arrays, meta_json):
        original(file, dict(list(arrays.items())[:1]), meta_json)
        raise KeyboardInterrupt

    monkeypatch.setattr(checkpoint, "_write_checkpoint_file", write_half_then_fail)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(path, {"x": np.zeros(4), "y": np.ones(2)}, {"step": 2})
    arrays, meta = load_checkpoint(path)
    assert meta == {"step": 1}
    np.testing.assert_array_equal(arrays["x"], np.arange(4.0))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.h5"]


def test_failure_at_rename_leaves_no_temp_file(tmp_path, monkeypatch):
    path = tmp_path / "c.h5"

    def failing_replace(src, dst):
        raise OSError("disk gone")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk gone"):
        save_checkpoint(path, {"x": np.ones(2)}, {})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("arrays", "meta", "field"),
    [
        ({"a/b": np.ones(2)}, {}, "arrays name"),
        ({"": np.ones(2)}, {}, "arrays name"),
        ({"names": np.array(["a", "b"])}, {}, "arrays['names'].dtype"),
        ({"x": np.ones(2)}, {"array": np.ones(2)}, "meta"),
        ({"x": np.ones(2)}, {"bad": {1, 2}}, "meta"),
    ],
)
def test_bad_input_is_refused_before_writing(tmp_path, arrays, meta, field):
    with pytest.raises(InputError) as error:
        save_checkpoint(tmp_path / "c.h5", arrays, meta)
    assert error.value.field == field
    assert list(tmp_path.iterdir()) == []


def test_load_refuses_missing_and_foreign_files(tmp_path):
    with pytest.raises(InputError, match="an existing checkpoint file"):
        load_checkpoint(tmp_path / "missing.h5")
    (tmp_path / "text.h5").write_text("not hdf5")
    with pytest.raises(InputError, match="an HDF5 checkpoint file"):
        load_checkpoint(tmp_path / "text.h5")
    with h5py.File(tmp_path / "other.h5", "w") as file:
        file["x"] = np.ones(2)
    with pytest.raises(InputError, match="written by save_checkpoint"):
        load_checkpoint(tmp_path / "other.h5")


def test_docstring_examples_run():
    result = doctest.testmod(checkpoint)
    assert result.attempted > 0 and result.failed == 0
