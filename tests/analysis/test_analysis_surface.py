import numpy as np
import pandas as pd
import pytest

from soilbin.analysis.surface import (
    extract_surface_profile,
    find_ridge_crests,
    find_surface_edges,
    measure_surface_profile,
)
from soilbin.errors import InputError
from soilbin.field.profiler import analyze_profile_file, pin_positions

# A furrow known by construction (piecewise linear, tool plane at y = 0): a V trench 0.1 m wide
# and 80 mm deep, a left ridge 30 mm high (crest -0.11 m, outer foot -0.17 m) and a right ridge
# 35 mm high (crest 0.13 m, outer foot 0.20 m); both outer flanks slope 1 : 2.
KNOTS_Y = [-0.5, -0.17, -0.11, -0.05, 0.0, 0.05, 0.13, 0.20, 0.5]
KNOTS_Z = [0.0, 0.0, 0.03, 0.0, -0.08, 0.0, 0.035, 0.0, 0.0]
WIDTH, THROW, RIDGE = 0.20 + 0.17, 0.13 + 0.11, 0.035


def _surface(y):
    return np.interp(y, KNOTS_Y, KNOTS_Z)


def test_known_furrow_measures():
    y = np.arange(-500, 501) / 1000
    m = measure_surface_profile(y, _surface(y))
    assert m.furrow_width == pytest.approx(WIDTH, abs=1e-9)
    assert m.lateral_soil_throw == pytest.approx(THROW, abs=1e-9)
    assert m.ridge_height == pytest.approx(RIDGE, abs=1e-12)
    assert m.furrow_range == pytest.approx((-0.17, 0.20), abs=1e-9)
    assert m.left_crest == pytest.approx((-0.11, 0.03), abs=1e-9)
    assert m.right_crest == pytest.approx((0.13, 0.035), abs=1e-9)
    assert m.throw_range == pytest.approx((-0.11, 0.13), abs=1e-9)
    assert m.furrow_width > m.lateral_soil_throw  # as the paper reports, field and DEM


def test_tolerance_moves_the_feet_in_and_level_shifts_the_profile():
    y = np.arange(-500, 501) / 1000
    # the band edge 2 mm above the level lies 4 mm inside each foot on a 1 : 2 flank
    m = measure_surface_profile(y, _surface(y) + 0.01, level=0.01, tolerance=0.002)
    assert m.furrow_width == pytest.approx(WIDTH - 2 * 0.004, abs=1e-9)
    assert m.lateral_soil_throw == pytest.approx(THROW, abs=1e-9)
    assert m.ridge_height == pytest.approx(RIDGE, abs=1e-12)


def test_one_sided_ridge_trench_only_and_flat_surface():
    y = np.arange(-30, 31) / 100
    one_sided = np.interp(y, [-0.3, -0.2, -0.1, 0.0, 0.1, 0.3], [0, 0.02, 0, -0.05, 0, 0])
    m = measure_surface_profile(y, one_sided)
    assert m.right_crest is None and m.left_crest == pytest.approx((-0.2, 0.02))
    assert m.lateral_soil_throw == pytest.approx(0.2)  # from the tool plane to the crest
    assert m.furrow_width == pytest.approx(0.4)
    trench = np.interp(y, [-0.3, -0.1, 0.0, 0.1, 0.3], [0, 0, -0.1, 0, 0])
    m = measure_surface_profile(y, trench)
    assert (m.furrow_width, m.lateral_soil_throw, m.ridge_height) == pytest.approx((0.2, 0, 0))
    assert m.throw_range is None
    flat = measure_surface_profile(y, np.zeros_like(y))
    assert (flat.furrow_width, flat.lateral_soil_throw, flat.ridge_height) == (0.0, 0.0, 0.0)
    assert flat.furrow_range is None
    assert find_ridge_crests(y, np.full_like(y, 0.001), tolerance=0.002) == (None, None)


def test_central_heave_has_no_throw():
    y = np.arange(-30, 31) / 100
    heave = np.clip(0.02 - np.abs(y) * 0.1, 0.0, None)
    m = measure_surface_profile(y, heave)
    assert m.left_crest == m.right_crest == pytest.approx((0.0, 0.02))
    assert (m.furrow_width, m.lateral_soil_throw, m.ridge_height) == pytest.approx((0.4, 0, 0.02))


def test_disturbance_reaching_the_profile_end_ends_there():
    y = np.linspace(0.0, 0.4, 5)
    assert find_surface_edges(y, [0.02, 0.0, -0.05, 0.0, 0.0]) == pytest.approx((0.0, 0.3))


def _particles_on(surface, radius, *, x_length=0.1):
    """One layer of touching particles whose tops form ``surface``, over ``x_length`` of travel."""
    step = 2 * radius
    x, y = np.meshgrid(np.arange(radius, x_length, step), np.arange(-0.5 + radius, 0.5, step))
    x, y = x.ravel(), y.ravel()
    return np.c_[x, y, surface(y) - radius], np.full(x.size, radius)


def _dem_profile(positions, radii, radius):
    return extract_surface_profile(
        positions, radii, bin_width=2.4 * radius, y_range=(-0.5, 0.5), x_range=(0.0, 0.1)
    )


def test_one_perched_particle_does_not_move_the_dem_profile_but_a_ridge_does():
    radius = 0.002
    positions, radii = _particles_on(_surface, radius)
    y, z = _dem_profile(positions, radii, radius)
    perched = np.vstack([positions, [0.05, 0.3, 0.05], [0.03, 0.13, 0.06]])
    _, z_perched = _dem_profile(perched, np.append(radii, [radius, radius]), radius)
    assert np.array_equal(z_perched, z, equal_nan=True)
    assert measure_surface_profile(y, z_perched) == measure_surface_profile(y, z)
    ridge = np.c_[np.arange(radius, 0.1, 2 * radius), np.full(25, 0.3), np.full(25, 0.05)]
    with_ridge = np.vstack([positions, ridge]), np.append(radii, [radius] * 25)
    _, z_ridge = _dem_profile(*with_ridge, radius)
    changed = np.flatnonzero(np.nan_to_num(z_ridge - z))
    assert y[changed] == pytest.approx([0.3], abs=1.2 * radius)
    assert z_ridge[changed] == pytest.approx([0.05 + radius])
    assert measure_surface_profile(y, z_ridge).furrow_width > 0.3 + 0.17


def test_the_dem_profile_bins_tile_the_zone_so_a_flat_bed_stays_flat_at_the_walls():
    # the paper's bin: 0.8 m wide, 8 mm particles, bins of 2.4 radii = 9.6 mm (83.3 of them);
    # the wall layer's centres sit one radius in, and deeper down a few particles are pressed
    # 1.5 mm into each wall, as settled HSCM contacts are
    radius, walls = 0.004, (-0.4, 0.4)
    x, y = np.meshgrid(
        np.arange(radius, 0.2, 2 * radius), np.arange(-0.4 + radius, 0.4, 2 * radius)
    )
    layers = [
        np.c_[x.ravel(), y.ravel(), np.full(x.size, -radius - 2 * radius * k)] for k in range(4)
    ]
    pressed = [[xi, side * (0.4 - radius + 0.0015), -0.05] for xi in x[0, ::5] for side in (-1, 1)]
    positions = np.vstack([*layers, pressed])
    y, z = extract_surface_profile(
        positions, np.full(len(positions), radius), bin_width=2.4 * radius, y_range=walls,
        x_range=(0.0, 0.2),
    )  # fmt: skip
    assert y[0] - (y[1] - y[0]) / 2 == pytest.approx(walls[0])
    assert y[-1] + (y[-1] - y[-2]) / 2 == pytest.approx(walls[1])
    assert np.abs(z).max() < 1e-9
    assert measure_surface_profile(y, z, tolerance=radius).furrow_width == 0.0


def _profiler_file(path, surface):
    y = pin_positions()
    boundary = np.round(np.interp(y, [-0.5, -0.27, 0.0, 0.27, 0.5], [0, 0, -0.25, 0, 0]), 6)
    table = pd.DataFrame(
        {"pin": np.arange(1, 121), "surface_z": np.round(surface(y), 6), "boundary_z": boundary}
    )
    path.write_text("# profiler_width = 1.0\n# pin_count = 120\n" + table.to_csv(index=False))
    return path


def test_field_and_dem_paths_measure_the_same_furrow(tmp_path):
    pitch = 1.0 / 120
    field = analyze_profile_file(_profiler_file(tmp_path / "scan.csv", _surface)).locations
    field = field.iloc[0]
    radius = 0.004
    positions, radii = _particles_on(_surface, radius)
    dem = measure_surface_profile(*_dem_profile(positions, radii, radius), tolerance=0.0)
    bin_width = 2.4 * radius
    # each end of a width or throw moves by at most one pin pitch (one bin); a crest found on a
    # pin or bin lies at most half a pitch from the apex, on a 1 : 2 flank
    assert field["furrow_width"] == pytest.approx(WIDTH, abs=2 * pitch)
    assert field["lateral_soil_throw"] == pytest.approx(THROW, abs=pitch)
    assert field["ridge_height"] == pytest.approx(RIDGE, abs=0.25 * pitch)
    assert dem.furrow_width == pytest.approx(WIDTH, abs=2 * bin_width)
    assert dem.lateral_soil_throw == pytest.approx(THROW, abs=bin_width)
    assert dem.ridge_height == pytest.approx(RIDGE, abs=0.25 * bin_width)
    both = pitch + bin_width
    assert dem.furrow_width == pytest.approx(field["furrow_width"], abs=2 * both)
    assert dem.lateral_soil_throw == pytest.approx(field["lateral_soil_throw"], abs=both)
    assert dem.ridge_height == pytest.approx(field["ridge_height"], abs=0.25 * both)


def test_surface_bad_inputs():
    with pytest.raises(InputError):
        measure_surface_profile([0.0, 0.0], [0.0, 0.0])
    with pytest.raises(InputError, match="tool_y"):
        measure_surface_profile([0.0, 1.0], [0.0, 0.0], tool_y=2.0)
    with pytest.raises(InputError, match="tolerance"):
        measure_surface_profile([0.0, 1.0], [0.0, 0.0], tolerance=-0.001)
    with pytest.raises(InputError, match="z"):
        find_surface_edges([0.0, 1.0], [0.0])
    with pytest.raises(InputError):
        extract_surface_profile([[0, 0, 0]], [0.004], bin_width=0.0, y_range=(0, 1))
    with pytest.raises(InputError, match="x_range"):
        extract_surface_profile([[0, 0, 0]], [0.004], bin_width=0.1, y_range=(0, 1), x_range=(1, 0))
