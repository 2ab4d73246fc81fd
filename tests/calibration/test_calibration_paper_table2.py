"""Regression against the paper, §3.1: Table 2 (ANOVA) and Equation 2.

Every number is compared to the value the paper prints, within half a unit of its last
printed digit.
"""

from decimal import Decimal
from importlib.resources import files

import pandas as pd
import pytest

from soilbin.calibration.rsm import fit_response_surface, optimize_to_target

X1, X2, X3 = "yield_strength_Pa", "cohesion_energy_density_J_m3", "restitution"
RESPONSE = "bulk_density_kg_m3"


def _printed(value: str) -> tuple[float, float]:
    """The printed number and half a unit of its last digit."""
    exponent = Decimal(value).as_tuple().exponent
    return float(value), 0.5 * 10.0**exponent * (1 + 1e-9)


@pytest.fixture(scope="module")
def table1() -> pd.DataFrame:
    return pd.read_csv(files("soilbin") / "data" / "table1_ccd_bulk_density.csv")


@pytest.fixture(scope="module")
def full(table1):
    return fit_response_surface(table1, RESPONSE, [X1, X2, X3])


# (row, df, mean square, F, p) as printed in Table 2; None: not printed, "<0.0001": bound.
TABLE2 = [
    ("model", 9, "22768.27", "768.86", "<0.0001"),
    (X1, 1, "1.74E5", "5868.64", "<0.0001"),
    (X2, 1, "2125.18", "71.76", "<0.0001"),
    (X3, 1, "14862.57", "501.89", "<0.0001"),
    (f"{X1}:{X2}", 1, "1623.65", "54.83", "<0.0001"),
    (f"{X1}:{X3}", 1, "2128.46", "71.88", "<0.0001"),
    (f"{X2}:{X3}", 1, "3.88", "0.131", "0.7258"),
    (f"{X1}^2", 1, "6397.92", "216.05", "<0.0001"),
    (f"{X2}^2", 1, "1.28", "0.0432", "0.84"),
    (f"{X3}^2", 1, "34.36", "1.16", "0.3095"),
    ("residual", 9, "29.61", None, None),
    # the table prints 0.0616; the paper's text says 0.0618
    ("lack_of_fit", 5, "46.55", "5.51", "0.0616"),
    ("pure_error", 4, "8.45", None, None),
    ("total", 18, None, None, None),
]


@pytest.mark.parametrize(("row", "df", "mean_sq", "f_value", "p_value"), TABLE2)
def test_table2_row(full, row, df, mean_sq, f_value, p_value):
    line = full.anova.loc[row]
    assert line["df"] == df
    for column, printed in (("mean_sq", mean_sq), ("F", f_value)):
        if printed is not None:
            value, tol = _printed(printed)
            assert line[column] == pytest.approx(value, abs=tol), column
    if p_value == "<0.0001":
        assert line["p"] < 1e-4
    elif p_value is not None:
        value, tol = _printed(p_value)
        assert line["p"] == pytest.approx(value, abs=tol)
    if df == 1:
        assert line["sum_sq"] == pytest.approx(line["mean_sq"])


def test_table2_sums_of_squares_add_up(full):
    anova = full.anova
    assert anova.loc["model", "sum_sq"] + anova.loc["residual", "sum_sq"] == pytest.approx(
        anova.loc["total", "sum_sq"]
    )
    assert anova.loc["lack_of_fit", "sum_sq"] + anova.loc["pure_error", "sum_sq"] == (
        pytest.approx(anova.loc["residual", "sum_sq"])
    )


# Equation 2: the reduced model in actual units.
EQUATION2 = {
    "Intercept": "2302.433",
    X1: "-0.027",
    X2: "0.019",
    X3: "-437.43",
    f"{X1}:{X2}": "-3.2E-7",
    f"{X1}:{X3}": "5.44E-3",
    f"{X1}^2": "2.08E-7",
}


@pytest.mark.parametrize("alpha", [0.01, 0.05, 0.1])
def test_equation2_from_hierarchical_reduction(table1, alpha):
    reduced = fit_response_surface(table1, RESPONSE, [X1, X2, X3], reduce_alpha=alpha)
    assert set(reduced.removed_terms) == {f"{X2}:{X3}", f"{X2}^2", f"{X3}^2"}
    assert reduced.coefficients_actual.keys() == EQUATION2.keys()
    for name, printed in EQUATION2.items():
        value, tol = _printed(printed)
        assert reduced.coefficients_actual[name] == pytest.approx(value, abs=tol), name
    # the paper: all kept terms have p < 0.01
    terms = reduced.anova.drop(["model", "residual", "lack_of_fit", "pure_error", "total"])
    assert (terms["p"] < 0.01).all()


def test_optimum_for_the_measured_bulk_density(table1):
    reduced = fit_response_surface(table1, RESPONSE, [X1, X2, X3], reduce_alpha=0.05)
    best = optimize_to_target(reduced, 1516.0)
    assert best["target_met"] and best["predicted"] == pytest.approx(1516.0, abs=1e-6)
    assert all(-1.0 <= z <= 1.0 for z in best["coded"].values())
    # Design-Expert's optimum (46 574 Pa, 11 862 J/m³, 0.208) also lies near the 1516 level
    # surface of Equation 2, though it is not the point nearest the design centre.
    paper = reduced.predict({X1: 46574.0, X2: 11862.0, X3: 0.208})
    assert paper == pytest.approx(1516.0, abs=3.0)
    assert best["distance_from_centre_coded"] < float(
        pd.Series(reduced.encode([[46574.0, 11862.0, 0.208]])[0]).pow(2).sum() ** 0.5
    )
