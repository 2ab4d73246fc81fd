"""Contact laws against their closed forms, as pure functions (docs/contact_models.md,
"Verification")."""

import numpy as np
import pytest

from soilbin.engine.laws.cohesion import (
    COHESION_V1,
    COHESION_V2,
    COHESION_V2_ELASTIC,
    COHESION_V2_HALF,
    linear_cohesion_force,
)
from soilbin.engine.laws.contact import soil_contact
from soilbin.engine.laws.hscm import hscm_normal_force
from soilbin.engine.laws.rolling import apply_rolling_resistance
from soilbin.engine.laws.tangential import tangential_force


def test_hscm_loads_on_k1_and_unloads_on_k2_to_the_plastic_overlap():
    k1, k2 = 466.0, 10765.0
    d0 = 0.0
    for delta in np.linspace(1e-6, 1e-4, 50):
        f, d0, k = hscm_normal_force(delta, d0, k1, k2)
        assert f == pytest.approx(k1 * delta)
        assert k == k1
    assert d0 == pytest.approx(1e-4 * (1 - k1 / k2))
    f, d0_after, k = hscm_normal_force(0.99e-4, d0, k1, k2)
    assert f == pytest.approx(k2 * (0.99e-4 - d0))
    assert d0_after == d0 and k == k2
    assert hscm_normal_force(d0 * 0.9, d0, k1, k2)[0] == 0.0


def test_hscm_energy_returned_is_e_squared_of_energy_stored():
    e = 0.3
    k1 = 500.0
    k2 = k1 / e**2
    dmax = 2e-4
    _, d0, _ = hscm_normal_force(dmax, 0.0, k1, k2)
    stored = 0.5 * k1 * dmax**2
    returned = 0.5 * k2 * (dmax - d0) ** 2
    assert returned / stored == pytest.approx(e**2)


def test_cohesion_areas_of_both_versions():
    k, delta, r = 10000.0, 1e-4, 0.004
    v2 = linear_cohesion_force(k, delta, 0.0, r / 2, r, COHESION_V2)
    v1 = linear_cohesion_force(k, delta, 0.0, r / 2, r, COHESION_V1)
    assert v2 == pytest.approx(k * np.pi * (r / 2) * delta)
    assert v1 == pytest.approx(k * np.pi * (2 * r * delta - delta**2))
    assert v2 / v1 == pytest.approx(0.25, rel=2e-2)  # equal spheres: V2 is a quarter of V1
    assert linear_cohesion_force(k, -1e-6, 0.0, r, r, COHESION_V2) == 0.0
    half = linear_cohesion_force(k, delta, 0.0, r / 2, r, COHESION_V2_HALF)
    assert half == pytest.approx(0.5 * v2)
    wall_v1 = linear_cohesion_force(k, delta, 0.0, r, r, COHESION_V1)  # R* = R_cut = R_i
    wall_half = linear_cohesion_force(k, delta, 0.0, r, r, COHESION_V2_HALF)
    assert wall_half / wall_v1 == pytest.approx(0.5, rel=2e-2)  # against geometry: half of V1
    elastic = linear_cohesion_force(k, delta, 0.7 * delta, r / 2, r, COHESION_V2_ELASTIC)
    assert elastic == pytest.approx(0.3 * v2)  # only the elastic part of the overlap
    assert linear_cohesion_force(k, delta, 1.1 * delta, r / 2, r, COHESION_V2_ELASTIC) == 0.0


def test_v2_elastic_bond_never_pulls_while_k_pi_e2_is_below_5_y():
    """V2-elastic: F_c = k π R* (δ − δ0) and F_el = K2 (δ − δ0) with K2 = 5 R* Y / e², so the
    net force is F_el (1 − k π e² / (5 Y)): never attractive while k π e² < 5 Y — at the
    paper's set (k 11 862 J/m³, e 0.208, Y 46 574 Pa) the bond is 0.69 % of the contact force
    at every overlap of a load-unload cycle, the soil as good as cohesionless."""
    k, e, y, r_star = 11862.0, 0.208, 46574.0, 0.002
    k1 = 5 * r_star * y
    k2 = k1 / e**2
    ratio = k * np.pi * e**2 / (5 * y)
    assert ratio == pytest.approx(0.00692, abs=1e-5)
    hist = 0.0
    cycle = np.r_[np.linspace(0.0, 3e-4, 301), np.linspace(3e-4, 0.0, 301)]
    for d in cycle:
        f_el, hist, _ = hscm_normal_force(d, hist, k1, k2)
        bond = linear_cohesion_force(k, d, hist, r_star, 2 * r_star, COHESION_V2_ELASTIC)
        assert f_el - bond >= 0.0
        assert bond == pytest.approx(ratio * f_el, rel=1e-9, abs=1e-15)
    v2 = linear_cohesion_force(k, 1e-5 + hist, hist, r_star, 2 * r_star, COHESION_V2)
    assert v2 > k * np.pi * r_star * hist  # V2 keeps the pull of the flattening: k π R* δ0


def test_cohesion_pull_off_work_equals_integral_over_plastic_overlap():
    """Quasi-static unloading of a pressed pair: the work of the net force from the plastic
    overlap δ0 to separation is the cohesion integral k π R* δ0² / 2 (V2)."""
    k, r_star = 11862.0, 0.002
    k1 = 5 * r_star * 46574.0
    k2 = k1 / 0.208**2
    _, d0, _ = hscm_normal_force(2e-4, 0.0, k1, k2)
    deltas = np.linspace(2e-4, 0.0, 20001)
    net = []
    hist = d0
    for d in deltas:
        f_el, hist, _ = hscm_normal_force(d, hist, k1, k2)
        net.append(f_el - linear_cohesion_force(k, d, hist, r_star, 2 * r_star, COHESION_V2))
    net = np.array(net)
    below = deltas <= d0
    work_against_cohesion = -np.trapezoid(net[below], deltas[below])  # deltas decrease
    assert -work_against_cohesion == pytest.approx(k * np.pi * r_star * d0**2 / 2, rel=1e-4)


def test_tangential_spring_sticks_then_slides_at_coulomb_limit():
    kt, dt, limit = 400.0, 1e-4, 0.01
    xi = (0.0, 0.0, 0.0)
    f = None
    for step in range(1, 400):
        f = tangential_force(*xi, 0.0, 0.0, 1.0, 1e-3, 0.0, 0.0, dt, kt, 0.0, limit)
        xi = f[3:6]
        if not f[6]:
            assert f[0] == pytest.approx(-kt * 1e-3 * dt * step)
    assert f[6] and f[0] == pytest.approx(-limit)
    assert kt * abs(xi[0]) == pytest.approx(limit)


def test_tangential_spring_is_rotated_into_the_new_tangent_plane_keeping_its_length():
    n = np.array([0.0, np.sin(0.1), np.cos(0.1)])
    f = tangential_force(1e-5, 2e-5, 0.0, *n, 0.0, 0.0, 0.0, 1e-4, 100.0, 0.0, 1.0)
    xi = np.array(f[3:6])
    assert abs(xi @ n) < 1e-18
    assert np.linalg.norm(xi) == pytest.approx(np.hypot(1e-5, 2e-5))


def test_rolling_resistance_never_reverses_spin():
    w = apply_rolling_resistance(3.0, 4.0, 0.0, 1.0, 0.1, 0.1)
    assert np.hypot(w[0], w[1]) == pytest.approx(4.0)
    assert w[0] / w[1] == pytest.approx(0.75)
    assert apply_rolling_resistance(3.0, 4.0, 0.0, 100.0, 0.1, 0.1) == (0.0, 0.0, 0.0)


def test_mindlin_tangential_spring_is_8_g_star_root_r_star_delta():
    delta, r_star, m_star, g_star, dt = 2e-4, 0.002, 2.7e-4, 3.125e5, 1e-5
    vt = 1e-3  # tangential slip along x for one step: ξ = v_t Δt
    out = soil_contact(delta, 0.0, 0.0, 1.0, vt, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, r_star, m_star,
                       2 * r_star, 232870.0, 23.1, 0.95, 0.0, 10.0, 0.0, g_star, dt, 2, False,
                       False, True)  # fmt: skip
    kt = 8.0 * g_star * np.sqrt(r_star * delta)
    assert out[1] == pytest.approx(-kt * vt * dt, rel=1e-12)
    assert out[5] == pytest.approx(vt * dt)  # the spring ξ
