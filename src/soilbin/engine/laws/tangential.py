"""Incremental tangential spring with dashpot and Coulomb limit
(docs/contact_models.md, "Tangential spring", H1).

k_t = stiffness_factor · K1, c_t = 2 · damping_factor · √(m* k_t). The spring ξ is history: each
step it is rotated into the current tangent plane (keeping its length), then incremented by
v_t Δt. F_t = −k_t ξ − c_t v_t, capped at μ_s F_n; when sliding, ξ is rescaled so that
k_t |ξ| = μ_s F_n and the dashpot is dropped.
"""

import math

from numba import njit


@njit(cache=True, inline="always")
def tangential_force(xix, xiy, xiz, nx, ny, nz, vtx, vty, vtz, dt, kt, ct, limit):
    """Tangential force on particle i and the updated spring.

    Parameters
    ----------
    xix, xiy, xiz : float
        Tangential spring ξ from the previous step, m.
    nx, ny, nz : float
        Unit contact normal (from i towards the other body).
    vtx, vty, vtz : float
        Tangential velocity of i relative to the other body at the contact point, m/s.
    dt : float
        Time step, s.
    kt, ct : float
        Tangential stiffness N/m and damping coefficient N·s/m.
    limit : float
        Coulomb limit μ_s F_n, N (≥ 0).

    Returns
    -------
    tuple
        (ftx, fty, ftz, xix, xiy, xiz, sliding): force on i in N, the new spring in m, and
        whether the contact slides.

    Examples
    --------
    >>> f = tangential_force(0., 0., 0., 0., 0., 1., 1e-3, 0., 0., 1e-4, 100., 0., 1.)
    >>> round(f[0], 12)  # -k_t v_t Δt
    -1e-05
    """
    old2 = xix * xix + xiy * xiy + xiz * xiz
    if old2 > 0.0:
        # rotate the old spring into the current tangent plane, keeping its length
        xin = xix * nx + xiy * ny + xiz * nz
        xix -= xin * nx
        xiy -= xin * ny
        xiz -= xin * nz
        new2 = xix * xix + xiy * xiy + xiz * xiz
        if new2 > 0.0 and xin != 0.0:
            scale = math.sqrt(old2 / new2)
            xix *= scale
            xiy *= scale
            xiz *= scale
    xix += vtx * dt
    xiy += vty * dt
    xiz += vtz * dt
    ftx = -kt * xix - ct * vtx
    fty = -kt * xiy - ct * vty
    ftz = -kt * xiz - ct * vtz
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    if ft2 > limit * limit:
        s = limit / math.sqrt(ft2)
        ftx *= s
        fty *= s
        ftz *= s
        xix = -ftx / kt
        xiy = -fty / kt
        xiz = -ftz / kt
        return ftx, fty, ftz, xix, xiy, xiz, True
    return ftx, fty, ftz, xix, xiy, xiz, False
