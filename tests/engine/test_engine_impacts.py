"""Impact benchmarks (docs/contact_models.md, "Verification";
Chung & Ooi 2011 tests 1–3) on the full engine."""

import numpy as np
import pytest

from soilbin.engine import ContactOptions, Particles
from soilbin.engine.neighbors import NeighborList
from soilbin.engine.simulation import Simulation
from soilbin.engine.walls import Plane
from soilbin.materials import paper_loam

R = 0.004


EXACT = 50.0  # steps per contact period for restitution to 1e-3 (timestep module docstring)


def _pair(speed, table, options=None, dt=None, n=EXACT):
    p = Particles.from_spheres([[0.0, 0, 0], [2 * R + 1e-4, 0, 0]], R, 2000.0,
                               velocity=[[speed / 2, 0, 0], [-speed / 2, 0, 0]])  # fmt: skip
    return Simulation(p, table, gravity=(0, 0, 0), threads=1, options=options, dt=dt,
                      steps_per_contact_period=n)  # fmt: skip


def _run_until_apart(sim, max_time=0.05):
    touched = False
    while sim.time < max_time:
        sim.step()
        touched |= sim.contact_count > 0
        if touched and sim.contact_count == 0:
            return
    raise AssertionError("the particles never separated")


@pytest.mark.parametrize("speed", [0.05, 0.5, 2.0])
def test_binary_impact_restitution_equals_e(speed, table_factory):
    sim = _pair(speed, table_factory(e=0.208))
    v_in = speed
    _run_until_apart(sim)
    v = sim.particles.velocity[np.argsort(sim.particles.ids)]
    assert (v[1, 0] - v[0, 0]) / v_in == pytest.approx(0.208, abs=1e-3)
    assert v[:, 0].sum() == pytest.approx(0.0, abs=1e-12)  # momentum


def test_normal_dashpot_on_top_of_hscm_lowers_the_restitution(table_factory):
    """Reported beside the exact case: the open point of docs/contact_models.md,
    "Damping factor"."""
    sim = _pair(0.5, table_factory(e=0.208), options=ContactOptions(normal_dashpot=True))
    _run_until_apart(sim)
    v = sim.particles.velocity[np.argsort(sim.particles.ids)]
    e = (v[1, 0] - v[0, 0]) / 0.5
    assert 0.15 < e < 0.2


def test_default_time_step_restitution_error_is_the_verlet_estimate(table_factory):
    sim = _pair(0.5, table_factory(e=0.208), n=20.0)
    _run_until_apart(sim)
    v = sim.particles.velocity[np.argsort(sim.particles.ids)]
    error = abs((v[1, 0] - v[0, 0]) / 0.5 / 0.208 - 1)
    assert error < 1.5 * (2 * np.pi / 20) ** 2 / 8


def _drop_on_floor(table, vz, vx=0.0, options=None):
    p = Particles.from_spheres([[0.0, 0, R + 1e-4]], R, 2000.0, velocity=[[vx, 0, vz]])
    floor = Plane("floor", 1, point=(0, 0, 0), normal=(0, 0, 1))
    return Simulation(p, table, [floor], gravity=(0, 0, 0), threads=1, options=options,
                      steps_per_contact_period=EXACT)  # fmt: skip


def _run_until_wall_release(sim, max_time=0.05):
    touched = False
    while sim.time < max_time:
        sim.step()
        c = sim.geometry.last[0, 6]
        touched |= c > 0
        if touched and c == 0:
            return
    raise AssertionError("the particle never left the wall")


@pytest.mark.parametrize("e", [0.3, 0.6, 0.9])
def test_sphere_wall_restitution(e, table_factory):
    sim = _drop_on_floor(table_factory(e_wall=e), -0.5)
    _run_until_wall_release(sim)
    assert sim.particles.velocity[0, 2] / 0.5 == pytest.approx(e, abs=1e-3)


@pytest.mark.parametrize("angle_deg", [60.0, 75.0])
def test_oblique_impact_in_gross_sliding_matches_closed_form(angle_deg, table_factory):
    """Sliding throughout the contact: Δv_t = μ(1 + e) v_n and ω = 5 μ (1 + e) v_n / (2R)
    (at 0.05 m/s the arm shortens by δ/R < 5e-3, inside the tolerance)."""
    e, mu = 0.5, 0.3
    speed = 0.05
    vn = speed * np.cos(np.radians(angle_deg))
    vt = speed * np.sin(np.radians(angle_deg))
    assert vt > 3.5 * mu * (1 + e) * vn  # the regime the closed form covers
    sim = _drop_on_floor(table_factory(e_wall=e, mu_wall=mu, damping=0.0), -vn, vx=vt)
    _run_until_wall_release(sim)
    v = sim.particles.velocity[0]
    w = sim.particles.angular_velocity[0]
    assert v[2] == pytest.approx(e * vn, rel=2e-3)
    assert v[0] == pytest.approx(vt - mu * (1 + e) * vn, rel=2e-3)
    assert -w[1] == pytest.approx(-2.5 * mu * (1 + e) * vn / R, rel=5e-3)


def test_oblique_impact_at_small_angle_sticks_and_ends_rolling_slower(table_factory):
    sim = _drop_on_floor(table_factory(e_wall=0.5, mu_wall=0.8, damping=0.0), -1.0, vx=0.05)
    _run_until_wall_release(sim)
    v = sim.particles.velocity[0]
    assert 0.0 < v[0] < 0.05  # the spring returned part of the tangential energy, not all


def test_rolling_friction_decelerates_at_the_rate_the_torque_sets(table_factory):
    """A sphere rolling on a plane under gravity: a = (5/7) μ_r g for a constant torque
    μ_r N R (arm R − δ, δ/R ≈ 1e-4)."""
    mu_r = 0.1
    table = table_factory(e_wall=0.5, mu_wall=0.9, mu_r_wall=mu_r, k_wall=0.0)
    p = Particles.from_spheres([[0.0, 0, R]], R, 2000.0, velocity=[[0.5, 0, 0]])
    p.angular_velocity[0] = [0.0, 0.5 / R, 0.0]
    floor = Plane("floor", 1, point=(0, 0, 0), normal=(0, 0, 1))
    sim = Simulation(p, table, [floor], threads=1)
    sim.run(0.05, progress=False)  # let the contact settle
    v0, t0 = sim.particles.velocity[0, 0], sim.time
    sim.run(0.2, progress=False)
    decel = (v0 - sim.particles.velocity[0, 0]) / (sim.time - t0)
    assert decel == pytest.approx(5 / 7 * mu_r * 9.81, rel=0.02)


def _rolling_sphere(table, model, speed=0.5):
    p = Particles.from_spheres([[0.0, 0, R]], R, 2000.0, velocity=[[speed, 0, 0]])
    p.angular_velocity[0] = [0.0, speed / R, 0.0]
    floor = Plane("floor", 1, point=(0, 0, 0), normal=(0, 0, 1))
    return Simulation(p, table, [floor], threads=1, options=ContactOptions(rolling_model=model))


def test_type_c_rolling_spring_decelerates_at_its_cap_and_holds_the_sphere(table_factory):
    """Type C while rolling: the spring sits at its cap μ_r R N, the same deceleration
    (5/7) μ_r g as type A; once stopped, the sphere rocks within M_max / k_r of rest."""
    mu_r = 0.1
    table = table_factory(e_wall=0.5, mu_wall=0.9, mu_r_wall=mu_r, k_wall=0.0)
    sim = _rolling_sphere(table, "C")
    sim.run(0.05, progress=False)
    v0, t0 = sim.particles.velocity[0, 0], sim.time
    sim.run(0.1, progress=False)
    decel = (v0 - sim.particles.velocity[0, 0]) / (sim.time - t0)
    assert decel == pytest.approx(5 / 7 * mu_r * 9.81, rel=0.02)
    torque = np.linalg.norm(sim.geometry.spring[0, 0, 3:])
    normal = -sim.geometry.last[0, 2]  # the floor's normal force this step
    weight = sim.particles.mass[0] * 9.81
    assert 0.5 * mu_r * R * weight < torque <= mu_r * R * normal * (1 + 1e-12)  # never past cap
    sim.run(0.8, progress=False)  # stopped (v0 / a ≈ 0.71 s), then only elastic rocking
    k_r = 2.25 * table.pair_arrays()["k1_per_radius"][0, 1] * R * mu_r**2 * R**2
    swing = mu_r * R * weight / k_r  # largest rolling angle the spring can hold, rad
    assert abs(sim.particles.angular_velocity[0, 1]) * sim.dt < swing
    assert abs(sim.particles.velocity[0, 0]) < 0.01 * v0


@pytest.mark.parametrize("eta", [0.0, 0.1])
def test_type_c_rocking_on_a_frictionless_floor_is_a_damped_oscillator(table_factory, eta):
    """A sphere resting on a frictionless floor, given a small spin: only the rolling spring
    and dashpot act, so ω_y follows I ω'' = −k_r ω − C_r ω' with I = 0.4 m R² about the
    centre, C_r = 2 η √(1.4 m R² k_r): period 2π / (ω_n √(1 − ζ²)), ω_n = √(k_r / I), and the
    peaks of one sign fall by exp(−2π ζ / √(1 − ζ²)) per period, ζ = η √(1.4 / 0.4)."""
    mu_r = 0.2
    table = table_factory(e_wall=0.5, mu_wall=0.0, mu_r_wall=mu_r, k_wall=0.0)
    p = Particles.from_spheres([[0.0, 0, R * 0.999]], R, 2000.0)
    floor = Plane("floor", 1, point=(0, 0, 0), normal=(0, 0, 1))
    sim = Simulation(p, table, [floor], threads=1,
                     options=ContactOptions(rolling_damping=eta))  # fmt: skip
    sim.run(0.05, progress=False)  # the contact settles under gravity, no spin
    m = sim.particles.mass[0]
    k_r = 2.25 * table.pair_arrays()["k1_per_radius"][0, 1] * R * mu_r**2 * R**2
    inertia = 0.4 * m * R**2
    cap = mu_r * R * m * 9.81
    w0 = 0.2 * cap / np.sqrt(k_r * inertia)  # the spring reaches a fifth of its cap
    sim.particles.angular_velocity[0] = [0.0, w0, 0.0]  # a view of the engine's array
    trace = []
    for _ in range(4000):
        sim.step()
        trace.append(sim.particles.angular_velocity[0, 1])
    w = np.array(trace)
    peaks = [k for k in range(1, len(w) - 1) if w[k - 1] < w[k] >= w[k + 1] and w[k] > 0]
    zeta = eta * np.sqrt(1.4 / 0.4)
    period = 2 * np.pi / (np.sqrt(k_r / inertia) * np.sqrt(1 - zeta**2))
    assert np.diff(peaks).mean() * sim.dt == pytest.approx(period, rel=0.02)
    decay = w[peaks[2]] / w[peaks[1]]
    assert decay == pytest.approx(np.exp(-2 * np.pi * zeta / np.sqrt(1 - zeta**2)), rel=0.03)


def test_type_c_rolling_torque_is_history_that_flips_with_its_pair():
    sim = Simulation(Particles.from_spheres([[0.0, 0, 0]], R, 2000.0), paper_loam(),
                     options=ContactOptions(rolling_model="C"), threads=1)  # fmt: skip
    assert sim.neighbors.spring.shape[1] == 6 and sim.geometry.spring.shape[2] == 6
    far = [-0.005, 0.2, 0.0]  # sets the grid origin so the pair sits in two cells
    nl = NeighborList(capacity=4, skin=0.001, history_width=6)
    nl.rebuild(np.array([[0.0, 0, 0], [0.0079, 0, 0], far]), np.full(3, R), np.full(3, -1))
    nl.spring[0] = [1e-6, 2e-6, 3e-6, 4e-9, 5e-9, 6e-9]
    order = nl.rebuild(np.array([[0.0079, 0, 0], [0.0, 0, 0], far]), np.full(3, R), np.arange(3))
    assert order.tolist() == [1, 0, 2]
    np.testing.assert_array_equal(nl.spring[0], [-1e-6, -2e-6, -3e-6, -4e-9, -5e-9, -6e-9])


def test_adhesion_captures_a_slow_sphere_that_would_otherwise_rebound(table_factory):
    free = _drop_on_floor(table_factory(e_wall=0.5), -0.01)
    _run_until_wall_release(free)
    assert free.particles.velocity[0, 2] > 0
    sticky = _drop_on_floor(table_factory(e_wall=0.5, k_wall=5e4), -0.01)
    sticky.run(0.02, progress=False)
    assert sticky.geometry.last[0, 6] == 1  # still in contact


def test_type_a_without_its_limiter_rolls_the_same_then_cannot_hold_still(table_factory):
    """EDEM's plain directional torque: while rolling the same deceleration (5/7) μ_r g; once
    the sphere has stopped, the limited torque holds ω at exactly 0, the plain one cannot (it
    overshoots ω = 0 each step, and the sphere keeps spinning to and fro in place)."""
    mu_r = 0.1
    table = table_factory(e_wall=0.5, mu_wall=0.9, mu_r_wall=mu_r, k_wall=0.0)
    options = {
        "limited": ContactOptions(rolling_model="A"),
        "plain": ContactOptions(rolling_model="A", rolling_limiter=False),
    }
    spins = {}
    for name, opts in options.items():
        p = Particles.from_spheres([[0.0, 0, R]], R, 2000.0, velocity=[[0.5, 0, 0]])
        p.angular_velocity[0] = [0.0, 0.5 / R, 0.0]
        floor = Plane("floor", 1, point=(0, 0, 0), normal=(0, 0, 1))
        sim = Simulation(p, table, [floor], threads=1, options=opts)
        sim.run(0.05, progress=False)
        v0, t0 = sim.particles.velocity[0, 0], sim.time
        sim.run(0.1, progress=False)
        decel = (v0 - sim.particles.velocity[0, 0]) / (sim.time - t0)
        assert decel == pytest.approx(5 / 7 * mu_r * 9.81, rel=0.02), name
        sim.run(0.8, progress=False)  # stopped after v0 / a ≈ 0.71 s
        trace = []
        for _ in range(50):
            sim.step()
            trace.append(sim.particles.angular_velocity[0, 1])
        spins[name] = np.array(trace)
        assert abs(sim.particles.velocity[0, 0]) < 1e-6, name  # the centre rests in both
    assert not spins["limited"].any()
    assert np.abs(spins["plain"]).max() > 1e-3  # rad/s: it never settles at ω = 0
