import numpy as np
import pytest

from soilbin.analysis.density import (
    compute_bulk_density,
    compute_bulk_density_reduction,
    compute_slab_fraction,
)
from soilbin.analysis.disturbance import (
    compute_disturbed_fraction_by_layer,
    compute_speed_threshold,
    find_dislodged_particles,
    find_disturbed_particles,
    match_positions,
)
from soilbin.analysis.frames import AnalysisZone, ParticleFrame
from soilbin.analysis.performance import (
    compute_performance_index,
    compute_specific_loosening_resistance,
)
from soilbin.errors import InputError


def test_dislodged_uses_radius_tolerance():
    p = [[0, 0, 0.0041], [0, 0, 0.0039], [0, 0, -0.01]]
    assert find_dislodged_particles(p, [0.004] * 3).tolist() == [True, False, False]
    assert find_dislodged_particles(p, [0.004] * 3, tolerance=0.0).sum() == 2


def test_speed_threshold_and_disturbed_layers():
    rng = np.random.default_rng(0)
    before = rng.normal(size=(200, 3)) * 1e-4
    threshold = compute_speed_threshold(before)
    assert threshold == pytest.approx(np.linalg.norm(before, axis=1).max())
    after = np.vstack([before, [[0.01, 0, 0]] * 6])
    disturbed = find_disturbed_particles(after, threshold)
    assert disturbed.sum() == 6
    depths = np.r_[np.full(200, 0.05), 0.01, 0.02, 0.03, 0.1, 0.2, 0.3]
    fractions = compute_disturbed_fraction_by_layer(depths, disturbed)
    assert fractions.tolist() == pytest.approx([0.6, 0.2, 0.2])
    assert compute_disturbed_fraction_by_layer(depths, np.zeros(206, bool)).sum() == 0
    with pytest.raises(InputError):
        compute_disturbed_fraction_by_layer(depths, disturbed, layer_edges=(0.1, 0.0))


def test_match_positions_by_id():
    ref = np.arange(12.0).reshape(4, 3)
    assert np.array_equal(match_positions([5, 9, 2, 7], [2, 5], ref), ref[[2, 0]])
    with pytest.raises(InputError):
        match_positions([5, 9], [1], ref[:2])


def test_slab_fraction_matches_sphere_segment():
    # a plane at distance r/2 above the centre leaves the cap of height r/2: 5/32 of the sphere
    f = compute_slab_fraction([0.0], [1.0], -10.0, 0.5)
    assert f[0] == pytest.approx(1 - 5 / 32)


def test_bulk_density_of_cubic_packing():
    s, r, m = 0.01, 0.005, 0.001
    g = (np.arange(10) + 0.5) * s
    x, y, z = np.meshgrid(g, g - 0.05, -g, indexing="ij")
    p = np.c_[x.ravel(), y.ravel(), z.ravel()]
    box = AnalysisZone(0.02, 0.08, -0.03, 0.03, -0.08, -0.02)
    for method in ("volume", "centre"):
        assert compute_bulk_density(p, np.full(len(p), r), np.full(len(p), m), box, method) == (
            pytest.approx(m / s**3)
        )
    shifted = box.__class__(0.025, 0.085, -0.03, 0.03, -0.08, -0.02)  # cuts spheres in half
    rho = compute_bulk_density(p, np.full(len(p), r), np.full(len(p), m), shifted)
    assert rho == pytest.approx(m / s**3)
    assert compute_bulk_density_reduction(1500.0, 1350.0) == pytest.approx(10.0)
    with pytest.raises(InputError):
        compute_bulk_density(p, np.full(len(p), r), np.full(len(p), m), box, "mass")
    with pytest.raises(InputError):
        AnalysisZone(0.0, 1.0, z_max=0.1)


def test_performance_index_and_loosening_resistance():
    index = compute_performance_index(10.0, 0.3, 500.0, 0.03)
    assert index == pytest.approx(10.0 * 300 / (500.0 * 30))
    assert compute_performance_index(10.0, 0.3, 500.0, 0.03, percent=False) == (
        pytest.approx(index / 100)
    )
    assert compute_specific_loosening_resistance(800.0, 8.0) == 100.0
    with pytest.raises(InputError):
        compute_performance_index(10.0, 0.3, 500.0, 0.0)
    with pytest.raises(InputError):
        compute_specific_loosening_resistance(800.0, 0.0)


def test_frame_validation():
    with pytest.raises(InputError):
        ParticleFrame.from_arrays([[0, 0, 0]], [[0, 0, 0]], [-1.0], [1.0])
    with pytest.raises(InputError):
        ParticleFrame.from_dict({"positions": [[0, 0, 0]]})
