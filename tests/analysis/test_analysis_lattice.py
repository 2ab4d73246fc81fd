import numpy as np
import pytest
from skimage.filters import sobel

from soilbin.analysis.frames import AnalysisZone
from soilbin.analysis.lattice import (
    HeatMap,
    compute_gradient_magnitude,
    compute_heat_map,
    find_furrow_boundary,
    make_lattice,
    measure_furrow_cross_section,
    select_threshold,
)
from soilbin.errors import InputError

CELL = 0.01


def _furrow_map(depth_cells=6, half_width_cells=5, ny=31, nz=15):
    counts = np.full((nz, ny), 20)
    centre = ny // 2
    counts[nz - depth_cells :, centre - half_width_cells : centre + half_width_cells + 1] = 8
    y_edges = (np.arange(ny + 1) - ny / 2) * CELL
    z_edges = (np.arange(nz + 1) - nz) * CELL
    return HeatMap(counts, y_edges, z_edges)


def test_matlab_scale_is_unnormalised_sobel():
    image = np.random.default_rng(1).random((9, 12))
    matlab = compute_gradient_magnitude(image, "matlab")
    assert np.allclose(matlab, 4 * np.sqrt(2) * sobel(image))
    ramp = np.tile(3.0 * np.arange(8), (6, 1))
    assert compute_gradient_magnitude(ramp, "matlab")[3, 3] == pytest.approx(24.0)
    with pytest.raises(InputError):
        compute_gradient_magnitude(image, "octave")


def test_lattice_cells_are_2_4_radii_and_anchored_at_surface():
    y, z = make_lattice(AnalysisZone(0, 0.6, -0.1, 0.1, -0.1, 0.0), 0.004)
    assert np.allclose(np.diff(y), 0.0096) and np.allclose(np.diff(z), 0.0096)
    assert z[-1] == 0.0 and z[0] <= -0.1
    assert np.isclose(y[np.argmin(abs(y + 0.0048))], -0.0048)  # a cell is centred on y = 0


def test_heat_map_counts_centres_in_x_range():
    zone = AnalysisZone(0.0, 0.6, -0.0048, 0.0048, -0.0192, 0.0)
    p = [[0.1, 0, -0.001], [0.5, 0, -0.015], [0.7, 0, -0.001]]
    assert compute_heat_map(p, zone, 0.004).counts.tolist() == [[1], [1]]


def test_boundary_of_rectangular_furrow():
    hm = _furrow_map()
    boundary = find_furrow_boundary(hm, threshold=3.0)
    true_area = 6 * 11 * CELL**2
    assert np.nanmax(boundary.depth) == pytest.approx(0.06)
    assert abs(boundary.area - true_area) <= 2 * CELL**2 + 1e-12
    assert np.isnan(boundary.depth[0])
    flat = HeatMap(np.full((15, 31), 20), hm.y_edges, hm.z_edges)
    assert find_furrow_boundary(flat, 3.0).area == 0.0


def test_background_edges_are_ignored():
    hm = _furrow_map()
    thin_top = hm.counts.copy()
    thin_top[-1] -= 6  # a sparse surface layer everywhere, before and after
    before = HeatMap(np.where(np.arange(15)[:, None] == 14, 14, 20) * np.ones((1, 31)), *_e(hm))
    after = HeatMap(thin_top, *_e(hm))
    plain = find_furrow_boundary(after, 3.0).area
    cleaned = find_furrow_boundary(after, 3.0, background=before).area
    assert cleaned < plain
    assert abs(cleaned - 66 * CELL**2) <= 2 * CELL**2 + 1e-12


def _e(hm):
    return hm.y_edges, hm.z_edges


def test_threshold_selection_matches_measured_profile_and_sensitivity():
    hm = _furrow_map()
    y = hm.y_centres
    measured = np.where(np.abs(y) < 0.055, 0.06, 0.0)
    t = select_threshold(hm, y, measured)
    result = measure_furrow_cross_section(hm, profile_y=y, profile_depth=measured)
    assert result.boundary.threshold == t
    assert abs(result.boundary.area - 66 * CELL**2) <= 2 * CELL**2 + 1e-12
    assert result.profile_deviation <= 0.12 + 1e-12  # the two 2-cell wall bands
    assert len(result.area_change_percent) == 2
    sharp = measure_furrow_cross_section(hm, threshold=5.0)
    assert sharp.area_change_percent == (0.0, 0.0)
    automatic = measure_furrow_cross_section(hm)  # Otsu's threshold: the sharp furrow again
    assert automatic.boundary.area == pytest.approx(sharp.boundary.area)
    with pytest.raises(InputError):
        find_furrow_boundary(hm, -1.0)


@pytest.mark.parametrize("shape", ["V", "U"])
def test_furrow_area_of_a_known_furrow_carved_in_a_particle_cloud(shape):
    """A furrow of known cross-section (a V or a half-ellipse, 280 mm wide and 120 mm deep)
    loosened by removing 20 % of the particles inside it, in a cloud of the demo's number
    density (12 mm particles, ~95 per 14.4 mm cell of the 0.6 m zone): the heat-map boundary
    (Otsu threshold on the count change) recovers the area within 6 % and the depth within a
    cell (benchmarks/RESULTS.md, "Furrow area against a known furrow": the same on a real
    bed)."""
    from soilbin.analysis.lattice import compute_heat_maps

    zone = AnalysisZone(0.0, 0.6, -0.2, 0.2, -0.15, 0.0)
    half, depth = 0.14, 0.12

    def true_depth(y):
        if shape == "V":
            return np.clip(depth * (1 - np.abs(y) / half), 0.0, None)
        return depth * np.sqrt(np.clip(1 - (y / half) ** 2, 0.0, 1.0))

    rng = np.random.default_rng(1)
    n = int(763e3 * zone.length * 0.4 * 0.15)
    before = rng.uniform((0.0, -0.2, -0.15), (0.6, 0.2, 0.0), (n, 3))
    loosened = (-before[:, 2] < true_depth(before[:, 1])) & (rng.random(n) < 0.2)
    pair = compute_heat_maps(before, before[~loosened], zone, 0.006)
    boundary = measure_furrow_cross_section(pair.after, background=pair.before).boundary
    widths = np.diff(pair.after.y_edges)
    exact = true_depth(pair.after.y_centres)
    assert boundary.area == pytest.approx(float(np.sum(exact * widths)), rel=0.06)
    rms = np.sqrt(np.mean((np.nan_to_num(boundary.depth) - exact) ** 2))
    assert rms < 2.4 * 0.006  # below one cell
