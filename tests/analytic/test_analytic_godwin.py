import numpy as np
import pytest

from soilbin.analytic import (
    REGIME_CRESCENT,
    REGIME_LATERAL,
    SoilStrength,
    compute_wedge_draft,
    godwin_odogherty_draft,
)
from soilbin.analytic.godwin_odogherty import compute_crescent_force, compute_lateral_factors
from soilbin.errors import InputError

SOIL = SoilStrength(1500.0, 8000.0, 30.0, 35.0, adhesion=2000.0)


def test_wedge_reduces_to_rankine_passive_pressure():
    for phi in (20.0, 30.0, 40.0):
        soil = SoilStrength(1500.0, 0.0, phi, 0.0)
        kp = np.tan(np.radians(45 + phi / 2)) ** 2
        force, factors = compute_wedge_draft(0.3, 1.0, 90.0, soil)
        assert force == pytest.approx(0.5 * soil.unit_weight * 0.09 * kp, rel=1e-5)
        assert factors.beta_deg == pytest.approx(45 - phi / 2, abs=0.01)


def test_zero_depth_gives_zero_force():
    result = godwin_odogherty_draft(0.0, 0.04, 35.0, SOIL)
    assert result.draft_force == 0.0 and result.regime == REGIME_CRESCENT


def test_zero_cohesion_crescent_matches_grid_minimum():
    soil = SoilStrength(1500.0, 0.0, 30.0, 20.0)
    depth, width, alpha = 0.05, 0.1, 45.0
    force, _ = compute_crescent_force(depth, width, alpha, soil)
    a, phi, delta = np.radians([alpha, 30.0, 20.0])
    b = np.radians(np.linspace(1, 59, 58001))
    den = np.cos(a + delta) + np.sin(a + delta) / np.tan(b + phi)
    n_gamma = (1 / np.tan(a) + 1 / np.tan(b)) / (2 * den)
    m = 1 / np.tan(a) + 1 / np.tan(b)
    p = soil.unit_weight * depth**2 * n_gamma * (width + depth * (2 * m + 1) / 3)
    assert force == pytest.approx(np.min(p) * np.sin(a + delta), rel=1e-6)


def test_wide_tine_reduces_to_wedge():
    width = 200.0
    narrow = godwin_odogherty_draft(0.2, width, 35.0, SOIL)
    wedge, _ = compute_wedge_draft(0.2, width, 35.0, SOIL)
    assert narrow.regime == REGIME_CRESCENT
    assert narrow.draft_force == pytest.approx(wedge, rel=2e-3)


def test_narrow_deep_tine_fails_laterally_and_is_monotonic():
    depths = np.linspace(0.02, 0.4, 20)
    results = [godwin_odogherty_draft(d, 0.025, 35.0, SOIL, speed=1.34) for d in depths]
    forces = np.array([r.draft_force for r in results])
    assert np.all(np.diff(forces) > 0)
    critical = results[0].critical_depth
    assert 0.02 < critical < 0.4
    assert results[-1].regime == REGIME_LATERAL and results[-1].lateral_force > 0
    assert all(r.critical_depth == pytest.approx(critical) for r in results)


def test_lateral_factors_at_zero_friction_and_bad_input():
    assert compute_lateral_factors(0.0) == pytest.approx((1.0, 2 + np.pi))
    with pytest.raises(InputError):
        godwin_odogherty_draft(-0.1, 0.04, 35.0, SOIL)
    with pytest.raises(InputError):
        SoilStrength(1500.0, 0.0, 95.0, 0.0)
    with pytest.raises(InputError):
        compute_wedge_draft(0.1, 0.0, 35.0, SOIL)
