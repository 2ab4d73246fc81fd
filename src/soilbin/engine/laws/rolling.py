"""Rolling friction: constant directional torque (EDEM type A, Sakaguchi), CONTACT_MODELS.md §4.

τ_i = −μ_r |F_n| r_i ω̂_i. Every contact of particle i pushes against the same direction ω̂_i,
so the kernels accumulate only the magnitude Σ μ_r |F_n| r_i per particle; the integrator then
reduces |ω_i| by Δt Σ/I without letting it reverse (the limiter), which is exact for a constant
torque and removes the chatter around ω = 0.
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
