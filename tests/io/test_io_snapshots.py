import doctest

import h5py
import numpy as np
import pytest

import soilbin.io.snapshots as snapshots
from soilbin.errors import InputError
from soilbin.io.snapshots import (
    SNAPSHOT_UNITS,
    Snapshot,
    SnapshotWriter,
    read_snapshot,
    read_snapshot_times,
    read_snapshots,
)


def _state(count, seed):
    rng = np.random.default_rng(seed)
    return {
        "positions": rng.normal(size=(count, 3)),
        "velocities": rng.normal(size=(count, 3)),
        "angular_velocities": rng.normal(size=(count, 3)),
        "radii": rng.uniform(0.0038, 0.0042, size=count),
        "ids": np.arange(100, 100 + count, dtype=np.int64),
        "materials": rng.integers(0, 2, size=count, dtype=np.int32),
    }


@pytest.mark.parametrize("compression", [None, "gzip", "lzf"])
def test_round_trip_with_changing_particle_count(tmp_path, compression):
    path = tmp_path / "snapshots.h5"
    states = [(0.0, _state(20, 1)), (0.05, _state(17, 2)), (0.1, _state(0, 3))]
    with SnapshotWriter(path, compression=compression) as writer:
        for time, state in states:
            writer.write(time, **state)
        assert writer.count == 3 and writer.last_time == 0.1
    loaded = read_snapshots(path)
    assert [s.index for s in loaded] == [0, 1, 2]
    for snapshot, (time, state) in zip(loaded, states, strict=True):
        assert isinstance(snapshot, Snapshot)
        assert snapshot.time == time
        assert snapshot.particle_count == len(state["radii"])
        for name, array in state.items():
            got = getattr(snapshot, name)
            assert got.dtype == array.dtype and got.shape == array.shape
            np.testing.assert_array_equal(got, array)
    np.testing.assert_array_equal(read_snapshot_times(path), [0.0, 0.05, 0.1])


def test_units_and_layout_are_readable_without_soilbin(tmp_path):
    path = tmp_path / "snapshots.h5"
    with SnapshotWriter(path) as writer:
        writer.write(
            0.25,
            **_state(4, 0),
            extra={"contact_count": np.arange(4)},
            extra_units={"contact_count": "1"},
        )
        writer.write(0.5, **_state(3, 0), extra={"speed": np.ones(3)})
    with h5py.File(path, "r") as file:
        group = file["/snapshots/000000"]
        assert group.attrs["time"] == 0.25 and group.attrs["time_units"] == "s"
        assert {name: group[name].attrs["units"] for name in SNAPSHOT_UNITS} == dict(SNAPSHOT_UNITS)
        assert group["positions"].shape == (4, 3)
        assert file["/snapshots/000001/extra/speed"].attrs["units"] == "1"
    first = read_snapshot(path, 0)
    np.testing.assert_array_equal(first.extra["contact_count"], np.arange(4))
    assert first.extra_units == {"contact_count": "1"}
    assert read_snapshot(path, 1).extra_units == {"speed": "1"}


def test_snapshot_is_frozen_and_read_only(tmp_path):
    path = tmp_path / "snapshots.h5"
    with SnapshotWriter(path) as writer:
        writer.write(0.0, **_state(2, 0))
    snapshot = read_snapshot(path, 0)
    with pytest.raises(AttributeError):
        snapshot.time = 1.0
    with pytest.raises(ValueError, match="read-only"):
        snapshot.positions[0, 0] = 1.0


def test_read_by_index_and_by_time(tmp_path):
    path = tmp_path / "snapshots.h5"
    with SnapshotWriter(path) as writer:
        for k, time in enumerate([0.0, 0.1, 0.2, 0.3]):
            writer.write(time, **_state(k + 1, k))
    assert read_snapshot(path, 2).time == 0.2
    assert read_snapshot(path, np.int64(-1)).time == 0.3
    assert read_snapshot(path, 0.14).index == 1
    assert read_snapshot(path, 0.16).index == 2
    assert read_snapshot(path, 0.3).particle_count == 4
    with pytest.raises(InputError, match="snapshot index"):
        read_snapshot(path, 4)
    with pytest.raises(InputError, match="snapshot time"):
        read_snapshot(path, 0.31)
    with pytest.raises(InputError, match="index_or_time"):
        read_snapshot(path, True)


def test_append_continues_and_discard_after_drops_late_snapshots(tmp_path):
    path = tmp_path / "snapshots.h5"
    with SnapshotWriter(path) as writer:
        for time in (0.0, 0.1, 0.2):
            writer.write(time, **_state(3, 0))
    with SnapshotWriter(path, append=True) as writer:
        assert writer.count == 3
        assert writer.discard_after(0.1) == 1
        assert writer.last_time == 0.1
        assert writer.write(0.15, **_state(2, 5)) == 2
    np.testing.assert_array_equal(read_snapshot_times(path), [0.0, 0.1, 0.15])
    with SnapshotWriter(path) as writer:  # append=False starts over
        writer.write(1.0, **_state(1, 0))
    np.testing.assert_array_equal(read_snapshot_times(path), [1.0])


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"positions": np.zeros((3, 2))}, "positions.shape"),
        ({"velocities": np.zeros((2, 3))}, "velocities.shape"),
        ({"radii": np.zeros((3, 1))}, "radii.shape"),
        ({"ids": np.zeros(3)}, "ids.dtype"),
        ({"materials": np.zeros(3, dtype=np.float32)}, "materials.dtype"),
        ({"radii": np.arange(3)}, "radii.dtype"),
        ({"time": 0.0}, "time"),
        ({"time": float("nan")}, "time"),
        ({"extra": {"x": np.zeros(2)}}, "extra['x'].shape"),
        ({"extra": {"a/b": np.zeros(3)}}, "extra name"),
        ({"extra_units": {"nothing": "m"}}, "extra_units"),
    ],
)
def test_bad_input_is_refused(tmp_path, change, field):
    with SnapshotWriter(tmp_path / "s.h5") as writer:
        writer.write(0.0, **_state(3, 0))
        arguments = {"time": 0.1, **_state(3, 1), **change}
        with pytest.raises(InputError) as error:
            writer.write(**arguments)
        assert error.value.field == field
        assert writer.count == 1


def test_bad_files_and_options(tmp_path):
    with pytest.raises(InputError, match="compression"):
        SnapshotWriter(tmp_path / "s.h5", compression="zstd")
    with pytest.raises(InputError, match="existing snapshot file"):
        read_snapshots(tmp_path / "missing.h5")
    (tmp_path / "text.h5").write_text("no")
    with pytest.raises(InputError, match="HDF5 snapshot file"):
        read_snapshots(tmp_path / "text.h5")
    with h5py.File(tmp_path / "other.h5", "w") as file:
        file["x"] = 1
    with pytest.raises(InputError, match="written by SnapshotWriter"):
        SnapshotWriter(tmp_path / "other.h5", append=True)


def test_docstring_examples_run():
    result = doctest.testmod(snapshots)
    assert result.attempted > 0 and result.failed == 0
