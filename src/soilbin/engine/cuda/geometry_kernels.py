"""Device kernels for particle–geometry contacts: planes, open cylinders, triangle meshes.

They port the loops of :mod:`soilbin.engine.geometry_kernels` (near particles, candidate
triangles, contact forces with face priority and same-plane merging, history matched by
feature key) one particle per thread, with the CPU's own per-particle and per-contact
arithmetic compiled for the device (``_near_walls``, ``_grid_cell``, ``_triangle_within``,
``_gather_candidates``, ``_apply_face_priority``, ``_particle_contacts``) and so its laws.
Differences, all bookkeeping:

- the history slots live per particle (N, capacity) rather than per near particle, so a
  rebuild reorders them with the particles and nothing moves when the near set changes (a
  particle that leaves the near set has its slots emptied, as the CPU drops its row);
- per-contact loads are written to per-slot records (the CPU's ``contrib``), summed per
  geometry by :func:`geometry_partials` in particle order over fixed groups of near particles
  and then by :func:`reduce_groups` over groups of groups, in a fixed order (deterministic, no
  atomics; equal to the CPU's sum while the near particles fit one group);
- a thread keeps its candidates in local arrays of ``MAX_SLOTS`` × 2 entries, so the slots
  grow (as on the CPU: a particle that does not fit is skipped, the slots widen and it is
  computed again in the same step) up to ``MAX_SLOTS`` per particle on this backend.

Frozen particles are skipped, their history kept and nothing recorded, as on the CPU.
"""

from __future__ import annotations

import math

from numba import cuda, float64, int64

from soilbin.engine.cuda.laws import (
    d_apply_face_priority,
    d_gather_candidates,
    d_grid_cell,
    d_near_walls,
    d_particle_contacts,
    d_triangle_within,
)
from soilbin.engine.cuda.runtime import THREADS
from soilbin.engine.cuda.scan import block_max

MAX_SLOTS = 16  # geometry contacts one particle may hold on the device
_BCAP = 2 * MAX_SLOTS

GROUP = 32  # near particles (then groups) summed per thread in the geometry force reduction
N_RECORD = 7  # per contact slot: force on the geometry (3), its torque (3), geometry index


@cuda.jit
def place_triangles(rest, tri_mesh, shift, tri):
    """Triangles of translating meshes: ((v − c0) + c0) + d, the arithmetic of
    :meth:`soilbin.engine.walls.Geometry.transform` without rotation. ``shift[m]`` holds
    (c0, d, flag); meshes whose flag is 0 are left as the host placed them."""
    for t in range(cuda.grid(1), rest.shape[0], cuda.gridsize(1)):
        m = tri_mesh[t]
        if shift[m, 6] == 0.0:
            continue
        for a in range(3):
            for k in range(3):
                tri[t, a, k] = ((rest[t, a, k] - shift[m, k]) + shift[m, k]) + shift[m, 3 + k]


@cuda.jit
def triangle_normals(tri, out):
    """:func:`soilbin.engine.geometry_kernels.triangle_normals`, one triangle per thread."""
    for t in range(cuda.grid(1), tri.shape[0], cuda.gridsize(1)):
        ux = tri[t, 1, 0] - tri[t, 0, 0]
        uy = tri[t, 1, 1] - tri[t, 0, 1]
        uz = tri[t, 1, 2] - tri[t, 0, 2]
        vx = tri[t, 2, 0] - tri[t, 0, 0]
        vy = tri[t, 2, 1] - tri[t, 0, 1]
        vz = tri[t, 2, 2] - tri[t, 0, 2]
        nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
        length = math.sqrt(nx * nx + ny * ny + nz * nz)
        out[t, 0] = 0.0
        out[t, 1] = 0.0
        out[t, 2] = 0.0
        if length > 0.0:
            out[t, 0], out[t, 1], out[t, 2] = nx / length, ny / length, nz / length


@cuda.jit
def near_geometry(x, radius, plane_margin, plane_pt, plane_n, cyl_margin, cyl_base, cyl_axis,
                  cyl_radius, cyl_len, lo0, lo1, lo2, grid_cell, gd0, gd1, gd2, grid_start,
                  mask):  # fmt: skip
    """:func:`soilbin.engine.geometry_kernels.near_geometry` into ``mask`` (1 = near)."""
    for i in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        px, py, pz = x[i, 0], x[i, 1], x[i, 2]
        hit = d_near_walls(px, py, pz, radius[i], plane_margin, plane_pt, plane_n, cyl_margin,
                           cyl_base, cyl_axis, cyl_radius, cyl_len)  # fmt: skip
        cell = d_grid_cell(px, py, pz, lo0, lo1, lo2, grid_cell, gd0, gd1, gd2)
        if cell >= 0 and grid_start[cell + 1] > grid_start[cell]:
            hit = True
        mask[i] = 1 if hit else 0


@cuda.jit
def compact(mask, at, out, count):
    """out[at[i]] = i where mask[i] (``at`` is mask's exclusive prefix sum); particles left
    out have their geometry history emptied (``count[i] = 0``)."""
    for i in range(cuda.grid(1), mask.shape[0], cuda.gridsize(1)):
        if mask[i]:
            out[at[i]] = i
        else:
            count[i] = 0


@cuda.jit
def near_triangles(x, radius, margin, near, tri, tri_normal, lo0, lo1, lo2, grid_cell, gd0, gd1,
                   gd2, grid_start, grid_items, count, start, items):  # fmt: skip
    """:func:`soilbin.engine.geometry_kernels.near_triangles`: counts into ``count`` (when
    ``start`` is empty), else the candidates into ``items[start[k]:]``."""
    filling = start.shape[0] > 0
    for k in range(cuda.grid(1), near.shape[0], cuda.gridsize(1)):
        i = near[k]
        px, py, pz = x[i, 0], x[i, 1], x[i, 2]
        reach = radius[i] + margin
        cell = d_grid_cell(px, py, pz, lo0, lo1, lo2, grid_cell, gd0, gd1, gd2)
        found = 0
        if cell >= 0:
            for s in range(grid_start[cell], grid_start[cell + 1]):
                t = grid_items[s]
                if d_triangle_within(px, py, pz, reach, tri, tri_normal, t):
                    if filling:
                        items[start[k] + found] = t
                    found += 1
        if not filling:
            count[k] = found


@cuda.jit
def geometry_forces(
    near, active, x, v, w, radius, mass, material, force, torque, mroll, wkey, wd0, wxi,
    wcount, plane_pt, plane_n, plane_geom, cyl_base, cyl_axis, cyl_radius, cyl_len, cyl_geom,
    tri, tri_normal, tri_geom, tri_start, tri_items, geom_mat, geom_vel, geom_omega,
    geom_center, tables, dt, coh_version, dashpot, use_net, rolling_spring, mindlin,
    rolling_damping, rec, rec_count, overflow, redo, part,
):  # fmt: skip
    """:func:`soilbin.engine.geometry_kernels.geometry_forces`, one near particle per thread;
    the history slots are the particle's own (``wkey[i]``, ...); each kept contact's load on
    its geometry (force, torque about the reference point) and the geometry's index go to
    ``rec[k, slot]``, as the CPU's ``contrib``, and the contacts to ``rec_count[k]``.

    A frozen particle is skipped (no force, history kept, nothing recorded). A particle whose
    contacts do not fit the slots (``wkey.shape[1]``) is left untouched and ``overflow[k]``
    set to the slots it needs; the largest need of the block goes to ``part[block]`` (0: all
    fitted). With *redo* only the particles whose ``overflow`` is set are processed (after
    the caller widened the slots), the others' results left as they are."""
    sh = cuda.shared.array(THREADS, float64)
    cap = wkey.shape[1]
    bcap = 2 * cap
    bkey = cuda.local.array(_BCAP, int64)
    bg = cuda.local.array(_BCAP, int64)
    bface = cuda.local.array(_BCAP, int64)
    bq = cuda.local.array((_BCAP, 3), float64)
    bn = cuda.local.array((_BCAP, 3), float64)
    bd = cuda.local.array(_BCAP, float64)
    nkey = cuda.local.array(MAX_SLOTS, int64)
    nd0 = cuda.local.array(MAX_SLOTS, float64)
    nxi = cuda.local.array((MAX_SLOTS, 6), float64)
    model = (coh_version, dashpot, use_net, mindlin, rolling_spring, rolling_damping)
    soil = (active, x, v, w, radius, mass, material, force, torque, mroll)
    worst = 0
    for idx in range(cuda.grid(1), near.shape[0], cuda.gridsize(1)):
        if redo and overflow[idx] == 0:
            continue
        overflow[idx] = 0
        i = near[idx]
        if not active[i]:
            rec_count[idx] = 0
            continue
        ri = radius[i]
        px, py, pz = x[i, 0], x[i, 1], x[i, 2]
        m = d_gather_candidates(
            idx, px, py, pz, ri, bcap, plane_pt, plane_n, plane_geom, cyl_base, cyl_axis,
            cyl_radius, cyl_len, cyl_geom, tri, tri_normal, tri_geom, tri_start, tri_items, bkey,
            bg, bface, bq, bn, bd,
        )  # fmt: skip
        keep = d_apply_face_priority(m, bcap, bkey, bg, bface, bd)
        if m > bcap or keep > cap:  # the slots are too few: leave it for a wider pass
            need = max(m, keep)
            overflow[idx] = need
            rec_count[idx] = 0
            worst = max(worst, need)
            continue
        rec_count[idx] = d_particle_contacts(
            i, m, (bkey, bg, bq, bn, bd), (nkey, nd0, nxi), (wkey, wd0, wxi, wcount), i,
            rec, idx, soil, (geom_mat, geom_vel, geom_omega, geom_center), tables, dt, model,
        )  # fmt: skip
    block_max(sh, worst, part)


@cuda.jit
def widen_slots(src, dst):
    """dst[k, s, c] = src[k, s, c] for the slots src has, 0 in the new ones (3-D arrays; a
    2-D one is passed as (rows, slots, 1))."""
    for k in range(cuda.grid(1), src.shape[0], cuda.gridsize(1)):
        for s in range(dst.shape[1]):
            for c in range(dst.shape[2]):
                if s < src.shape[1]:
                    dst[k, s, c] = src[k, s, c]
                else:
                    dst[k, s, c] = 0


@cuda.jit
def geometry_partials(rec, rec_count, n_near, n_geom, partial):
    """Per group of ``GROUP`` near particles and geometry: the force on the geometry, its
    torque about the reference point and the contact count, the slot loads added in particle
    order (:func:`soilbin.engine.geometry_kernels.sum_geometry_loads` within the group);
    ``partial`` is (groups, G·7)."""
    groups = partial.shape[0]
    for job in range(cuda.grid(1), groups * n_geom, cuda.gridsize(1)):
        grp = job // n_geom
        g = job - grp * n_geom
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        s4 = 0.0
        s5 = 0.0
        s6 = 0.0
        for k in range(grp * GROUP, min(n_near, (grp + 1) * GROUP)):
            for u in range(rec_count[k]):
                if int(rec[k, u, 6]) != g:
                    continue
                s0 += rec[k, u, 0]
                s1 += rec[k, u, 1]
                s2 += rec[k, u, 2]
                s3 += rec[k, u, 3]
                s4 += rec[k, u, 4]
                s5 += rec[k, u, 5]
                s6 += 1.0
        c = 7 * g
        partial[grp, c + 0] = s0
        partial[grp, c + 1] = s1
        partial[grp, c + 2] = s2
        partial[grp, c + 3] = s3
        partial[grp, c + 4] = s4
        partial[grp, c + 5] = s5
        partial[grp, c + 6] = s6


@cuda.jit
def reduce_groups(src, n_rows, dst):
    """dst[r, c] = Σ src[r·GROUP : (r + 1)·GROUP, c], in order."""
    cols = src.shape[1]
    for job in range(cuda.grid(1), dst.shape[0] * cols, cuda.gridsize(1)):
        r = job // cols
        c = job - r * cols
        acc = 0.0
        for k in range(r * GROUP, min(n_rows, (r + 1) * GROUP)):
            acc += src[k, c]
        dst[r, c] = acc


@cuda.jit
def store_sums(src, last, record, row):
    """Copy the final sums (1, G·7) into ``last`` (G, 7) and, when ``row`` ≥ 0, into the
    force recording buffer."""
    for c in range(cuda.grid(1), src.shape[1], cuda.gridsize(1)):
        g = c // 7
        q = c - 7 * g
        last[g, q] = src[0, c]
        if row >= 0:
            record[row, g, q] = src[0, c]
