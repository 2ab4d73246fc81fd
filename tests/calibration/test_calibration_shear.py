import numpy as np
import pytest

from soilbin.calibration.shear import fit_mohr_coulomb, plot_failure_envelope, read_shear_tests
from soilbin.errors import InputError


def test_exact_line_recovers_intercept_and_angle_with_zero_error():
    sigma = np.array([15e3, 25e3, 35e3, 45e3, 15e3, 45e3])
    tau = 11_489.0 + np.tan(np.radians(30.0)) * sigma
    fit = fit_mohr_coulomb(sigma, tau)
    assert fit.intercept_Pa == pytest.approx(11_489.0, rel=1e-12)
    assert fit.friction_angle_deg == pytest.approx(30.0, rel=1e-12)
    assert fit.friction_coefficient == pytest.approx(np.tan(np.radians(30.0)), rel=1e-12)
    assert fit.r_squared == pytest.approx(1.0)
    assert fit.intercept_se_Pa == pytest.approx(0.0, abs=1e-6)
    assert (fit.n_points, fit.n_normal_stresses) == (6, 4)


def test_standard_errors_match_the_textbook_formulae():
    sigma = np.array([10e3, 20e3, 30e3, 40e3])
    tau = np.array([12e3, 19e3, 31e3, 38e3])
    fit = fit_mohr_coulomb(sigma, tau)
    slope, intercept = np.polyfit(sigma, tau, 1)
    resid = tau - (intercept + slope * sigma)
    s2 = resid @ resid / (len(sigma) - 2)
    sxx = ((sigma - sigma.mean()) ** 2).sum()
    assert fit.friction_coefficient_se == pytest.approx(np.sqrt(s2 / sxx), rel=1e-9)
    assert fit.intercept_se_Pa == pytest.approx(
        np.sqrt(s2 * (1 / 4 + sigma.mean() ** 2 / sxx)), rel=1e-9
    )
    expected_angle_se = np.degrees(np.sqrt(s2 / sxx) / (1 + slope**2))
    assert fit.friction_angle_se_deg == pytest.approx(expected_angle_se, rel=1e-9)
    assert 0.9 < fit.r_squared < 1.0


@pytest.mark.parametrize(
    ("sigma", "tau"),
    [([15e3, 25e3], [20e3, 30e3]), ([15e3, 15e3, 15e3], [20e3, 21e3, 22e3])],
)
def test_too_few_points_or_one_normal_stress_is_refused(sigma, tau):
    with pytest.raises(InputError, match="at least 3 points"):
        fit_mohr_coulomb(sigma, tau)


def test_reader_accepts_kpa_columns_and_names_missing_column(tmp_path):
    good = tmp_path / "kpa.csv"
    good.write_text("Normal_Stress_kPa,tau_kPa\n15,20\n25,30\n")
    sigma, tau = read_shear_tests(good)
    assert sigma.tolist() == [15e3, 25e3] and tau.tolist() == [20e3, 30e3]
    bad = tmp_path / "bad.csv"
    bad.write_text("normal_stress_Pa,force_N\n1,2\n")
    with pytest.raises(InputError, match="shear-stress column"):
        read_shear_tests(bad)


def test_envelope_figure_is_written(tmp_path):
    sigma, tau = [15e3, 25e3, 35e3], [20e3, 26e3, 33e3]
    out = plot_failure_envelope(fit_mohr_coulomb(sigma, tau), sigma, tau, tmp_path / "e.png")
    assert out.stat().st_size > 1000
