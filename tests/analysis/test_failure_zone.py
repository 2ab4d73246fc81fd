"""The failure zone read from particle displacements, against zones of known shape."""

import numpy as np
import pytest

from soilbin.analysis.failure_zone import compute_displaced_share, find_failure_zone
from soilbin.analysis.frames import AnalysisZone
from soilbin.errors import InputError

CELL = 0.005  # lattice cell, m (2.4 nominal radii)
RADIUS = CELL / 2.4
ZONE = AnalysisZone(0.0, 0.6, -0.1, 0.1, -0.1, 0.0)


def _grid_bed(spacing=0.0005):
    """Particle centres on a fine grid filling the zone's cross-section, one x."""
    y = np.arange(ZONE.y_min + spacing / 2, ZONE.y_max, spacing)
    z = -np.arange(spacing / 2, -ZONE.z_min, spacing)
    yy, zz = np.meshgrid(y, z, indexing="ij")
    return np.c_[np.full(yy.size, 0.3), yy.ravel(), zz.ravel()]


def _moved(original, displaced, lift=0.01):
    return original + np.where(displaced, lift, 0.0)[:, None] * np.array([0.0, 0.0, 1.0])


def test_a_v_shaped_failure_zone_has_the_area_of_its_trapezoid():
    # a crescent-like V: 150 mm wide at the surface, 50 mm at 60 mm depth (the tool's tip)
    original = _grid_bed()
    y, depth = original[:, 1], -original[:, 2]
    half_width = 0.075 - depth * (0.05 / 0.06)
    inside = (np.abs(y) < half_width) & (depth < 0.06)
    found = find_failure_zone(original, _moved(original, inside), ZONE, RADIUS)
    exact = 0.5 * (0.15 + 0.05) * 0.06
    assert found.area == pytest.approx(exact, rel=0.05)
    assert found.max_depth == pytest.approx(0.06, abs=0.5 * CELL)
    assert found.width == pytest.approx(0.15, abs=2 * CELL)


def test_the_boundary_falls_between_cells_where_the_share_crosses_one_half():
    # column at y = 0: every particle displaced down to 20 mm, about a quarter of those in the
    # next cell (20–25 mm), none below
    original = _grid_bed()
    y, depth = original[:, 1], -original[:, 2]
    column = np.abs(y) < 0.0125
    quarter = (depth >= 0.02) & (depth < 0.025) & (np.round(y / 0.0005) % 4 == 0)
    found = find_failure_zone(original, _moved(original, column & ((depth < 0.02) | quarter)),
                              ZONE, RADIUS)  # fmt: skip
    centre = int(np.argmin(np.abs(found.y_centres)))
    # share 1 at the centre of the 15–20 mm cell (17.5 mm), s < 1/2 at 22.5 mm: one half at
    # (1 − 1/2) / (1 − s) of the way down
    assert found.share[-4, centre] == 1.0 and 0.0 < found.share[-5, centre] < 0.5
    expected = 0.0175 + (1 - 0.5) / (1 - found.share[-5, centre]) * CELL
    assert found.depth[centre] == pytest.approx(expected, rel=1e-9)


def test_soil_that_did_not_move_or_moved_away_from_the_tool_or_the_surface_is_no_furrow():
    original = _grid_bed()
    y, depth = original[:, 1], -original[:, 2]
    still = find_failure_zone(original, original, ZONE, RADIUS)
    assert still.area == 0.0 and still.width == 0.0 and still.max_depth == 0.0
    assert np.isnan(still.depth).all()
    aside = (y > 0.05) & (depth < 0.03)  # reaches the surface, not the tool's column
    assert find_failure_zone(original, _moved(original, aside), ZONE, RADIUS).area == 0.0
    buried = (np.abs(y) < 0.02) & (depth > 0.04) & (depth < 0.07)  # the tool's column, buried
    assert find_failure_zone(original, _moved(original, buried), ZONE, RADIUS).area == 0.0


def test_a_small_jiggle_below_the_threshold_is_not_displacement():
    original = _grid_bed()
    jiggled = original + np.random.default_rng(3).normal(0.0, 0.2 * RADIUS, original.shape)
    assert find_failure_zone(original, jiggled, ZONE, RADIUS).area == 0.0
    assert find_failure_zone(original, jiggled, ZONE, RADIUS, displacement_radii=0.01).area > 0


def test_only_particles_of_the_zone_along_the_travel_count():
    original = _grid_bed()
    original[:, 0] = 0.9  # behind the zone
    share = compute_displaced_share(original, original + 0.01, [-0.1, 0.1], [-0.1, 0.0],
                                    (ZONE.x_min, ZONE.x_max), 0.001)  # fmt: skip
    assert np.isnan(share).all()


def test_bad_inputs_name_the_setting():
    original = _grid_bed()
    with pytest.raises(InputError, match="failure_displacement_radii"):
        find_failure_zone(original, original, ZONE, RADIUS, displacement_radii=0.0)
    with pytest.raises(InputError, match="positions"):
        find_failure_zone(original, original[:-1], ZONE, RADIUS)
    with pytest.raises(InputError, match="tool_y"):
        find_failure_zone(original, original, ZONE, RADIUS, tool_y=0.5)
