"""Numba kernels for particle–geometry contacts: planes, open cylinders, triangle meshes.

Per particle, contacts with every geometry are found each step and matched by key to the
particle's own history slots (plastic overlap, tangential spring), so one particle writes only
its own row and particles run in parallel. Forces and torques on each geometry are summed per
chunk of particles and reduced afterwards (deterministic).

A sphere touching a mesh across a shared edge or vertex sees nearly the same contact through
every triangle there. Per particle and mesh: face-interior contacts on one plane (normals
within 0.8°) merge into the deepest; edge/vertex contacts count only when the mesh has no
face-interior contact with the particle (face priority), and then only the deepest one (the
closest feature), so a sphere on a plate made of a fan of thin triangles, or at a corner where
many slivers meet, feels one contact, not one per triangle. Concave corners, where a sphere
touches two planes, keep both face contacts.

Mesh faces are one-sided: a face acts along its outward normal n (meshes are closed, wound
outward) with overlap δ = R − s, s = (x − a)·n the signed distance of the centre, for
−R < s < R. A particle pushed past a face's plane (s < 0) is still pushed back out, so soft
contacts cannot snap through a thin share; faces it lies more than R behind are ignored, and
edge/vertex contacts act only on centres in front of the face.
"""

from __future__ import annotations

import math
from typing import NamedTuple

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

KEY_PLANE = 0
KEY_CYLINDER = 1 << 40
KEY_TRIANGLE = 2 << 40
COS_SAME_FACE = 0.9999  # normals within 0.8°: the same plane of a mesh


class GeometryHistory(NamedTuple):
    """The near particles' geometry contacts: row k belongs to particle ``near[k]``."""

    key: np.ndarray  #: (K, S) contact keys (KEY_PLANE/KEY_CYLINDER/KEY_TRIANGLE + index)
    delta0: np.ndarray  #: (K, S) m: plastic overlap
    spring: np.ndarray  #: (K, S, W): tangential spring (m) and type C rolling moment (N·m)
    count: np.ndarray  #: (K,) slots held
    contrib: np.ndarray  #: (K, S, 7) out: each slot's load on its geometry and its index
    overflow: np.ndarray  #: (K,) out: slots a particle needs that did not fit (0: none)


class Shapes(NamedTuple):
    """Where the geometries are this step (m) and which geometry each piece belongs to."""

    plane_point: np.ndarray  #: (P, 3)
    plane_normal: np.ndarray  #: (P, 3) unit, into the soil
    plane_geometry: np.ndarray  #: (P,)
    cylinder_base: np.ndarray  #: (C, 3)
    cylinder_axis: np.ndarray  #: (C, 3) unit
    cylinder_radius: np.ndarray  #: (C,)
    cylinder_length: np.ndarray  #: (C,)
    cylinder_geometry: np.ndarray  #: (C,)
    triangles: np.ndarray  #: (T, 3, 3)
    triangle_normal: np.ndarray  #: (T, 3) unit, outward
    triangle_geometry: np.ndarray  #: (T,)
    candidate_start: np.ndarray  #: (K + 1,) CSR start of each near particle's triangles
    candidate_triangles: np.ndarray  #: the candidate triangles (:func:`near_triangles`)


class GeometryMotion(NamedTuple):
    """Each geometry's material and rigid motion this step."""

    material: np.ndarray  #: (G,) material index
    velocity: np.ndarray  #: (G, 3) m/s of the reference point
    angular_velocity: np.ndarray  #: (G, 3) rad/s
    center: np.ndarray  #: (G, 3) m: the reference point


class PairLaw(NamedTuple):
    """The contact law's parameters by material pair, (M, M) each
    (:meth:`soilbin.materials.MaterialTable.pair_arrays`)."""

    k1_per_radius: np.ndarray  #: Pa: K1 / R*
    inv_e2: np.ndarray  #: 1/e²: K2 / K1
    kt_factor: np.ndarray  #: tangential stiffness over K1
    damping: np.ndarray  #: damping factor
    mu_s: np.ndarray  #: static friction
    mu_r: np.ndarray  #: rolling friction
    cohesion: np.ndarray  #: J/m³: cohesion or adhesion energy density
    g_star: np.ndarray  #: Pa: the Mindlin spring's effective shear modulus


@njit(cache=True, inline="always")
def _edge_projections(tri, k, px, py, pz, abx, aby, abz, acx, acy, acz):
    """(p − v) · ab and (p − v) · ac for vertex *k* (0–2) of triangle *tri* and its edge
    vectors ab = (*abx*, *aby*, *abz*) and ac = (*acx*, *acy*, *acz*) (m²)."""
    qx, qy, qz = px - tri[k, 0], py - tri[k, 1], pz - tri[k, 2]
    return abx * qx + aby * qy + abz * qz, acx * qx + acy * qy + acz * qz


@njit(cache=True)
def closest_point_on_triangle(px, py, pz, tri):
    """Closest point of triangle *tri* (3, 3) to p and its region (0 = face interior).

    Regions: 0 face, 1–3 vertices a, b, c, 4–6 edges ab, ac, bc (Ericson 2005, §5.1.5).

    Examples
    --------
    >>> t = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> [round(v, 12) for v in closest_point_on_triangle(0.2, 0.2, 1.0, t)]
    [0.2, 0.2, 0.0, 0]
    """
    ax, ay, az = tri[0, 0], tri[0, 1], tri[0, 2]
    abx, aby, abz = tri[1, 0] - ax, tri[1, 1] - ay, tri[1, 2] - az
    acx, acy, acz = tri[2, 0] - ax, tri[2, 1] - ay, tri[2, 2] - az
    d1, d2 = _edge_projections(tri, 0, px, py, pz, abx, aby, abz, acx, acy, acz)
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, 1
    d3, d4 = _edge_projections(tri, 1, px, py, pz, abx, aby, abz, acx, acy, acz)
    if d3 >= 0.0 and d4 <= d3:
        return tri[1, 0], tri[1, 1], tri[1, 2], 2
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        s = d1 / (d1 - d3)
        return ax + s * abx, ay + s * aby, az + s * abz, 4
    d5, d6 = _edge_projections(tri, 2, px, py, pz, abx, aby, abz, acx, acy, acz)
    if d6 >= 0.0 and d5 <= d6:
        return tri[2, 0], tri[2, 1], tri[2, 2], 3
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        s = d2 / (d2 - d6)
        return ax + s * acx, ay + s * acy, az + s * acz, 5
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        s = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        bx, by, bz = tri[1, 0], tri[1, 1], tri[1, 2]
        return (
            bx + s * (tri[2, 0] - bx),
            by + s * (tri[2, 1] - by),
            bz + s * (tri[2, 2] - bz),
            6,
        )
    denom = 1.0 / (va + vb + vc)
    v_ = vb * denom
    w_ = vc * denom
    return (
        ax + abx * v_ + acx * w_,
        ay + aby * v_ + acy * w_,
        az + abz * v_ + acz * w_,
        0,
    )


@njit(cache=True)
def triangle_normals(tri):
    """Unit normals (T, 3) of triangles (T, 3, 3) by the right-hand rule (zero for a
    degenerate triangle).

    Examples
    --------
    >>> triangle_normals(np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])).tolist()
    [[0.0, 0.0, 1.0]]
    """
    out = np.zeros((tri.shape[0], 3))
    for t in range(tri.shape[0]):
        ux, uy, uz = (
            tri[t, 1, 0] - tri[t, 0, 0],
            tri[t, 1, 1] - tri[t, 0, 1],
            tri[t, 1, 2] - tri[t, 0, 2],
        )
        vx, vy, vz = (
            tri[t, 2, 0] - tri[t, 0, 0],
            tri[t, 2, 1] - tri[t, 0, 1],
            tri[t, 2, 2] - tri[t, 0, 2],
        )
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        length = np.sqrt(nx * nx + ny * ny + nz * nz)
        if length > 0.0:
            out[t, 0], out[t, 1], out[t, 2] = nx / length, ny / length, nz / length
    return out


@njit(cache=True)
def build_triangle_grid(tri, margin, cell):
    """Bin triangles into a uniform grid: each triangle in every cell its AABB ± margin meets.

    Returns (lo, dims, start, items) with ``items[start[c]:start[c+1]]`` the triangles of cell c.
    """
    t = tri.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = tri[:, :, k].min() - margin
        hi[k] = tri[:, :, k].max() + margin
    dims = np.empty(3, np.int64)
    for k in range(3):
        dims[k] = int((hi[k] - lo[k]) / cell) + 1
    ncell = dims[0] * dims[1] * dims[2]
    start = np.zeros(ncell + 1, np.int64)
    rng = np.empty((t, 6), np.int64)
    for m in range(t):
        for k in range(3):
            a = min(tri[m, 0, k], tri[m, 1, k], tri[m, 2, k]) - margin
            b = max(tri[m, 0, k], tri[m, 1, k], tri[m, 2, k]) + margin
            rng[m, k] = max(int((a - lo[k]) / cell), 0)
            rng[m, 3 + k] = min(int((b - lo[k]) / cell), dims[k] - 1)
        for i in range(rng[m, 0], rng[m, 3] + 1):
            for j in range(rng[m, 1], rng[m, 4] + 1):
                for k in range(rng[m, 2], rng[m, 5] + 1):
                    start[(i * dims[1] + j) * dims[2] + k + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    items = np.empty(start[ncell], np.int64)
    for m in range(t):
        for i in range(rng[m, 0], rng[m, 3] + 1):
            for j in range(rng[m, 1], rng[m, 4] + 1):
                for k in range(rng[m, 2], rng[m, 5] + 1):
                    c = (i * dims[1] + j) * dims[2] + k
                    items[fill[c]] = m
                    fill[c] += 1
    return lo, dims, start, items


@njit(cache=True)
def _add_candidate(
    m, cap, key, g, face, qx, qy, qz, delta, nx, ny, nz, bkey, bg, bface, bq, bn, bd
):
    # one plane seen through several coplanar triangles, or one corner seen through the edges
    # and vertices of many: keep the deepest (faces: per plane; edges/vertices: one per mesh);
    # past the buffer's capacity only the count goes on (the caller widens and comes back)
    for s in range(min(m, cap)):
        if bg[s] == g and bface[s] == face and bkey[s] >= KEY_TRIANGLE and key >= KEY_TRIANGLE:
            if face == 0 or nx * bn[s, 0] + ny * bn[s, 1] + nz * bn[s, 2] > COS_SAME_FACE:
                if delta > bd[s]:  # the same geometry and kind: only the rest changes
                    _put_candidate(s, key, g, face, qx, qy, qz, delta, nx, ny, nz, bkey, bg,
                                   bface, bq, bn, bd)  # fmt: skip
                return m
    if m >= cap:
        return m + 1
    _put_candidate(m, key, g, face, qx, qy, qz, delta, nx, ny, nz, bkey, bg, bface, bq, bn, bd)
    return m + 1


@njit(cache=True, inline="always")
def _put_candidate(s, key, g, face, qx, qy, qz, delta, nx, ny, nz, bkey, bg, bface, bq, bn, bd):
    """Write a contact into slot *s* of the candidate buffers: its key, geometry, kind (1 face,
    0 edge/vertex), contact point (m), overlap (m) and normal."""
    bkey[s] = key
    bg[s] = g
    bface[s] = face
    bq[s, 0] = qx
    bq[s, 1] = qy
    bq[s, 2] = qz
    bn[s, 0] = nx
    bn[s, 1] = ny
    bn[s, 2] = nz
    bd[s] = delta


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _gather_candidates(
    idx, px, py, pz, ri, bcap, plane_pt, plane_n, plane_geom, cyl_base, cyl_axis, cyl_radius,
    cyl_len, cyl_geom, tri, tri_normal, tri_geom, tri_start, tri_items, bkey, bg, bface, bq, bn,
    bd,
):  # fmt: skip
    """The contacts of a particle of radius *ri* (m) centred at (*px*, *py*, *pz*) (m) with the
    planes, the cylinders and its candidate triangles (near particle *idx*), gathered into the
    buffers by :func:`_add_candidate`; returns how many there are (more than *bcap*: some did
    not fit)."""
    m = 0
    for p in range(plane_pt.shape[0]):
        dist = (
            (px - plane_pt[p, 0]) * plane_n[p, 0]
            + (py - plane_pt[p, 1]) * plane_n[p, 1]
            + (pz - plane_pt[p, 2]) * plane_n[p, 2]
        )
        if -ri < dist < ri:
            m = _add_candidate(
                m, bcap, KEY_PLANE + p, plane_geom[p], 1, px - dist * plane_n[p, 0],
                py - dist * plane_n[p, 1], pz - dist * plane_n[p, 2], ri - dist,
                -plane_n[p, 0], -plane_n[p, 1], -plane_n[p, 2], bkey, bg, bface, bq, bn, bd,
            )  # fmt: skip
    for q in range(cyl_base.shape[0]):
        rx = px - cyl_base[q, 0]
        ry = py - cyl_base[q, 1]
        rz = pz - cyl_base[q, 2]
        along = rx * cyl_axis[q, 0] + ry * cyl_axis[q, 1] + rz * cyl_axis[q, 2]
        if along < 0.0 or along > cyl_len[q]:
            continue
        ux = rx - along * cyl_axis[q, 0]
        uy = ry - along * cyl_axis[q, 1]
        uz = rz - along * cyl_axis[q, 2]
        rr = math.sqrt(ux * ux + uy * uy + uz * uz)
        gap = cyl_radius[q] - rr
        if rr == 0.0 or abs(gap) >= ri:
            continue
        sgn = 1.0 if gap >= 0.0 else -1.0  # normal from the particle towards the wall
        m = _add_candidate(
            m, bcap, KEY_CYLINDER + q, cyl_geom[q], 1, px + gap * ux / rr,
            py + gap * uy / rr, pz + gap * uz / rr, ri - abs(gap), sgn * ux / rr,
            sgn * uy / rr, sgn * uz / rr, bkey, bg, bface, bq, bn, bd,
        )  # fmt: skip
    for s in range(tri_start[idx], tri_start[idx + 1]):
        t = tri_items[s]
        fnx, fny, fnz = tri_normal[t, 0], tri_normal[t, 1], tri_normal[t, 2]
        sd = ((px - tri[t, 0, 0]) * fnx + (py - tri[t, 0, 1]) * fny
              + (pz - tri[t, 0, 2]) * fnz)  # fmt: skip
        if sd >= ri or sd <= -ri:
            continue
        qx, qy, qz, region = closest_point_on_triangle(px, py, pz, tri[t])
        if region == 0:
            m = _add_candidate(
                m, bcap, KEY_TRIANGLE + t, tri_geom[t], 1, qx, qy, qz, ri - sd,
                -fnx, -fny, -fnz, bkey, bg, bface, bq, bn, bd,
            )  # fmt: skip
            continue
        if sd <= 0.0:
            continue
        ex, ey, ez = qx - px, qy - py, qz - pz
        d2 = ex * ex + ey * ey + ez * ez
        if d2 >= ri * ri or d2 == 0.0:
            continue
        dist = math.sqrt(d2)
        m = _add_candidate(
            m, bcap, KEY_TRIANGLE + t, tri_geom[t], 0, qx, qy, qz, ri - dist,
            ex / dist, ey / dist, ez / dist, bkey, bg, bface, bq, bn, bd,
        )  # fmt: skip
    return m


@njit(cache=True, inline="always")
def _apply_face_priority(m, bcap, bkey, bg, bface, bd):
    """Drop (overlap −1) the edge/vertex contacts of a mesh that has a face contact here, when
    all *m* contacts fit the buffers; returns how many contacts are kept (0 when they do not
    fit)."""
    keep = 0
    if m <= bcap:
        for s in range(m):
            if not _has_priority(s, m, bface, bg, bkey):
                bd[s] = -1.0  # dropped (overlaps are positive)
            keep += bd[s] > 0.0
    return keep


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _geometry_contact(
    s, kept, i, ri, g, bkey, bq, bn, bd, nkey, nd0, nxi, wkey, wd0, wxi, row, count, v, w, mass,
    force, torque, mroll, geom_vel, geom_omega, geom_center, pair, dt, model,
):  # fmt: skip
    """Contact *s* of the buffers between particle *i* (radius *ri*, m) and geometry *g*: its
    history from history row *row* (*count* slots held), its force and torque added to the
    particle, its new history into slot *kept* of ``nkey``, ``nd0``, ``nxi``. *pair*: the
    material pair's ``(k1r, inv_e2, ktf, damp, mu_s, mu_r, coh, g_star)``; *model*: a
    :class:`~soilbin.engine.records.LawChoices`. Returns the
    force on the particle (N) and the torque on the geometry about its reference point (N·m).
    """
    k1r, inv_e2, ktf, damp, mu_s, mu_r, coh, g_star = pair
    coh_version, dashpot, use_net, mindlin, rolling_spring, rolling_damping = model
    d0 = 0.0
    sx = 0.0
    sy = 0.0
    sz = 0.0
    rmx = 0.0
    rmy = 0.0
    rmz = 0.0
    for u in range(count):
        if wkey[row, u] == bkey[s]:
            d0 = wd0[row, u]
            sx = wxi[row, u, 0]
            sy = wxi[row, u, 1]
            sz = wxi[row, u, 2]
            if rolling_spring:
                rmx = wxi[row, u, 3]
                rmy = wxi[row, u, 4]
                rmz = wxi[row, u, 5]
            break
    nx, ny, nz = bn[s, 0], bn[s, 1], bn[s, 2]
    delta = bd[s]
    arm = torque_arm(ri, delta)
    ox = bq[s, 0] - geom_center[g, 0]
    oy = bq[s, 1] - geom_center[g, 1]
    oz = bq[s, 2] - geom_center[g, 2]
    gvx = geom_vel[g, 0] + geom_omega[g, 1] * oz - geom_omega[g, 2] * oy
    gvy = geom_vel[g, 1] + geom_omega[g, 2] * ox - geom_omega[g, 0] * oz
    gvz = geom_vel[g, 2] + geom_omega[g, 0] * oy - geom_omega[g, 1] * ox
    vcx, vcy, vcz = contact_velocity(v[i, 0] - gvx, v[i, 1] - gvy, v[i, 2] - gvz, arm * w[i, 0],
                                     arm * w[i, 1], arm * w[i, 2], nx, ny, nz)  # fmt: skip
    fnet, ftx, fty, ftz, d0, sx, sy, sz, flim = soil_contact(
        delta, nx, ny, nz, vcx, vcy, vcz, d0, sx, sy, sz, ri, mass[i], ri, k1r, inv_e2, ktf,
        damp, mu_s, coh, g_star, dt, coh_version, dashpot, use_net, mindlin,
    )  # fmt: skip
    nkey[kept] = bkey[s]
    nd0[kept] = d0
    nxi[kept, 0] = sx
    nxi[kept, 1] = sy
    nxi[kept, 2] = sz
    fx = -fnet * nx + ftx
    fy = -fnet * ny + fty
    fz = -fnet * nz + ftz
    force[i, 0] += fx
    force[i, 1] += fy
    force[i, 2] += fz
    torque[i, 0] += arm * (ny * ftz - nz * fty)
    torque[i, 1] += arm * (nz * ftx - nx * ftz)
    torque[i, 2] += arm * (nx * fty - ny * ftx)
    tgx = -(oy * fz - oz * fy)
    tgy = -(oz * fx - ox * fz)
    tgz = -(ox * fy - oy * fx)
    if rolling_spring:  # type C: R_r = R_i against geometry
        kr = rolling_stiffness(k1r, ri, mu_r)
        limit = mu_r * ri * flim
        wrx = w[i, 0] - geom_omega[g, 0]
        wry = w[i, 1] - geom_omega[g, 1]
        wrz = w[i, 2] - geom_omega[g, 2]
        rmx, rmy, rmz = rolling_spring_torque(rmx, rmy, rmz, nx, ny, nz, wrx, wry, wrz, dt, kr,
                                              limit)  # fmt: skip
        nxi[kept, 3] = rmx
        nxi[kept, 4] = rmy
        nxi[kept, 5] = rmz
        dmx, dmy, dmz = rolling_damping_torque(
            rmx, rmy, rmz, nx, ny, nz, wrx, wry, wrz, kr, rolling_inertia(mass[i], ri),
            rolling_damping, limit,
        )  # fmt: skip
        torque[i, 0] += rmx + dmx
        torque[i, 1] += rmy + dmy
        torque[i, 2] += rmz + dmz
        tgx -= rmx + dmx
        tgy -= rmy + dmy
        tgz -= rmz + dmz
    else:
        mroll[i] += mu_r * flim * arm
    return fx, fy, fz, tgx, tgy, tgz


@njit(parallel=True, cache=True, fastmath=FASTMATH)
def geometry_forces(todo, near, soil, history, shapes, motion, law, choices, dt):
    """Add particle–geometry forces of the near particles at positions *todo* in ``near``.

    Only particles listed in ``near`` (those that may touch some geometry, see
    :func:`near_geometry`) are visited; row k of the history arrays (``wkey``, ``wd0``,
    ``wxi``, ``wcount``) holds the contacts of particle ``near[k]``, and its candidate
    triangles are ``tri_items[tri_start[k]:tri_start[k + 1]]`` (see :func:`near_triangles`).
    Each contact slot's force on its geometry (N) and torque about the geometry's reference
    point (N·m) go to ``contrib[k, slot, :6]`` and the geometry's index to
    ``contrib[k, slot, 6]``; :func:`sum_geometry_loads` adds them up in particle order.

    A particle whose contacts do not fit the slot capacity (``wkey.shape[1]``) is left
    untouched — no force, no history — and ``overflow[k]`` is set to the slots it needs, so the
    caller can widen the slots and process it again. Returns the number of such particles.
    A frozen particle (``active`` 0) is skipped, its history kept.

    *soil*, *history*, *shapes*, *motion*, *law* and *choices* are a
    :class:`~soilbin.engine.records.SoilArrays`, :class:`GeometryHistory`, :class:`Shapes`,
    :class:`GeometryMotion`, :class:`PairLaw` and :class:`~soilbin.engine.records.LawChoices`;
    *dt* is the time step, s.
    """
    active, x, radius = soil.active, soil.position, soil.radius
    wkey, wd0, wxi, wcount, contrib, overflow = history
    (plane_pt, plane_n, plane_geom, cyl_base, cyl_axis, cyl_radius, cyl_len, cyl_geom,
     tri, tri_normal, tri_geom, tri_start, tri_items) = shapes  # fmt: skip
    n = todo.shape[0]
    cap = wkey.shape[1]
    bcap = 2 * cap
    nchunks = max(1, min(64, n // 64))
    size = (n + nchunks - 1) // nchunks
    skipped = np.zeros(nchunks, np.int64)
    for c in prange(nchunks):
        bkey = np.empty(bcap, np.int64)
        bg = np.empty(bcap, np.int64)
        bface = np.empty(bcap, np.int64)
        bq = np.empty((bcap, 3))
        bn = np.empty((bcap, 3))
        bd = np.empty(bcap)
        nkey = np.empty(cap, np.int64)
        nd0 = np.empty(cap)
        nxi = np.zeros((cap, wxi.shape[2]))
        for t_ in range(c * size, min(n, (c + 1) * size)):
            idx = todo[t_]
            i = near[idx]
            overflow[idx] = 0
            if not active[i]:
                continue
            ri = radius[i]
            px, py, pz = x[i, 0], x[i, 1], x[i, 2]
            m = _gather_candidates(
                idx, px, py, pz, ri, bcap, plane_pt, plane_n, plane_geom, cyl_base, cyl_axis,
                cyl_radius, cyl_len, cyl_geom, tri, tri_normal, tri_geom, tri_start, tri_items,
                bkey, bg, bface, bq, bn, bd,
            )  # fmt: skip
            keep = _apply_face_priority(m, bcap, bkey, bg, bface, bd)
            if m > bcap or keep > cap:  # the slots are too few: leave it for a wider pass
                overflow[idx] = max(m, keep)
                skipped[c] += 1
                continue
            _particle_contacts(i, m, (bkey, bg, bq, bn, bd), (nkey, nd0, nxi),
                               (wkey, wd0, wxi, wcount), idx, contrib, idx, soil, motion, law,
                               dt, choices)  # fmt: skip
    return skipped.sum()


# Not inlined on the CPU: Numba's IR inlining of it into the prange loop of geometry_forces
# changed the results (positions centimetres off after 300 steps of a tool scene), while the
# same inlining into a plain loop gave them bit for bit; the device kernel has no prange and
# inlines it (soilbin.engine.cuda.laws.device).
@njit(cache=True, inline="never", fastmath=FASTMATH)
def _particle_contacts(i, m, candidates, fresh, history, row, loads, load_row, soil, motion, law,
                       dt, model):  # fmt: skip
    """The contacts of particle *i* among its *m* gathered candidates (those
    :func:`_apply_face_priority` kept, ``bd`` ≥ 0): forces and torques added to the particle,
    each contact's load on its geometry to ``loads[load_row, slot]``, the new history to history
    row *row*. Returns the contacts kept. Shared by the CPU kernel and the device one.

    *candidates* are the buffers ``(bkey, bg, bq, bn, bd)`` of
    :func:`_gather_candidates`; *fresh* the new history's buffers ``(nkey, nd0, nxi)``;
    *history* ``(wkey, wd0, wxi, wcount)``; *soil* a
    :class:`~soilbin.engine.records.SoilArrays`; *motion* a :class:`GeometryMotion`; *law* the
    pair tables ``(k1r, inv_e2, ktf, damp, mu_s, mu_r, coh, g_star)``, each indexed
    [material, material]; *model* a :class:`~soilbin.engine.records.LawChoices`; *dt* the time
    step, s.
    """
    bkey, bg, bq, bn, bd = candidates
    nkey, nd0, nxi = fresh
    wkey, wd0, wxi, wcount = history
    _, _, v, w, radius, mass, material, force, torque, mroll = soil
    geom_mat, geom_vel, geom_omega, geom_center = motion
    ri = radius[i]
    a_ = material[i]
    kept = 0
    for s in range(m):
        if bd[s] < 0.0:
            continue
        g = bg[s]
        b_ = geom_mat[g]
        pair = (law[0][a_, b_], law[1][a_, b_], law[2][a_, b_], law[3][a_, b_], law[4][a_, b_],
                law[5][a_, b_], law[6][a_, b_], law[7][a_, b_])  # fmt: skip
        fx, fy, fz, tgx, tgy, tgz = _geometry_contact(
            s, kept, i, ri, g, bkey, bq, bn, bd, nkey, nd0, nxi, wkey, wd0, wxi, row,
            wcount[row], v, w, mass, force, torque, mroll, geom_vel, geom_omega, geom_center,
            pair, dt, model,
        )  # fmt: skip
        _record_load(loads, load_row, kept, g, fx, fy, fz, tgx, tgy, tgz)
        kept += 1
    _store_history(wkey, wd0, wxi, wcount, row, nkey, nd0, nxi, kept)
    return kept


@njit(cache=True, inline="always")
def _record_load(out, k, slot, g, fx, fy, fz, tgx, tgy, tgz):
    """Record in ``out[k, slot]`` a contact's load on geometry *g*: the reaction of the force
    (*fx*, *fy*, *fz*) on the particle (N), the torque about the geometry's reference point
    (N·m), and *g*."""
    out[k, slot, 0] = -fx
    out[k, slot, 1] = -fy
    out[k, slot, 2] = -fz
    out[k, slot, 3] = tgx
    out[k, slot, 4] = tgy
    out[k, slot, 5] = tgz
    out[k, slot, 6] = g


@njit(cache=True, inline="always")
def _store_history(wkey, wd0, wxi, wcount, row, nkey, nd0, nxi, kept):
    """Make the *kept* new contacts (``nkey``, ``nd0``, ``nxi``) history row *row*."""
    for u in range(kept):
        wkey[row, u] = nkey[u]
        wd0[row, u] = nd0[u]
        for q in range(wxi.shape[2]):
            wxi[row, u, q] = nxi[u, q]
    wcount[row] = kept


@njit(cache=True, inline="always")
def _has_priority(s, m, bface, bg, bkey):
    # a face contact always counts; an edge/vertex contact only when its mesh has no face
    # contact with this particle
    if bface[s] != 0:
        return True
    for u in range(m):
        if bface[u] == 1 and bg[u] == bg[s] and bkey[u] >= KEY_TRIANGLE:
            return False
    return True


@njit(cache=True)
def sum_geometry_loads(contrib, count, near, active, n_geometries):
    """Force (N), torque about the reference point (N·m) and contact count of each geometry:
    the slot contributions of :func:`geometry_forces` added in particle order, so the sums do
    not depend on the thread count or on which non-touching particles were visited. Frozen
    particles are not computed, so they add nothing.

    Examples
    --------
    >>> c = np.zeros((2, 1, 7)); c[0, 0, :3] = (1.0, 0.0, 2.0); c[1, 0, :3] = (3.0, 0.0, 0.0)
    >>> sum_geometry_loads(c, np.array([1, 1]), np.arange(2), np.ones(2, np.bool_), 1).tolist()
    [[4.0, 0.0, 2.0, 0.0, 0.0, 0.0, 2.0]]
    """
    out = np.zeros((n_geometries, 7))
    for k in range(count.shape[0]):
        if not active[near[k]]:
            continue
        for u in range(count[k]):
            g = int(contrib[k, u, 6])
            for q in range(6):
                out[g, q] += contrib[k, u, q]
            out[g, 6] += 1.0
    return out


@njit(parallel=True, cache=True)
def near_geometry(
    x, radius, plane_margin, plane_pt, plane_n, cyl_margin, cyl_base, cyl_axis, cyl_radius,
    cyl_len, grid_lo, grid_cell, grid_dims, grid_start,
):  # fmt: skip
    """Which particles may touch some geometry while particle and geometry close in by at
    most that geometry's margin (m).

    A particle is near a plane within R + margin on either side, an open cylinder within
    R + margin of its wall (and within margin of its length), a mesh when its cell of the
    triangle grid (binned with a margin of at least R_max + the meshes' margin) holds a
    triangle.

    Examples
    --------
    >>> e3 = np.zeros((0, 3))
    >>> floor = (np.zeros((1, 3)), np.array([[0.0, 0, 1]]))
    >>> grid = (np.zeros(3), 1.0, np.ones(3, np.int64), np.zeros(2, np.int64))
    >>> x = np.array([[0.0, 0, 0.005], [0.0, 0, 0.05]])
    >>> near_geometry(x, np.full(2, 0.004), np.array([0.002]), *floor, np.zeros(0), e3, e3,
    ...               np.zeros(0), np.zeros(0), *grid).tolist()
    [True, False]
    """
    n = x.shape[0]
    out = np.zeros(n, np.bool_)
    for i in prange(n):
        px, py, pz = x[i, 0], x[i, 1], x[i, 2]
        hit = _near_walls(px, py, pz, radius[i], plane_margin, plane_pt, plane_n, cyl_margin,
                          cyl_base, cyl_axis, cyl_radius, cyl_len)  # fmt: skip
        cell = _grid_cell(px, py, pz, grid_lo[0], grid_lo[1], grid_lo[2], grid_cell,
                          grid_dims[0], grid_dims[1], grid_dims[2])  # fmt: skip
        if cell >= 0 and grid_start[cell + 1] > grid_start[cell]:
            hit = True
        out[i] = hit
    return out


@njit(cache=True, inline="always")
def _near_walls(px, py, pz, r, plane_margin, plane_pt, plane_n, cyl_margin, cyl_base, cyl_axis,
                cyl_radius, cyl_len):  # fmt: skip
    """Is a particle of radius *r* (m) centred at (*px*, *py*, *pz*) (m) within its radius and
    the margin of some plane or cylinder wall (see :func:`near_geometry`)?"""
    hit = False
    for p in range(plane_pt.shape[0]):
        reach = r + plane_margin[p]
        dist = ((px - plane_pt[p, 0]) * plane_n[p, 0] + (py - plane_pt[p, 1]) * plane_n[p, 1]
                + (pz - plane_pt[p, 2]) * plane_n[p, 2])  # fmt: skip
        if -reach < dist < reach:
            hit = True
    for q in range(cyl_base.shape[0]):
        rx = px - cyl_base[q, 0]
        ry = py - cyl_base[q, 1]
        rz = pz - cyl_base[q, 2]
        along = rx * cyl_axis[q, 0] + ry * cyl_axis[q, 1] + rz * cyl_axis[q, 2]
        if along < -cyl_margin[q] or along > cyl_len[q] + cyl_margin[q]:
            continue
        ux = rx - along * cyl_axis[q, 0]
        uy = ry - along * cyl_axis[q, 1]
        uz = rz - along * cyl_axis[q, 2]
        gap = abs(cyl_radius[q] - math.sqrt(ux * ux + uy * uy + uz * uz))
        if gap < r + cyl_margin[q]:
            hit = True
    return hit


@njit(cache=True, inline="always")
def _grid_cell(px, py, pz, lo0, lo1, lo2, grid_cell, dim0, dim1, dim2):
    """Index of the triangle grid's cell (lowest corner *lo0*, *lo1*, *lo2*, cells *grid_cell*
    m wide, *dim0* × *dim1* × *dim2* of them) holding the point (*px*, *py*, *pz*) (m); −1
    outside the grid."""
    ci = int((px - lo0) / grid_cell)
    cj = int((py - lo1) / grid_cell)
    ck = int((pz - lo2) / grid_cell)
    if px >= lo0 and py >= lo1 and pz >= lo2 and ci < dim0 and cj < dim1 and ck < dim2:
        return (ci * dim1 + cj) * dim2 + ck
    return -1


@njit(cache=True, inline="always")
def _triangle_within(px, py, pz, reach, tri, tri_normal, t):
    """Is triangle *t* within *reach* (m) of the point (*px*, *py*, *pz*) (m)?"""
    sd = ((px - tri[t, 0, 0]) * tri_normal[t, 0]
          + (py - tri[t, 0, 1]) * tri_normal[t, 1]
          + (pz - tri[t, 0, 2]) * tri_normal[t, 2])  # fmt: skip
    if sd >= reach or sd <= -reach:  # the triangle's plane is already too far
        return False
    qx, qy, qz, _ = closest_point_on_triangle(px, py, pz, tri[t])
    return (qx - px) ** 2 + (qy - py) ** 2 + (qz - pz) ** 2 < reach * reach


@njit(parallel=True, cache=True)
def near_triangles(x, radius, margin, near, tri, tri_normal, grid_lo, grid_cell, grid_dims,
                   grid_start, grid_items):  # fmt: skip
    """Candidate triangles of each particle in *near*: those within R + *margin* (m) of its
    centre, from its cell of the triangle grid. Returns CSR ``(start, items)`` by position
    in *near*.

    Examples
    --------
    >>> tri = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    >>> lo, dims, gs, gi = build_triangle_grid(tri, 0.01, 0.5)
    >>> x = np.array([[0.2, 0.2, 0.005], [0.2, 0.2, 0.5]])
    >>> start, items = near_triangles(x, np.full(2, 0.004), 0.002, np.arange(2), tri,
    ...                               triangle_normals(tri), lo, 0.5, dims, gs, gi)
    >>> start.tolist(), items.tolist()
    ([0, 1, 1], [0])
    """
    m = near.shape[0]
    count = np.zeros(m + 1, np.int64)
    for two_pass in range(2):
        if two_pass == 1:
            for k in range(m):
                count[k + 1] += count[k]
            items = np.empty(count[m], np.int64)
        for k in prange(m):
            i = near[k]
            px, py, pz = x[i, 0], x[i, 1], x[i, 2]
            reach = radius[i] + margin
            cell = _grid_cell(px, py, pz, grid_lo[0], grid_lo[1], grid_lo[2], grid_cell,
                              grid_dims[0], grid_dims[1], grid_dims[2])  # fmt: skip
            if cell < 0:
                continue
            found = 0
            for s in range(grid_start[cell], grid_start[cell + 1]):
                t = grid_items[s]
                if _triangle_within(px, py, pz, reach, tri, tri_normal, t):
                    if two_pass == 1:
                        items[count[k] + found] = t
                    found += 1
            if two_pass == 0:
                count[k + 1] = found
    return count, items
