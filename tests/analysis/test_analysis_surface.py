import numpy as np
import pytest

from soilbin.analysis.surface import extract_surface_profile, measure_surface_profile
from soilbin.errors import InputError


def _profile():
    # trench −0.1..0.1 m (40 mm deep), ridges 30 mm high out to ±0.25 m, flat beyond
    y = np.linspace(-0.4, 0.4, 801)
    z = np.where(np.abs(y) < 0.1, -0.04 * np.cos(np.pi * y / 0.2), 0.0)
    ridge = (np.abs(y) >= 0.1) & (np.abs(y) <= 0.25)
    z[ridge] = 0.03 * np.sin(np.pi * (np.abs(y[ridge]) - 0.1) / 0.15)
    return y, z


def test_pin_profile_metrics():
    y, z = _profile()
    m = measure_surface_profile(y, z)
    assert m.furrow_width == pytest.approx(0.2, abs=2e-3)
    assert m.lateral_soil_throw == pytest.approx(0.5, abs=3e-3)  # ± one 1 mm pin per side
    assert m.ridge_height == pytest.approx(0.03, abs=1e-4)


def test_level_and_tolerance_shift_the_crossings():
    y, z = _profile()
    shifted = measure_surface_profile(y, z + 0.01, level=0.01, tolerance=0.002)
    assert shifted.furrow_width == pytest.approx(0.2, abs=3e-3)
    assert shifted.ridge_height == pytest.approx(0.03, abs=1e-4)


def test_heave_without_trench_and_flat_surface():
    y = np.linspace(-0.3, 0.3, 61)
    heave = np.clip(0.02 - np.abs(y) * 0.1, 0.0, None)
    m = measure_surface_profile(y, heave)
    assert m.furrow_width == 0.0
    assert m.lateral_soil_throw == pytest.approx(0.4, abs=1e-9)
    assert m.ridge_height == pytest.approx(0.02)
    flat = measure_surface_profile(y, np.zeros_like(y))
    assert (flat.furrow_width, flat.lateral_soil_throw, flat.ridge_height) == (0.0, 0.0, 0.0)


def test_surface_from_particles_takes_highest_top():
    positions = np.array([[0.0, -0.05, -0.004], [0.0, -0.05, 0.03], [0.0, 0.05, -0.004]])
    y, z = extract_surface_profile(
        positions, [0.004] * 3, bin_width=0.1, y_range=(-0.1, 0.1), x_range=(-1, 1)
    )
    assert np.allclose(y, [-0.05, 0.05]) and np.allclose(z, [0.034, 0.0])


def test_surface_bad_inputs():
    with pytest.raises(InputError):
        measure_surface_profile([0.0, 0.0], [0.0, 0.0])
    with pytest.raises(InputError):
        measure_surface_profile([0.0, 1.0], [0.0, 0.0], tool_y=2.0)
    with pytest.raises(InputError):
        extract_surface_profile([[0, 0, 0]], [0.004], bin_width=0.0, y_range=(0, 1))
