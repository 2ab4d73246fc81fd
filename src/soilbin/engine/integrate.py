"""Velocity-Verlet time integration of translation and rotation, with gravity and the
rolling-resistance limiter (:func:`soilbin.engine.laws.rolling.apply_rolling_resistance`).

``damping`` is the factor each half kick multiplies the velocities by, exp(−γ Δt/2) for a
background drag γ (1/s): 1.0 (none) in every measured stage; a preparation may use it to lay
particles down gently (a loose fill settled quasi-statically).

``active`` marks the particles that move (1); a frozen particle (0) is held where it is, at
rest, and skipped here (see :mod:`soilbin.engine.freezing`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from soilbin.engine.laws.rolling import apply_rolling_resistance, directional_torque


@njit(cache=True, inline="always")
def _kick(i, v, w, force, torque, mroll, mass, inertia, gx, gy, gz, half_dt, damping, limiter):
    inv_m = 1.0 / mass[i]
    v[i, 0] = damping * (v[i, 0] + half_dt * (force[i, 0] * inv_m + gx))
    v[i, 1] = damping * (v[i, 1] + half_dt * (force[i, 1] * inv_m + gy))
    v[i, 2] = damping * (v[i, 2] + half_dt * (force[i, 2] * inv_m + gz))
    inv_i = 1.0 / inertia[i]
    if limiter:
        wx = damping * (w[i, 0] + half_dt * torque[i, 0] * inv_i)
        wy = damping * (w[i, 1] + half_dt * torque[i, 1] * inv_i)
        wz = damping * (w[i, 2] + half_dt * torque[i, 2] * inv_i)
        w[i, 0], w[i, 1], w[i, 2] = apply_rolling_resistance(wx, wy, wz, mroll[i], inertia[i],
                                                             half_dt)  # fmt: skip
    else:
        rx, ry, rz = directional_torque(w[i, 0], w[i, 1], w[i, 2], mroll[i])
        w[i, 0] = damping * (w[i, 0] + half_dt * (torque[i, 0] + rx) * inv_i)
        w[i, 1] = damping * (w[i, 1] + half_dt * (torque[i, 1] + ry) * inv_i)
        w[i, 2] = damping * (w[i, 2] + half_dt * (torque[i, 2] + rz) * inv_i)


@njit(cache=True, inline="always")
def _kick_drift(i, x, v, w, force, torque, mroll, mass, inertia, gx, gy, gz, dt, half_dt,
                x_build, kicks, damping, limiter, moving):  # fmt: skip
    """Particle *i*'s part of :func:`kick_drift`: when *moving*, *kicks* half kicks over
    *half_dt* (s) and the drift over *dt* (s); returns its squared displacement since the last
    neighbour-list build (m²)."""
    if moving:
        for _ in range(kicks):
            _kick(i, v, w, force, torque, mroll, mass, inertia, gx, gy, gz, half_dt, damping,
                  limiter)  # fmt: skip
        x[i, 0] += dt * v[i, 0]
        x[i, 1] += dt * v[i, 1]
        x[i, 2] += dt * v[i, 2]
    dx = x[i, 0] - x_build[i, 0]
    dy = x[i, 1] - x_build[i, 1]
    dz = x[i, 2] - x_build[i, 2]
    return dx * dx + dy * dy + dz * dz


@njit(parallel=True, cache=True)
def half_kick(
    v,
    w,
    force,
    torque,
    mroll,
    mass,
    inertia,
    gx,
    gy,
    gz,
    half_dt,
    damping=1.0,
    active=None,
    limiter=True,
):
    """v += ½Δt (F/m + g); ω += ½Δt τ/I with the rolling resistance over ½Δt (by default
    with the limiter that never reverses ω; ``limiter=False``: EDEM's plain directional torque).

    Examples
    --------
    >>> v = np.zeros((1, 3)); w = np.zeros((1, 3)); f = np.array([[2.0, 0, 0]])
    >>> half_kick(v, w, f, np.zeros((1, 3)), np.zeros(1), np.ones(1), np.ones(1), 0, 0, 0, 0.5)
    >>> v.tolist()
    [[1.0, 0.0, 0.0]]
    """
    for i in prange(v.shape[0]):
        if active is None or active[i]:
            _kick(i, v, w, force, torque, mroll, mass, inertia, gx, gy, gz, half_dt, damping,
                  limiter)  # fmt: skip


@njit(parallel=True, cache=True)
def kick_drift(
    x, v, w, force, torque, mroll, mass, inertia, gx, gy, gz, dt, x_build, nchunks, kicks=1,
    damping=1.0, active=None, limiter=True,
):  # fmt: skip
    """The first half of a Verlet step in one pass: v += ½Δt (F/m + g), ω likewise (with
    rolling resistance), x += Δt v; zero the force accumulators; return the largest squared
    displacement since the last neighbour-list build, m² (NaN if some position is not finite).

    With ``kicks=2`` the previous step's closing half kick (same forces) is applied first, in
    the same pass: the arithmetic of :func:`half_kick` followed by ``kicks=1``, bit for bit.

    Examples
    --------
    >>> x = np.zeros((1, 3)); v = np.zeros((1, 3)); f = np.array([[2.0, 0, 0]])
    >>> kick_drift(x, v, np.zeros((1, 3)), f, np.zeros((1, 3)), np.zeros(1), np.ones(1),
    ...            np.ones(1), 0, 0, 0, 0.5, np.zeros((1, 3)), 1, 2)
    0.25
    >>> v.tolist(), f.tolist()
    ([[1.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]])
    """
    n = x.shape[0]
    half_dt = 0.5 * dt
    size = (n + nchunks - 1) // nchunks
    worst = np.zeros(nchunks)
    for c in prange(nchunks):
        m = 0.0
        for i in range(c * size, min(n, (c + 1) * size)):
            d2 = _kick_drift(i, x, v, w, force, torque, mroll, mass, inertia, gx, gy, gz, dt,
                             half_dt, x_build, kicks, damping, limiter,
                             active is None or active[i])  # fmt: skip
            if d2 > m or d2 != d2:  # a NaN sticks, so the caller sees a broken state
                m = d2
            force[i, 0] = 0.0
            force[i, 1] = 0.0
            force[i, 2] = 0.0
            torque[i, 0] = 0.0
            torque[i, 1] = 0.0
            torque[i, 2] = 0.0
            mroll[i] = 0.0
        worst[c] = m
    return worst.max()
