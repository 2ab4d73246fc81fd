from importlib.resources import files

import numpy as np
import pandas as pd
import pytest

from soilbin.calibration.doe import face_centred_ccd, parse_factor_spec
from soilbin.errors import InputError

PAPER_RANGES = {
    "yield_strength_Pa": (30000.0, 60000.0),
    "cohesion_energy_density_J_m3": (6000.0, 12000.0),
    "restitution": (0.2, 0.6),
}


@pytest.mark.parametrize(("k", "n_centre"), [(2, 0), (3, 5), (4, 2)])
def test_run_count_and_ranges(k, n_centre):
    factors = {f"f{i}": (float(i), float(i) + 2.0) for i in range(k)}
    design = face_centred_ccd(factors, center_points=n_centre)
    assert len(design) == 2**k + 2 * k + n_centre
    assert (design["point_type"] == "center").sum() == n_centre
    for name, (low, high) in factors.items():
        assert set(design[f"{name}_coded"]) <= {-1.0, 0.0, 1.0}
        assert design[name].min() == low and design[name].max() == high
        assert np.allclose(design[name], low + (design[f"{name}_coded"] + 1) * (high - low) / 2)
    corners = design[design["point_type"] == "factorial"]
    assert len(corners.drop_duplicates([f"{n}_coded" for n in factors])) == 2**k
    axial = design[design["point_type"] == "axial"][[f"{n}_coded" for n in factors]]
    assert (np.abs(axial.to_numpy()).sum(axis=1) == 1).all()


def test_standard_order_matches_the_papers_table1():
    table1 = pd.read_csv(files("soilbin") / "data" / "table1_ccd_bulk_density.csv")
    design = face_centred_ccd(PAPER_RANGES, center_points=5)
    for name in PAPER_RANGES:
        assert np.allclose(design[name], table1[name])


def test_randomised_order_is_a_seeded_permutation():
    a = face_centred_ccd(PAPER_RANGES, randomize=True, seed=7)
    b = face_centred_ccd(PAPER_RANGES, randomize=True, seed=7)
    pd.testing.assert_frame_equal(a, b)
    assert sorted(a["run_order"]) == list(range(1, 20))
    assert a["run_order"].tolist() == list(range(1, 20))
    assert a["std_order"].tolist() != list(range(1, 20))


@pytest.mark.parametrize(
    "factors",
    [{"a": (1.0, 1.0), "b": (0.0, 1.0)}, {"a": (2.0, 1.0), "b": (0.0, 1.0)}, {"a": (0.0, 1.0)}],
)
def test_bad_factors_are_refused(factors):
    with pytest.raises(InputError):
        face_centred_ccd(factors)


def test_factor_spec_parsing():
    assert parse_factor_spec("x:-1.5:2e3") == ("x", (-1.5, 2000.0))
    for spec in ["x:1", "x:a:b", "x:3:3", ":0:1"]:
        with pytest.raises(InputError):
            parse_factor_spec(spec)
