import numpy as np
import pandas as pd
import pytest

from soilbin.calibration.doe import face_centred_ccd
from soilbin.calibration.rsm import fit_response_surface, optimize_to_target
from soilbin.calibration.rsm_figures import plot_response_contours
from soilbin.errors import InputError

RANGES = {"a": (10.0, 30.0), "b": (0.0, 4.0), "c": (-1.0, 1.0)}


def _exact_quadratic(design: pd.DataFrame) -> np.ndarray:
    a, b, c = design["a"], design["b"], design["c"]
    return (
        5.0
        + 0.3 * a
        - 2.0 * b
        + 4.0 * c
        + 0.05 * a * b
        - 0.2 * a * c
        + 0.5 * b * c
        + 0.01 * a**2
        + 0.25 * b**2
        - 1.5 * c**2
    ).to_numpy()


def _with_centre_scatter(design: pd.DataFrame, y: np.ndarray, scatter) -> np.ndarray:
    y = y.copy()
    y[(design["point_type"] == "center").to_numpy()] += scatter
    return y


def test_exact_quadratic_is_recovered_with_zero_lack_of_fit():
    design = face_centred_ccd(RANGES, center_points=5)
    design["y"] = _with_centre_scatter(design, _exact_quadratic(design), [0.2, -0.2, 0.1, -0.1, 0])
    surface = fit_response_surface(design, "y", ["a", "b", "c"])
    expected = {
        "Intercept": 5.0,
        "a": 0.3,
        "b": -2.0,
        "c": 4.0,
        "a:b": 0.05,
        "a:c": -0.2,
        "b:c": 0.5,
        "a^2": 0.01,
        "b^2": 0.25,
        "c^2": -1.5,
    }
    assert surface.coefficients_actual.keys() == expected.keys()
    for name, value in expected.items():
        assert surface.coefficients_actual[name] == pytest.approx(value, rel=1e-9, abs=1e-11)
    anova = surface.anova
    assert anova.loc["pure_error", "sum_sq"] == pytest.approx(0.1, rel=1e-9)
    assert anova.loc["pure_error", "df"] == 4
    assert anova.loc["lack_of_fit", "sum_sq"] == pytest.approx(0.0, abs=1e-9)
    assert anova.loc["lack_of_fit", "df"] == 5
    assert anova.loc["lack_of_fit", "p"] == pytest.approx(1.0, abs=1e-6)
    assert anova.loc["residual", "sum_sq"] == pytest.approx(0.1, rel=1e-9)
    ss_total = ((design["y"] - design["y"].mean()) ** 2).sum()
    assert anova.loc["total", "sum_sq"] == pytest.approx(ss_total)
    assert anova.loc["model", "sum_sq"] + 0.1 == pytest.approx(ss_total)
    mse = 0.1 / 9
    assert surface.cv_percent == pytest.approx(100 * np.sqrt(mse) / design["y"].mean())
    fitted = surface.predict(design)
    assert surface.adeq_precision == pytest.approx(np.ptp(fitted) / np.sqrt(10 * mse / 19))
    assert surface.predict({"a": 20.0, "b": 2.0, "c": 0.0}) == pytest.approx(
        _exact_quadratic(pd.DataFrame({"a": [20.0], "b": [2.0], "c": [0.0]}))[0]
    )


def test_coded_coefficients_use_the_data_ranges():
    design = face_centred_ccd({"a": (10.0, 30.0), "b": (0.0, 4.0)}, center_points=3)
    # y = 1 + 2 x_a + 3 x_b^2 in coded units
    xa, xb = design["a_coded"], design["b_coded"]
    design["y"] = 1 + 2 * xa + 3 * xb**2 + np.r_[np.zeros(8), [0.1, -0.1, 0.0]]
    coded = fit_response_surface(design, "y", ["a", "b"]).coefficients_coded
    assert coded["a"] == pytest.approx(2.0) and coded["b^2"] == pytest.approx(3.0)
    assert coded["b"] == pytest.approx(0.0, abs=1e-12)


def test_reduction_keeps_the_model_hierarchical():
    design = face_centred_ccd(RANGES, center_points=5)
    xa, xb = design["a_coded"], design["b_coded"]
    noise = np.random.default_rng(3).normal(0.0, 0.05, len(design))
    design["y"] = 10 + 3 * xa + 4 * xa * xb + 2 * xa**2 + noise
    full = fit_response_surface(design, "y", ["a", "b", "c"])
    reduced = fit_response_surface(design, "y", ["a", "b", "c"], reduce_alpha=0.05)
    assert reduced.term_names == ["a", "b", "a:b", "a^2"]
    assert set(reduced.removed_terms) == {"c", "a:c", "b:c", "b^2", "c^2"}
    # b is not significant on its own but stays because a:b contains it
    assert full.anova.loc["b", "p"] > 0.05 and reduced.anova.loc["b", "p"] > 0.05
    assert reduced.anova.loc["a:b", "p"] < 1e-6
    assert "Intercept" in reduced.coefficients_actual and "c" not in reduced.coefficients_actual


def test_optimizer_hits_target_inside_the_box_closest_to_centre():
    design = face_centred_ccd({"a": (0.0, 10.0), "b": (0.0, 10.0)}, center_points=3)
    design["y"] = design["a_coded"] + 2 * design["b_coded"] + np.r_[np.zeros(8), [0.1, -0.1, 0]]
    surface = fit_response_surface(design, "y", ["a", "b"])
    best = optimize_to_target(surface, 1.5)
    assert best["target_met"] and best["predicted"] == pytest.approx(1.5, abs=1e-8)
    # closest point of the plane x_a + 2 x_b = 1.5 to the origin: (0.3, 0.6)
    assert best["coded"]["a"] == pytest.approx(0.3, abs=1e-5)
    assert best["coded"]["b"] == pytest.approx(0.6, abs=1e-5)
    assert best["factors"]["a"] == pytest.approx(6.5, abs=1e-4)
    assert all(0.0 <= v <= 10.0 for v in best["factors"].values())
    beyond = optimize_to_target(surface, 10.0)
    assert not beyond["target_met"]
    assert beyond["coded"] == pytest.approx({"a": 1.0, "b": 1.0})


def test_bad_inputs_are_refused():
    design = face_centred_ccd(RANGES, center_points=5)
    design["y"] = _exact_quadratic(design)
    with pytest.raises(InputError, match="column"):
        fit_response_surface(design, "y", ["a", "nope", "c"])
    with pytest.raises(InputError, match="runs"):
        fit_response_surface(design.head(10), "y", ["a", "b", "c"])
    with pytest.raises(InputError, match="reduce_alpha"):
        fit_response_surface(design, "y", ["a", "b", "c"], reduce_alpha=1.5)


def test_contour_figure_is_written(tmp_path):
    design = face_centred_ccd(RANGES, center_points=5)
    design["y"] = _with_centre_scatter(design, _exact_quadratic(design), [0.2, -0.2, 0, 0, 0])
    surface = fit_response_surface(design, "y", ["a", "b", "c"])
    out = plot_response_contours(surface, tmp_path / "contours.png", target=10.0)
    assert out.stat().st_size > 5000
