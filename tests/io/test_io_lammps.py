import doctest

import numpy as np
import pytest

import soilbin.io.lammps as lammps
from soilbin.errors import InputError
from soilbin.io.lammps import write_lammps_data

BOX = np.array([[-0.2, 0.2], [-0.1, 0.1], [-0.25, 0.0]])


def _parse(path):
    """A small reader following LAMMPS read_data's rules for this file's keywords."""
    lines = path.read_text().splitlines()
    header, counts, bounds = lines[0], {}, {}
    k = 1
    while not lines[k].startswith("Atoms"):
        words = lines[k].split()
        if words[-2:] == ["atom", "types"]:
            counts["atom types"] = int(words[0])
        elif words[-1:] == ["atoms"]:
            counts["atoms"] = int(words[0])
        elif len(words) == 4 and words[2].endswith("lo") and words[3].endswith("hi"):
            bounds[words[2][0]] = (float(words[0]), float(words[1]))
        else:
            assert words == [], lines[k]
        k += 1
    assert lines[k] == "Atoms # sphere" and lines[k + 1] == ""
    rows = [line.split() for line in lines[k + 2 :]]
    assert all(len(row) == 7 for row in rows)
    return header, counts, bounds, rows


def test_file_reads_back_exactly(tmp_path):
    rng = np.random.default_rng(11)
    count = 40
    positions = rng.uniform(BOX[:, 0], BOX[:, 1], size=(count, 3))
    radii = rng.uniform(0.0038, 0.0042, size=count)
    density = rng.uniform(2500, 2700, size=count)
    types = rng.integers(1, 4, size=count)
    types[0] = 3
    write_lammps_data(tmp_path / "bed.data", positions, radii, density, BOX, atom_types=types)
    header, counts, bounds, rows = _parse(tmp_path / "bed.data")
    assert header.startswith("LAMMPS data file")
    assert counts == {"atoms": count, "atom types": 3}
    assert bounds == {"x": (-0.2, 0.2), "y": (-0.1, 0.1), "z": (-0.25, 0.0)}
    assert len(rows) == count
    ids = np.array([int(row[0]) for row in rows])
    np.testing.assert_array_equal(ids, np.arange(1, count + 1))
    np.testing.assert_array_equal([int(row[1]) for row in rows], types)
    table = np.array([[float(value) for value in row[2:]] for row in rows])
    np.testing.assert_array_equal(table[:, 0], 2.0 * radii)
    np.testing.assert_array_equal(table[:, 1], density)
    np.testing.assert_array_equal(table[:, 2:], positions)


def test_scalar_density_and_default_type(tmp_path):
    positions = np.array([[0.0, 0.0, -0.004], [0.01, 0.0, -0.004]])
    write_lammps_data(tmp_path / "two.data", positions, [0.004, 0.004], 2600.0, BOX)
    _, counts, _, rows = _parse(tmp_path / "two.data")
    assert counts == {"atoms": 2, "atom types": 1}
    assert rows == [
        ["1", "1", "0.008", "2600.0", "0.0", "0.0", "-0.004"],
        ["2", "1", "0.008", "2600.0", "0.01", "0.0", "-0.004"],
    ]


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"positions": np.zeros((2, 2))}, "positions.shape"),
        ({"radii": [0.004]}, "radii.shape"),
        ({"radii": [0.004, 0.0]}, "radii"),
        ({"density": [2600.0]}, "density.shape"),
        ({"density": -1.0}, "density"),
        ({"box": [[0, 1], [0, 1], [1, 0]]}, "box"),
        ({"box": [[0, 1], [0, 1]]}, "box"),
        ({"positions": [[0.0, 0.0, -0.1], [0.0, 0.0, 0.0]]}, "positions[1]"),
        ({"atom_types": [1, 0]}, "atom_types"),
        ({"atom_types": [1.0, 2.0]}, "atom_types"),
    ],
)
def test_bad_input_is_refused(tmp_path, change, field):
    arguments = {
        "positions": [[0.0, 0.0, -0.1], [0.01, 0.0, -0.1]],
        "radii": [0.004, 0.004],
        "density": 2600.0,
        "box": BOX,
        **change,
    }
    with pytest.raises(InputError) as error:
        write_lammps_data(tmp_path / "bad.data", **arguments)
    assert error.value.field == field
    assert not (tmp_path / "bad.data").exists()


def test_docstring_examples_run():
    result = doctest.testmod(lammps)
    assert result.attempted > 0 and result.failed == 0
