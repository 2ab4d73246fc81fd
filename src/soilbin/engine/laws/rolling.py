"""Rolling friction (docs/contact_models.md, "Rolling friction").

Type A (EDEM's default, Sakaguchi): constant directional torque τ_i = −μ_r |F_n| r_i ω̂_i.
Every contact of particle i pushes against the same direction ω̂_i, so the kernels accumulate
only the magnitude Σ μ_r |F_n| r_i per particle. With the limiter (``rolling_limiter``) the
integrator reduces |ω_i| by Δt Σ/I without letting it reverse, which is exact for a constant
torque, removes the chatter around ω = 0 and holds a particle still under any torque below Σ
(a static rolling resistance). Without it the torque −Σ ω̂_i (from the spin the forces were
computed with) is applied as it is — EDEM's standard model: it chatters around ω = 0, and a
particle under a torque below Σ creeps.

Type C (elastic–plastic spring-dashpot, Ai et al. 2011): a torque M per contact, history like
the tangential spring, built by the relative rolling rotation, ΔM = −k_r ω_r Δt with
k_r = 2.25 K1 μ_r² R_r², and capped at μ_r R_r F_n; plus, while the spring is below its cap,
a viscous torque −C_r ω_r with C_r = 2 η_r √(I_r k_r) (not history; Ai's f = 0 once the cap is
reached), I_r the rolling inertia about the contact point, 1/I_r = Σ 1/(I + m r²).
"""

import math

from numba import njit


@njit(cache=True)
def rolling_torque_magnitude(mu_r, normal_force, arm):
    """Magnitude of the rolling resistance torque, N·m.

    Examples
    --------
    >>> rolling_torque_magnitude(0.29, 1.0, 0.004)
    0.00116
    """
    return mu_r * abs(normal_force) * arm


@njit(cache=True)
def directional_torque(wx, wy, wz, torque_magnitude):
    """EDEM's standard (type A) rolling torque on a spinning particle, −τ ω̂, N·m; zero while
    the particle does not spin. Applied as is, without :func:`apply_rolling_resistance`'s
    limiter, it overshoots ω = 0 within a step and chatters there, and a particle under a
    torque smaller than τ creeps (Ai et al. 2011 on type A models).

    Examples
    --------
    >>> [round(t, 12) for t in directional_torque(0.0, 3.0, 4.0, 2.0)]
    [-0.0, -1.2, -1.6]
    >>> directional_torque(0.0, 0.0, 0.0, 2.0)
    (0.0, 0.0, 0.0)
    """
    w = math.sqrt(wx * wx + wy * wy + wz * wz)
    if w == 0.0:
        return 0.0, 0.0, 0.0
    s = -torque_magnitude / w
    return wx * s, wy * s, wz * s


@njit(cache=True)
def apply_rolling_resistance(wx, wy, wz, torque_magnitude, inertia, dt):
    """Reduce the angular velocity's magnitude by Δt τ / I, never reversing it.

    Examples
    --------
    >>> apply_rolling_resistance(0.0, 0.0, 10.0, 1.0, 0.5, 1.0)
    (0.0, 0.0, 8.0)
    >>> apply_rolling_resistance(0.0, 0.0, 1.0, 1.0, 0.5, 1.0)
    (0.0, 0.0, 0.0)
    """
    w = math.sqrt(wx * wx + wy * wy + wz * wz)
    if w == 0.0 or torque_magnitude == 0.0:
        return wx, wy, wz
    reduced = w - dt * torque_magnitude / inertia
    if reduced <= 0.0:
        return 0.0, 0.0, 0.0
    s = reduced / w
    return wx * s, wy * s, wz * s


@njit(cache=True, inline="always")
def rolling_spring_torque(mx, my, mz, nx, ny, nz, wrx, wry, wrz, dt, kr, limit):
    """Type C rolling torque on particle i after one step, N·m (also its new history).

    Parameters
    ----------
    mx, my, mz : float
        Rolling torque from the previous step, N·m.
    nx, ny, nz : float
        Unit contact normal.
    wrx, wry, wrz : float
        Angular velocity of i relative to the other body, rad/s (its twist about n is dropped).
    dt : float
        Time step, s.
    kr : float
        Rolling stiffness, N·m/rad.
    limit : float
        Largest torque μ_r R_r F_n, N·m (≥ 0).

    Examples
    --------
    >>> [round(c, 12) for c in rolling_spring_torque(0., 0., 0., 0., 0., 1., 2., 0., 5.,
    ...                                              1e-3, 0.1, 1.0)]  # −k_r ω_t Δt
    [-0.0002, 0.0, 0.0]
    >>> rolling_spring_torque(0., 0., 0., 0., 0., 1., 2., 0., 0., 1.0, 1.0, 0.5)  # capped
    (-0.5, 0.0, 0.0)
    """
    old2 = mx * mx + my * my + mz * mz
    mn = mx * nx + my * ny + mz * nz
    mx -= mn * nx  # rotate into the current tangent plane, keeping the magnitude
    my -= mn * ny
    mz -= mn * nz
    new2 = mx * mx + my * my + mz * mz
    scale = math.sqrt(old2 / new2) if (new2 > 0.0 and mn != 0.0) else 1.0
    wn = wrx * nx + wry * ny + wrz * nz
    mx = mx * scale - kr * (wrx - wn * nx) * dt
    my = my * scale - kr * (wry - wn * ny) * dt
    mz = mz * scale - kr * (wrz - wn * nz) * dt
    m2 = mx * mx + my * my + mz * mz
    s = limit / math.sqrt(m2) if m2 > limit * limit else 1.0
    return mx * s, my * s, mz * s


@njit(cache=True, inline="always")
def rolling_inertia(mass, radius):
    """A sphere's moment of inertia about a point of its surface, I + m r² = 1.4 m r², kg·m².

    Examples
    --------
    >>> rolling_inertia(2.0, 0.5)
    0.7
    """
    return 1.4 * mass * radius * radius


@njit(cache=True, inline="always")
def rolling_damping_torque(mx, my, mz, nx, ny, nz, wrx, wry, wrz, kr, inertia, eta, limit):
    """Viscous part of the type C rolling torque on particle i, N·m: −C_r ω_r,t with
    C_r = 2 η_r √(I_r k_r) while the spring torque M (after this step) is below its cap, zero
    once it has reached the cap (the contact rolls: full mobilisation, Ai et al. 2011, f = 0).

    Parameters
    ----------
    mx, my, mz : float
        The spring torque of this step (:func:`rolling_spring_torque`), N·m.
    nx, ny, nz : float
        Unit contact normal.
    wrx, wry, wrz : float
        Angular velocity of i relative to the other body, rad/s (its twist about n is dropped).
    kr : float
        Rolling stiffness, N·m/rad.
    inertia : float
        Rolling inertia I_r of the pair (:func:`rolling_inertia`; 1/I_r = 1/I_i + 1/I_j), kg·m².
    eta : float
        Damping ratio η_r (0: no viscous term).
    limit : float
        Largest spring torque μ_r R_r F_n, N·m.

    Examples
    --------
    >>> [round(c, 12) for c in rolling_damping_torque(0., 0., 0., 0., 0., 1., 2., 0., 5.,
    ...                                               1.0, 1.0, 0.5, 1.0)]  # −C_r ω_t, C_r = 1
    [-2.0, -0.0, -0.0]
    >>> rolling_damping_torque(1., 0., 0., 0., 0., 1., 2., 0., 0., 1.0, 1.0, 0.5, 1.0)  # at cap
    (0.0, 0.0, 0.0)
    """
    if eta == 0.0 or mx * mx + my * my + mz * mz >= limit * limit * (1.0 - 1e-9):
        return 0.0, 0.0, 0.0
    cr = 2.0 * eta * math.sqrt(inertia * kr)
    wn = wrx * nx + wry * ny + wrz * nz
    return -cr * (wrx - wn * nx), -cr * (wry - wn * ny), -cr * (wrz - wn * nz)
