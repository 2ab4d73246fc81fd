"""Particle–particle contact forces over the half neighbour list, each pair computed once.

Race-free on many threads by chunk colouring: the cell-sorted particles are cut into chunks
longer than the list's largest index distance D, so a pair (i, j > i) starting in chunk c
writes only to chunks c and c + 1; all even chunks run in parallel, then all odd ones.

Within a chunk the contact law runs on SIMD lanes: the list's entries are walked flat (each
entry knows its row) and, without branches, the ones in contact are staged, a block at a
time, into one buffer of rows (relative position and velocity, spins, radii, masses, history,
pair parameters); the law
(:func:`soilbin.engine.laws.contact.soil_contact`, the same function the geometry contacts use)
runs over the block as one loop the compiler vectorises; then the forces, torques, rolling
limits and new history are scattered back in list order. Partial blocks are padded to whole
vector widths, so every contact takes the same code path and, the summation order per particle
being fixed, a seeded run is deterministic whatever the threads.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from soilbin.engine.laws.contact import soil_contact
from soilbin.engine.laws.kinematics import contact_velocity, rolling_stiffness, torque_arm
from soilbin.engine.laws.rolling import (
    rolling_damping_torque,
    rolling_inertia,
    rolling_spring_torque,
)
from soilbin.engine.options import FASTMATH
from soilbin.engine.records import PackedLaw, PairList, law_choices, soil_arrays

BLOCK = 256  # contacts staged per law evaluation
ROW = BLOCK + 8  # row stride of the staging buffer, padded so rows do not share cache sets
N_IN = 31  # staged rows: 0–2 x_j − x_i, 3–6 R_i R_j m_i m_j, 7–9 v_i − v_j, 10–15 ω_i ω_j,
# 16–19 δ0 ξ, 20–27 k1/R, 1/e², k_t factor, damping, μ_s, μ_r, cohesion, G*, 28–30 type C M
N_OUT = 19  # result rows: F on i, n × F_t, a_i, a_j, μ_r F (type A), δ0, ξ, M, M_d (type C)
OUT = N_IN * ROW
LANES = 32  # partial blocks are padded to a multiple of this many contacts
PAIR_PARAMETERS = ("k1_per_radius", "inv_e2", "kt_factor", "damping", "mu_s", "mu_r", "cohesion",
                   "g_star")  # fmt: skip
N_PARAMETERS = len(PAIR_PARAMETERS)


@njit(cache=True, inline="always", fastmath=FASTMATH, error_model="numpy")
def _staged_pair(S, b):
    # radii, unit normal from i to j, overlap and R* of staged contact b (d > 0: it overlaps)
    dx = S[0 * ROW + b]
    dy = S[1 * ROW + b]
    dz = S[2 * ROW + b]
    ri = S[3 * ROW + b]
    rj = S[4 * ROW + b]
    rsum = ri + rj
    d = math.sqrt(dx * dx + dy * dy + dz * dz)
    return ri, rj, dx / d, dy / d, dz / d, rsum - d, ri * rj / rsum


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _law_block(nb, S, dt, coh_version, dashpot, use_net, mindlin):
    # one straight loop over staged contacts with fixed row offsets: vectorised by LLVM
    # (error_model="numpy" lets divisions vectorise)
    for b in range(nb):
        ri, rj, nx, ny, nz, delta, r_star = _staged_pair(S, b)
        mi = S[5 * ROW + b]
        mj = S[6 * ROW + b]
        m_star = mi * mj / (mi + mj)
        ai = torque_arm(ri, 0.5 * delta)
        aj = torque_arm(rj, 0.5 * delta)
        vcx, vcy, vcz = contact_velocity(
            S[7 * ROW + b], S[8 * ROW + b], S[9 * ROW + b],
            ai * S[10 * ROW + b] + aj * S[13 * ROW + b],
            ai * S[11 * ROW + b] + aj * S[14 * ROW + b],
            ai * S[12 * ROW + b] + aj * S[15 * ROW + b], nx, ny, nz,
        )  # fmt: skip
        fnet, ftx, fty, ftz, d0n, xx, xy, xz, flim = soil_contact(
            delta, nx, ny, nz, vcx, vcy, vcz, S[16 * ROW + b], S[17 * ROW + b],
            S[18 * ROW + b], S[19 * ROW + b], r_star, m_star, 2.0 * r_star, S[20 * ROW + b],
            S[21 * ROW + b], S[22 * ROW + b], S[23 * ROW + b], S[24 * ROW + b],
            S[26 * ROW + b], S[27 * ROW + b], dt, coh_version, dashpot, use_net, mindlin,
        )  # fmt: skip
        S[OUT + 0 * ROW + b] = -fnet * nx + ftx
        S[OUT + 1 * ROW + b] = -fnet * ny + fty
        S[OUT + 2 * ROW + b] = -fnet * nz + ftz
        # torque: (a n) × F_t on i, and the same sense on j (its arm is −a_j n, force −F_t)
        S[OUT + 3 * ROW + b] = ny * ftz - nz * fty
        S[OUT + 4 * ROW + b] = nz * ftx - nx * ftz
        S[OUT + 5 * ROW + b] = nx * fty - ny * ftx
        S[OUT + 6 * ROW + b] = ai
        S[OUT + 7 * ROW + b] = aj
        S[OUT + 8 * ROW + b] = S[25 * ROW + b] * flim
        S[OUT + 9 * ROW + b] = d0n
        S[OUT + 10 * ROW + b] = xx
        S[OUT + 11 * ROW + b] = xy
        S[OUT + 12 * ROW + b] = xz


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _rolling_block(nb, S, dt, eta):
    # type C: the rolling spring and dashpot of each staged contact, from the law's μ_r F (then
    # zeroed, as no type A torque is left); a loop of its own, so that both loops vectorise
    for b in range(nb):
        ri, rj, nx, ny, nz, _, r_star = _staged_pair(S, b)
        mu_r = S[25 * ROW + b]
        kr = rolling_stiffness(S[20 * ROW + b], r_star, mu_r)
        limit = S[OUT + 8 * ROW + b] * r_star
        wrx = S[10 * ROW + b] - S[13 * ROW + b]
        wry = S[11 * ROW + b] - S[14 * ROW + b]
        wrz = S[12 * ROW + b] - S[15 * ROW + b]
        mx, my, mz = rolling_spring_torque(S[28 * ROW + b], S[29 * ROW + b], S[30 * ROW + b],
                                           nx, ny, nz, wrx, wry, wrz, dt, kr, limit)  # fmt: skip
        ii = rolling_inertia(S[5 * ROW + b], ri)
        ij = rolling_inertia(S[6 * ROW + b], rj)
        dx, dy, dz = rolling_damping_torque(mx, my, mz, nx, ny, nz, wrx, wry, wrz, kr,
                                            ii * ij / (ii + ij), eta, limit)  # fmt: skip
        S[OUT + 8 * ROW + b] = 0.0
        S[OUT + 13 * ROW + b] = mx
        S[OUT + 14 * ROW + b] = my
        S[OUT + 15 * ROW + b] = mz
        S[OUT + 16 * ROW + b] = dx
        S[OUT + 17 * ROW + b] = dy
        S[OUT + 18 * ROW + b] = dz


@njit(cache=True)
def _stage(e, end, owner, x, v, w, radius, mass, material, n_mat, nbr, hd0, hxi, S, at,
           rolling_spring, active, start, row_live):  # fmt: skip
    """Stage the list entries e.. that are in contact, one of them moving, until the block is
    full or entry *end* is reached; returns (e, nb). Branch-free: every entry is written to the
    next lane, which only such a contact keeps, and every entry's history is zeroed after it is
    read (contacts get theirs back from the law) — but a contact of two frozen particles keeps
    its history untouched, and the rows of frozen particles with only frozen neighbours
    (``row_live`` False) are skipped whole."""
    nb = 0
    while e < end and nb < BLOCK:
        i = owner[e]
        if not row_live[i]:  # a frozen particle whose neighbours are all frozen: skip its row
            e = start[i + 1]
            continue
        j = nbr[e]
        dx = x[j, 0] - x[i, 0]
        dy = x[j, 1] - x[i, 1]
        dz = x[j, 2] - x[i, 2]
        ri = radius[i]
        rj = radius[j]
        S[0 * ROW + nb] = dx
        S[1 * ROW + nb] = dy
        S[2 * ROW + nb] = dz
        S[3 * ROW + nb] = ri
        S[4 * ROW + nb] = rj
        S[5 * ROW + nb] = mass[i]
        S[6 * ROW + nb] = mass[j]
        S[7 * ROW + nb] = v[i, 0] - v[j, 0]
        S[8 * ROW + nb] = v[i, 1] - v[j, 1]
        S[9 * ROW + nb] = v[i, 2] - v[j, 2]
        S[10 * ROW + nb] = w[i, 0]
        S[11 * ROW + nb] = w[i, 1]
        S[12 * ROW + nb] = w[i, 2]
        S[13 * ROW + nb] = w[j, 0]
        S[14 * ROW + nb] = w[j, 1]
        S[15 * ROW + nb] = w[j, 2]
        S[16 * ROW + nb] = hd0[e]
        S[17 * ROW + nb] = hxi[e, 0]
        S[18 * ROW + nb] = hxi[e, 1]
        S[19 * ROW + nb] = hxi[e, 2]
        rsum = ri + rj
        touching = dx * dx + dy * dy + dz * dz < rsum * rsum
        moving = active[i] | active[j]
        kept = 1.0 if touching and not moving else 0.0  # a frozen pair keeps its history
        hd0[e] *= kept
        hxi[e, 0] *= kept
        hxi[e, 1] *= kept
        hxi[e, 2] *= kept
        if rolling_spring:
            S[28 * ROW + nb] = hxi[e, 3]
            S[29 * ROW + nb] = hxi[e, 4]
            S[30 * ROW + nb] = hxi[e, 5]
            hxi[e, 3] *= kept
            hxi[e, 4] *= kept
            hxi[e, 5] *= kept
        at[0, nb] = i
        at[1, nb] = j
        at[2, nb] = e
        at[3, nb] = material[i] * n_mat + material[j]
        nb += touching and moving
        e += 1
    return e, nb


@njit(cache=True)
def _stage_parameters(nb, S, parameters, at, uniform):
    # pair parameters by pair type; with one pair type the rows were filled once per chunk
    if uniform:
        return
    for q in range(N_PARAMETERS):
        for b in range(nb):
            S[(20 + q) * ROW + b] = parameters[q, at[3, b]]


@njit(cache=True)
def _pad(nb, S):
    # copy the last staged contact into the lanes up to a multiple of LANES
    full = min(BLOCK, (nb + LANES - 1) // LANES * LANES)
    for r in range(N_IN):
        for b in range(nb, full):
            S[r * ROW + b] = S[r * ROW + nb - 1]
    return full


@njit(cache=True, inline="always")
def _add_opposite(a, i, j, x, y, z):
    """Add the vector (*x*, *y*, *z*) to row *i* of *a* and its opposite to row *j*."""
    a[i, 0] += x
    a[i, 1] += y
    a[i, 2] += z
    a[j, 0] -= x
    a[j, 1] -= y
    a[j, 2] -= z


@njit(cache=True)
def _scatter(nb, S, at, hd0, hxi, force, torque, mroll, rolling_spring):
    for b in range(nb):
        i = at[0, b]
        j = at[1, b]
        k = at[2, b]
        hd0[k] = S[OUT + 9 * ROW + b]
        hxi[k, 0] = S[OUT + 10 * ROW + b]
        hxi[k, 1] = S[OUT + 11 * ROW + b]
        hxi[k, 2] = S[OUT + 12 * ROW + b]
        fx = S[OUT + 0 * ROW + b]
        fy = S[OUT + 1 * ROW + b]
        fz = S[OUT + 2 * ROW + b]
        _add_opposite(force, i, j, fx, fy, fz)
        ai = S[OUT + 6 * ROW + b]
        aj = S[OUT + 7 * ROW + b]
        tx = S[OUT + 3 * ROW + b]
        ty = S[OUT + 4 * ROW + b]
        tz = S[OUT + 5 * ROW + b]
        torque[i, 0] += ai * tx
        torque[i, 1] += ai * ty
        torque[i, 2] += ai * tz
        torque[j, 0] += aj * tx
        torque[j, 1] += aj * ty
        torque[j, 2] += aj * tz
        mr = S[OUT + 8 * ROW + b]
        mroll[i] += mr * ai
        mroll[j] += mr * aj
        if rolling_spring:  # the rolling torque M + M_d on i, the opposite on j; M is history
            mx = S[OUT + 13 * ROW + b]
            my = S[OUT + 14 * ROW + b]
            mz = S[OUT + 15 * ROW + b]
            hxi[k, 3] = mx
            hxi[k, 4] = my
            hxi[k, 5] = mz
            mx += S[OUT + 16 * ROW + b]
            my += S[OUT + 17 * ROW + b]
            mz += S[OUT + 18 * ROW + b]
            _add_opposite(torque, i, j, mx, my, mz)


@njit(parallel=True, cache=True)
def _pair_phase(phase, chunk, soil, pairs, law, choices, dt):
    """The pair forces of every other chunk of *chunk* list rows, from chunk *phase* (0 or 1):
    chunks of one phase share no particle, so they run in parallel. *soil*, *pairs*, *law* and
    *choices* are a :class:`~soilbin.engine.records.SoilArrays`, ``PairList``, ``PackedLaw``
    and ``LawChoices``; *dt* the time step, s. Returns the contacts computed."""
    active, x, v, w, radius, mass, material, force, torque, mroll = soil
    start, owner, nbr, hd0, hxi, row_live = pairs
    parameters, n_mat, uniform = law
    coh_version, dashpot, use_net, mindlin, rolling_spring, rolling_damping = choices
    n = x.shape[0]
    nchunks = (n + chunk - 1) // chunk
    ntasks = (nchunks - phase + 1) // 2
    found = np.zeros(max(ntasks, 1), np.int64)
    for t in prange(ntasks):
        c = 2 * t + phase
        S = np.empty((N_IN + N_OUT) * ROW)
        at = np.empty((4, BLOCK), np.int64)
        if uniform >= 0:
            for q in range(N_PARAMETERS):
                S[(20 + q) * ROW : (20 + q) * ROW + BLOCK] = parameters[q, uniform]
        e = start[c * chunk]
        end = start[min(n, (c + 1) * chunk)]
        total = 0
        while e < end:
            e, nb = _stage(e, end, owner, x, v, w, radius, mass, material, n_mat, nbr, hd0, hxi,
                           S, at, rolling_spring, active, start, row_live)  # fmt: skip
            if nb == 0:
                continue
            _stage_parameters(nb, S, parameters, at, uniform >= 0)
            lanes = _pad(nb, S)
            _law_block(lanes, S, dt, coh_version, dashpot, use_net, mindlin)
            if rolling_spring:
                _rolling_block(lanes, S, dt, rolling_damping)
            _scatter(nb, S, at, hd0, hxi, force, torque, mroll, rolling_spring)
            total += nb
        found[t] = total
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


@njit(parallel=True, cache=True)
def live_rows(start, nbr, active, out):
    """Mark the rows of the half list that hold a moving particle: the row's own particle or
    one of its neighbours is active (*out*, bool per particle).

    Examples
    --------
    >>> out = np.empty(3, np.bool_)
    >>> live_rows(np.array([0, 1, 2, 2]), np.array([1, 2], np.int32),
    ...           np.array([False, False, True]), out)
    >>> out.tolist()
    [False, True, True]
    """
    for i in prange(start.shape[0] - 1):
        live = active[i]
        for e in range(start[i], start[i + 1]):
            live |= active[nbr[e]]
        out[i] = live


def pair_forces(sim_arrays, nl, tables, dt, options, threads, row_live=None) -> int:
    """Add all particle–particle contact forces into the force, torque and rolling arrays.

    Returns the number of particle pairs in contact (pairs of two frozen particles are not
    computed, nor counted). *row_live* (see :func:`live_rows`; default: every row) lets the
    kernel skip the rows of frozen particles with only frozen neighbours.
    """
    p = sim_arrays
    n = len(p["radius"])
    if n == 0:
        return 0
    chunk = chunk_length(n, nl.max_index_distance, threads)
    n_mat = len(tables["k1_per_radius"])
    parameters = np.ascontiguousarray([tables[k].ravel() for k in PAIR_PARAMETERS])
    material = p["material"]
    first = int(material.min())
    uniform = first * n_mat + first if first == int(material.max()) else -1
    soil = soil_arrays(p)
    live = np.ones(n, np.bool_) if row_live is None else row_live
    pairs = PairList(nl.start, nl.owner, nl.nbr, nl.delta0, nl.spring, live)
    law = PackedLaw(parameters, n_mat, uniform)
    choices = law_choices(options)
    contacts = _pair_phase(0, chunk, soil, pairs, law, choices, dt)
    if chunk < n:
        contacts += _pair_phase(1, chunk, soil, pairs, law, choices, dt)
    return int(contacts)
