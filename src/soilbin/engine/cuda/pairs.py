"""Particle–particle contact forces on the device: each particle gathers its own.

One thread per particle p (grid-stride) walks p's lower list (pairs (q, p), q < p, in
ascending q) and then p's half row (pairs (p, j), j > p, ascending) — for a small system this
is the order in which the CPU's serial pass adds the contributions to p, so the sums round
alike. Every pair is evaluated from its lower index, exactly as the CPU evaluates it once: the
same staging arithmetic (:func:`soilbin.engine.contacts._law_block` and ``_rolling_block``)
and the same device-compiled law (:func:`soilbin.engine.laws.contact.soil_contact`). The
lower-index particle adds F, a_i (n × F_t) (+ M) and writes the pair's new history; the
higher-index one subtracts F and adds a_j (n × F_t) (− M) — the CPU's scatter, split between
the pair's two threads. No atomics: the forces are deterministic for a given launch and bitwise
opposite within each pair.

Far-field freezing (:mod:`soilbin.engine.freezing`): a pair of two frozen particles is not
computed nor counted; in contact, it keeps its history (copied into the buffer this pass
writes), out of contact its history is zeroed, as on the CPU.
"""

from __future__ import annotations

import math

import numpy as np
from numba import cuda, float64

from soilbin.engine.contacts import PAIR_PARAMETERS
from soilbin.engine.cuda.laws import (
    d_contact_velocity,
    d_rolling_damping_torque,
    d_rolling_inertia,
    d_rolling_spring_torque,
    d_rolling_stiffness,
    d_soil_contact,
    d_torque_arm,
)
from soilbin.engine.cuda.runtime import THREADS, launch


@cuda.jit
def _pair_forces(x, v, w, radius, mass, material, start, nbr, low_start, low_nbr, low_link,
                 d0_in, xi_in, d0_out, xi_out, force, torque, mroll, parameters, n_mat, dt,
                 coh_version, dashpot, use_net, rolling_spring, mindlin, active, rolling_damping,
                 part):  # fmt: skip
    sh = cuda.shared.array(THREADS, float64)
    contacts = 0
    for p in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        first_low = low_start[p]
        nlow = low_start[p + 1] - first_low
        total = nlow + start[p + 1] - start[p]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        mr = 0.0
        for s in range(total):
            if s < nlow:
                i = low_nbr[first_low + s]
                j = p
                e = low_link[first_low + s]
            else:
                i = p
                e = start[p] + s - nlow
                j = nbr[e]
            mine = i == p
            dx = x[j, 0] - x[i, 0]
            dy = x[j, 1] - x[i, 1]
            dz = x[j, 2] - x[i, 2]
            ri = radius[i]
            rj = radius[j]
            rsum = ri + rj
            if not dx * dx + dy * dy + dz * dz < rsum * rsum:
                if mine:  # the CPU zeroes the history of every entry not in contact
                    d0_out[e] = 0.0
                    for c in range(xi_out.shape[1]):
                        xi_out[e, c] = 0.0
                continue
            if not (active[i] or active[j]):  # two frozen particles: history kept as it is
                if mine:
                    d0_out[e] = d0_in[e]
                    for c in range(xi_out.shape[1]):
                        xi_out[e, c] = xi_in[e, c]
                continue
            d = math.sqrt(dx * dx + dy * dy + dz * dz)
            nx = dx / d
            ny = dy / d
            nz = dz / d
            delta = rsum - d
            r_star = ri * rj / rsum
            mi = mass[i]
            mj = mass[j]
            m_star = mi * mj / (mi + mj)
            ai = d_torque_arm(ri, 0.5 * delta)
            aj = d_torque_arm(rj, 0.5 * delta)
            vcx, vcy, vcz = d_contact_velocity(
                v[i, 0] - v[j, 0], v[i, 1] - v[j, 1], v[i, 2] - v[j, 2],
                ai * w[i, 0] + aj * w[j, 0], ai * w[i, 1] + aj * w[j, 1],
                ai * w[i, 2] + aj * w[j, 2], nx, ny, nz,
            )  # fmt: skip
            pt = material[i] * n_mat + material[j]
            fnet, ftx, fty, ftz, d0n, xx, xy, xz, flim = d_soil_contact(
                delta, nx, ny, nz, vcx, vcy, vcz, d0_in[e], xi_in[e, 0], xi_in[e, 1],
                xi_in[e, 2], r_star, m_star, 2.0 * r_star, parameters[0, pt], parameters[1, pt],
                parameters[2, pt], parameters[3, pt], parameters[4, pt], parameters[6, pt],
                parameters[7, pt], dt, coh_version, dashpot, use_net, mindlin,
            )  # fmt: skip
            gx = -fnet * nx + ftx
            gy = -fnet * ny + fty
            gz = -fnet * nz + ftz
            cx = ny * ftz - nz * fty
            cy = nz * ftx - nx * ftz
            cz = nx * fty - ny * ftx
            mu_r = parameters[5, pt]
            roll = mu_r * flim
            mx = 0.0
            my = 0.0
            mz = 0.0
            dmx = 0.0
            dmy = 0.0
            dmz = 0.0
            if rolling_spring:
                kr = d_rolling_stiffness(parameters[0, pt], r_star, mu_r)
                limit = roll * r_star
                wrx = w[i, 0] - w[j, 0]
                wry = w[i, 1] - w[j, 1]
                wrz = w[i, 2] - w[j, 2]
                mx, my, mz = d_rolling_spring_torque(
                    xi_in[e, 3], xi_in[e, 4], xi_in[e, 5], nx, ny, nz, wrx, wry, wrz, dt, kr, limit
                )
                ii = d_rolling_inertia(mi, ri)
                ij = d_rolling_inertia(mj, rj)
                dmx, dmy, dmz = d_rolling_damping_torque(mx, my, mz, nx, ny, nz, wrx, wry, wrz,
                                                         kr, ii * ij / (ii + ij), rolling_damping,
                                                         limit)  # fmt: skip
                roll = 0.0
            if mine:
                contacts += 1
                d0_out[e] = d0n
                xi_out[e, 0] = xx
                xi_out[e, 1] = xy
                xi_out[e, 2] = xz
                fx += gx
                fy += gy
                fz += gz
                tx += ai * cx
                ty += ai * cy
                tz += ai * cz
                mr += roll * ai
                if rolling_spring:  # M + M_d on i; M is history
                    xi_out[e, 3] = mx
                    xi_out[e, 4] = my
                    xi_out[e, 5] = mz
                    tx += mx + dmx
                    ty += my + dmy
                    tz += mz + dmz
            else:
                fx -= gx
                fy -= gy
                fz -= gz
                tx += aj * cx
                ty += aj * cy
                tz += aj * cz
                mr += roll * aj
                if rolling_spring:
                    tx -= mx + dmx
                    ty -= my + dmy
                    tz -= mz + dmz
        force[p, 0] = fx
        force[p, 1] = fy
        force[p, 2] = fz
        torque[p, 0] = tx
        torque[p, 1] = ty
        torque[p, 2] = tz
        mroll[p] = mr
    sh[cuda.threadIdx.x] = contacts
    cuda.syncthreads()
    if cuda.threadIdx.x == 0:
        total_contacts = 0.0
        for t in range(cuda.blockDim.x):
            total_contacts += sh[t]
        part[cuda.blockIdx.x] = total_contacts


def pair_parameters(tables) -> np.ndarray:
    """The pair table rows the kernel reads, (8, M²), in the CPU kernel's order
    (:data:`soilbin.engine.contacts.PAIR_PARAMETERS`)."""
    return np.ascontiguousarray([tables[k].ravel() for k in PAIR_PARAMETERS])


def pair_forces(p, nl, parameters, n_mat, dt, options, part) -> int:
    """Set the force, torque and rolling accumulators of the device particle arrays *p* to the
    particle–particle contributions, advance the pair history; return the number of blocks
    whose contact counts ``part`` holds."""
    n = p["radius"].shape[0]
    blocks = launch(
        _pair_forces, n, p["position"], p["velocity"], p["angular_velocity"], p["radius"],
        p["mass"], p["material"], nl.start, nl.nbr, nl.low_start, nl.low_nbr, nl.low_link,
        nl.delta0, nl.spring, nl.delta0_next, nl.spring_next, p["force"], p["torque"],
        p["rolling"], parameters, n_mat, dt, options.cohesion_code, options.normal_dashpot,
        options.limits_use_net_force, options.rolling_spring, options.tangential_mindlin,
        p["active"], options.rolling_damping, part,
    )  # fmt: skip
    nl.swap_history()
    return blocks
