"""Particle–particle contact forces over the half neighbour list, each pair computed once.

Race-free on many threads by chunk colouring: the cell-sorted particles are cut into chunks
longer than the list's largest index distance D, so a pair (i, j > i) starting in chunk c
writes only to chunks c and c + 1; all even chunks run in parallel, then all odd ones. The
summation order per particle is fixed, so a seeded run is deterministic whatever the threads.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from soilbin.engine.laws.contact import soil_contact
from soilbin.engine.options import FASTMATH


@njit(cache=True, fastmath=FASTMATH)
def _pair_rows(
    lo, hi, x, v, w, radius, mass, material, start, nbr, hd0, hxi, force, torque, mroll,
    k1r, inv_e2, ktf, damp, mu_s, mu_r, coh, dt, coh_version, dashpot, use_net,
):  # fmt: skip
    contacts = 0
    for i in range(lo, hi):
        ri = radius[i]
        mi_ = mass[i]
        ai_mat = material[i]
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            dz = x[j, 2] - x[i, 2]
            rsum = ri + radius[j]
            d2 = dx * dx + dy * dy + dz * dz
            if d2 >= rsum * rsum:
                hd0[k] = 0.0
                hxi[k, 0] = 0.0
                hxi[k, 1] = 0.0
                hxi[k, 2] = 0.0
                continue
            contacts += 1
            d = np.sqrt(d2)
            nx = dx / d
            ny = dy / d
            nz = dz / d
            delta = rsum - d
            rj = radius[j]
            r_star = ri * rj / rsum
            m_star = mi_ * mass[j] / (mi_ + mass[j])
            ai = ri - 0.5 * delta
            aj = rj - 0.5 * delta
            # velocity of i relative to j at the contact point
            sx = ai * w[i, 0] + aj * w[j, 0]
            sy = ai * w[i, 1] + aj * w[j, 1]
            sz = ai * w[i, 2] + aj * w[j, 2]
            vcx = v[i, 0] - v[j, 0] + (sy * nz - sz * ny)
            vcy = v[i, 1] - v[j, 1] + (sz * nx - sx * nz)
            vcz = v[i, 2] - v[j, 2] + (sx * ny - sy * nx)
            bj = material[j]
            fnet, ftx, fty, ftz, d0n, xx, xy, xz, flim = soil_contact(
                delta, nx, ny, nz, vcx, vcy, vcz, hd0[k], hxi[k, 0], hxi[k, 1],
                hxi[k, 2], r_star, m_star, 2.0 * r_star, k1r[ai_mat, bj], inv_e2[ai_mat, bj],
                ktf[ai_mat, bj], damp[ai_mat, bj], mu_s[ai_mat, bj], coh[ai_mat, bj], dt,
                coh_version, dashpot, use_net,
            )  # fmt: skip
            hd0[k] = d0n
            hxi[k, 0] = xx
            hxi[k, 1] = xy
            hxi[k, 2] = xz
            fx = -fnet * nx + ftx
            fy = -fnet * ny + fty
            fz = -fnet * nz + ftz
            force[i, 0] += fx
            force[i, 1] += fy
            force[i, 2] += fz
            force[j, 0] -= fx
            force[j, 1] -= fy
            force[j, 2] -= fz
            # torque: (a n) × F_t on i, and the same sense on j (its arm is −a_j n, force −F_t)
            tx = ny * ftz - nz * fty
            ty = nz * ftx - nx * ftz
            tz = nx * fty - ny * ftx
            torque[i, 0] += ai * tx
            torque[i, 1] += ai * ty
            torque[i, 2] += ai * tz
            torque[j, 0] += aj * tx
            torque[j, 1] += aj * ty
            torque[j, 2] += aj * tz
            mr = mu_r[ai_mat, bj] * flim
            mroll[i] += mr * ai
            mroll[j] += mr * aj
    return contacts


@njit(parallel=True, cache=True)
def _pair_phase(
    phase, chunk, x, v, w, radius, mass, material, start, nbr, hd0, hxi, force, torque, mroll,
    k1r, inv_e2, ktf, damp, mu_s, mu_r, coh, dt, coh_version, dashpot, use_net,
):  # fmt: skip
    n = x.shape[0]
    nchunks = (n + chunk - 1) // chunk
    ntasks = (nchunks - phase + 1) // 2
    found = np.zeros(max(ntasks, 1), np.int64)
    for t in prange(ntasks):
        c = 2 * t + phase
        found[t] = _pair_rows(
            c * chunk, min(n, (c + 1) * chunk), x, v, w, radius, mass, material, start, nbr,
            hd0, hxi, force, torque, mroll, k1r, inv_e2, ktf, damp, mu_s, mu_r, coh, dt,
            coh_version, dashpot, use_net,
        )  # fmt: skip
    return found.sum()


def chunk_length(n: int, max_index_distance: int, threads: int) -> int:
    """Chunk length for the colouring: longer than the index distance, ≥ 4 chunks per thread
    where the system allows it (or one chunk, computed serially, when it does not).

    Examples
    --------
    >>> chunk_length(100000, 2000, 2)
    6250
    >>> chunk_length(1000, 900, 2)
    1000
    """
    if n == 0:
        return 1
    target = max(n // (8 * max(threads, 1)), 1)
    length = max(target, max_index_distance + 1)
    return min(length, n) if 2 * length <= n else n


def pair_forces(sim_arrays, nl, tables, dt, options, threads) -> int:
    """Add all particle–particle contact forces into the force, torque and rolling arrays.

    Returns the number of particle pairs in contact.
    """
    p = sim_arrays
    n = len(p["radius"])
    chunk = chunk_length(n, nl.max_index_distance, threads)
    args = (
        p["position"], p["velocity"], p["angular_velocity"], p["radius"], p["mass"],
        p["material"], nl.start, nl.nbr, nl.delta0, nl.spring, p["force"], p["torque"],
        p["rolling"], tables["k1_per_radius"], tables["inv_e2"], tables["kt_factor"],
        tables["damping"], tables["mu_s"], tables["mu_r"], tables["cohesion"], dt,
        options.cohesion_code, options.normal_dashpot, options.limits_use_net_force,
    )  # fmt: skip
    contacts = _pair_phase(0, chunk, *args)
    if chunk < n:
        contacts += _pair_phase(1, chunk, *args)
    return int(contacts)
