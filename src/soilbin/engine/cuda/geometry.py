"""Particle–geometry contacts of the CUDA backend: the geometry placed at each step, the near
particles, their candidate triangles, the contact history slots and the per-geometry sums.

The host computes, each step, what is a handful of numbers per geometry (plane points and
normals, cylinder bases and axes, velocities, reference points; the motion functions of
:mod:`soilbin.engine.walls`) and sends them in one copy. Meshes that only translate are placed
on the device from their rest triangles (``((v − c0) + c0) + d``, the CPU's arithmetic);
rotating meshes are placed on the host, as the CPU does, and copied. Triangle normals are
computed on the device every step.

The near particles are found again, as on the CPU (:mod:`soilbin.engine.geometry_contacts`),
after every list rebuild and whenever some geometry has moved past its travel allowance (or
turned): on the device, by a mask, a prefix sum and a compaction, then the candidate
triangles of each (count, prefix sum, fill). The triangle grid is built on the host
(:func:`soilbin.engine.geometry_kernels.build_triangle_grid`, a few hundred triangles) at
those moments only.

The contact slots per particle grow as on the CPU (``capacity=None``, the default): a particle
that touches more features than there are slots is skipped by the force kernel, the host
reads the kernel's per-block need after the launch (one small copy per step), widens the
slots (history kept) and runs the kernel again for the skipped particles only, so the step
equals one started with wide slots. The device keeps a thread's candidates in fixed local
arrays, so the slots grow to :data:`~soilbin.engine.cuda.geometry_kernels.MAX_SLOTS` at most;
a particle needing more stops the run with an :class:`~soilbin.errors.InputError` naming
``run.geometry_capacity`` (the CPU backend has no such limit). A fixed capacity overflows
with the CPU's :class:`~soilbin.errors.CapacityError`.
"""

from __future__ import annotations

import logging

import numpy as np

from soilbin.engine.cuda import geometry_kernels as gk
from soilbin.engine.cuda.runtime import MAX_BLOCKS, launch
from soilbin.engine.cuda.scan import exclusive_scan, fill
from soilbin.engine.geometry_contacts import (
    INITIAL_SLOTS,
    _placed,
    _turned,
    _unit,
    geometry_motion,
    refuse_fixed_capacity,
    sort_geometries,
    travel_allowances,
    triangle_grid,
    walls_moved_too_far,
)
from soilbin.engine.neighbors import widen_springs
from soilbin.errors import InputError

RECORD_ROWS = 512  # force-series rows kept on the device before they are copied to the host
log = logging.getLogger("soilbin")


class DeviceGeometryContacts:
    """The geometries of a :class:`~soilbin.engine.cuda.simulation.CudaSimulation` and the
    contact history of every particle with them (device arrays, one row of ``capacity`` slots
    per particle).

    Parameters
    ----------
    pool : soilbin.engine.cuda.runtime.Pool
    geometries : list of Plane, Cylinder, TriangleMesh
    capacity : int, optional
        A fixed number of geometry contacts one particle may hold (at most
        :data:`~soilbin.engine.cuda.geometry_kernels.MAX_SLOTS`); None (the default) starts
        with ``INITIAL_SLOTS`` and widens the slots when a particle needs more (up to
        ``MAX_SLOTS``).
    skin : float
        The neighbour list's skin, m.
    history_width : int
        3, or 6 with type C rolling.
    """

    def __init__(self, pool, geometries, capacity: int | None = None, skin: float = 0.0,
                 history_width: int = 3):  # fmt: skip
        self.geometries = list(geometries)
        self.planes, self.cylinders, self.meshes, self.index = sort_geometries(self.geometries)
        if capacity is not None and not 1 <= int(capacity) <= gk.MAX_SLOTS:
            raise InputError("run.geometry_capacity", capacity,
                             f"1..{gk.MAX_SLOTS} on run.backend 'cuda' (or unset)")  # fmt: skip
        self.pool = pool
        self.fixed_capacity = capacity is not None
        self.capacity = int(capacity) if capacity is not None else INITIAL_SLOTS
        self.history_width = int(history_width)
        self.skin = float(skin)
        from numba import cuda

        n_tri = sum(len(m.faces) for m in self.meshes)
        tri_geom = np.empty(n_tri, np.int64)
        tri_mesh = np.empty(n_tri, np.int64)
        rest = np.zeros((n_tri, 3, 3))
        self._mesh_rows = []
        at = 0
        for k, m in enumerate(self.meshes):
            rows = slice(at, at + len(m.faces))
            tri_geom[rows] = self.index[m.name]
            tri_mesh[rows] = k
            rest[rows] = m.vertices[m.faces]
            self._mesh_rows.append(rows)
            at += len(m.faces)
        self.n_tri = n_tri
        self._d_tri_geom = cuda.to_device(tri_geom if n_tri else np.zeros(1, np.int64))
        self._d_tri_mesh = cuda.to_device(tri_mesh if n_tri else np.zeros(1, np.int64))
        self._d_rest = cuda.to_device(rest if n_tri else np.zeros((1, 3, 3)))
        self._d_tri = cuda.to_device(rest if n_tri else np.zeros((1, 3, 3)))
        self._d_normal = cuda.device_array((max(n_tri, 1), 3))
        g = len(self.geometries)
        self.material_index = np.zeros(g, np.int64)  # set by the simulation (set_materials)
        self._mat = cuda.to_device(np.zeros(max(g, 1), np.int64))
        self._plane_geom = cuda.to_device(np.array([self.index[p.name] for p in self.planes]
                                                   or [0], np.int64))  # fmt: skip
        self._cyl_geom = cuda.to_device(np.array([self.index[c.name] for c in self.cylinders]
                                                 or [0], np.int64))  # fmt: skip
        self._cyl_radius = cuda.to_device(np.array([c.radius for c in self.cylinders] or [0.0]))
        self._cyl_len = cuda.to_device(np.array([c.length for c in self.cylinders] or [0.0]))
        # one packed upload per step: vel, omega, center (G×3), plane points and normals,
        # cylinder bases and axes, mesh shifts (c0, d, flag) (all float64)
        nm = len(self.meshes)
        self._sections = {"vel": 3 * g, "omega": 3 * g, "center": 3 * g,
                          "pp": 3 * len(self.planes), "pn": 3 * len(self.planes),
                          "cb": 3 * len(self.cylinders), "ca": 3 * len(self.cylinders),
                          "shift": 7 * nm}  # fmt: skip
        size = sum(self._sections.values())
        self._pack = cuda.pinned_array(max(size, 1))
        self._d_pack = cuda.device_array(max(size, 1))
        self._views = {}
        at = 0
        for name, length in self._sections.items():
            width = 7 if name == "shift" else 3
            self._views[name] = self._d_pack[at : at + length].reshape(length // width, width)
            at += length
        self.n = 0
        self._empty_history(0)
        self.near = None
        self.n_near = 0
        self._found_at = None
        self._allowance = None
        self._grid = None
        self._tri_start = None
        self._tri_items = None
        self._placed_still = False
        self._last = cuda.to_device(np.zeros((max(g, 1), 7)))
        self._last_host = np.zeros((g, 7))
        self._last_valid = True
        self.record = cuda.device_array((RECORD_ROWS, max(g, 1), 7))
        self.status_row = pool.get("geo.part", MAX_BLOCKS)  # per-block slots needed
        self._part_host = cuda.pinned_array(MAX_BLOCKS)

    def set_materials(self, indices) -> None:
        """The material index of each geometry, in order (names resolved by the simulation)."""
        from numba import cuda

        self.material_index = np.asarray(indices, np.int64).reshape(len(self.geometries))
        self._mat = cuda.to_device(self.material_index if len(self.geometries)
                                   else np.zeros(1, np.int64))  # fmt: skip

    # ------------------------------------------------------------------ history
    def _empty_history(self, n: int) -> None:
        pool, cap, w = self.pool, self.capacity, self.history_width
        self.key = pool.get("geo.key", (n, cap), np.int64)
        self.delta0 = pool.get("geo.d0", (n, cap))
        self.spring = pool.get("geo.xi", (n, cap, w))
        self.count = pool.get("geo.count", n, np.int64)
        launch(fill, n, self.count, 0)
        self.n = n

    def resize(self, n: int) -> None:
        """Empty history for a new set of *n* particles."""
        self._empty_history(n)
        self.invalidate()

    def reorder(self, order, n: int) -> None:
        """Apply the particles' new-to-old permutation (or selection, a device int64 array of
        *n* rows) to the history."""
        from soilbin.engine.cuda.scan import take

        pool = self.pool
        key = take(pool, "geo.key'", self.key, order)
        d0 = take(pool, "geo.d0'", self.delta0, order)
        xi = take(pool, "geo.xi'", self.spring, order)
        count = take(pool, "geo.count'", self.count, order)
        # swap the buffer names, so the next reorder writes into the old arrays
        for a, b in (("geo.key", "geo.key'"), ("geo.d0", "geo.d0'"), ("geo.xi", "geo.xi'"),
                     ("geo.count", "geo.count'")):  # fmt: skip
            pool._buffers[a], pool._buffers[b] = pool._buffers[b], pool._buffers[a]
        self.key, self.delta0, self.spring, self.count = key, d0, xi, count
        self.n = n
        self.invalidate()

    def invalidate(self) -> None:
        """Forget the near particles (after the particles were moved, reordered or rebuilt)."""
        self.near = None

    # ------------------------------------------------------------------ placement
    def _placement(self, t: float):
        """Host placement at *t*: plane points and normals, cylinder bases and axes, and per
        mesh (c0, d) for a translating mesh or its triangles for a turning one. Planes and
        cylinders that do not move are placed once (again when their point or axis is
        changed)."""
        key = tuple((tuple(p.point), tuple(p.normal)) if p.motion.is_still else None
                    for p in self.planes) + tuple(
            (tuple(c.base), tuple(c.axis)) if c.motion.is_still else None
            for c in self.cylinders)  # fmt: skip
        if None in key or getattr(self, "_still_key", None) != key:
            pp = np.array([_placed(p, p.point, t) for p in self.planes], float).reshape(-1, 3)
            pn = np.array([_turned(p, p.unit_normal(), t) for p in self.planes],
                          float).reshape(-1, 3)  # fmt: skip
            cb = np.array([_placed(c, c.base, t) for c in self.cylinders], float).reshape(-1, 3)
            ca = np.array([_turned(c, _unit(c.axis), t) for c in self.cylinders],
                          float).reshape(-1, 3)  # fmt: skip
            self._still_key, self._still_placement = key, (pp, pn, cb, ca)
        pp, pn, cb, ca = self._still_placement
        meshes = []
        for m in self.meshes:
            if any(m.motion.angular_velocity):
                meshes.append(("turning", m.triangles(t)))
            else:
                meshes.append(("shift", np.asarray(m.motion.center, float),
                               m.motion.displacement(t)))  # fmt: skip
        return pp, pn, cb, ca, meshes

    def _host_triangles(self, meshes) -> np.ndarray:
        """All triangles (T, 3, 3) at a placement, by the CPU's arithmetic."""
        parts = []
        for m, placed in zip(self.meshes, meshes, strict=True):
            if placed[0] == "turning":
                parts.append(placed[1])
            else:
                c0, d = placed[1], placed[2]
                parts.append(((m.vertices - c0) @ np.eye(3).T + c0 + d)[m.faces])
        return np.ascontiguousarray(np.concatenate(parts)) if parts else np.zeros((0, 3, 3))

    def _upload(self, t: float, placement) -> None:
        pp, pn, cb, ca, meshes = placement
        values = {"pp": pp, "pn": pn, "cb": cb, "ca": ca}
        vel, omega, center = geometry_motion(self.geometries, t, len(self.geometries))
        values.update(vel=vel, omega=omega, center=center)
        shift = np.zeros((len(self.meshes), 7))
        for k, placed in enumerate(meshes):
            if placed[0] == "shift":
                shift[k, :3], shift[k, 3:6], shift[k, 6] = placed[1], placed[2], 1.0
        values["shift"] = shift
        packed = np.concatenate([np.asarray(values[name], float).ravel()
                                 for name in self._sections] or [np.zeros(0)])  # fmt: skip
        if not np.array_equal(packed, getattr(self, "_uploaded", None)):
            self._pack[: len(packed)] = packed
            self._d_pack.copy_to_device(self._pack)
            self._uploaded = packed
        if self.n_tri:
            all_still = all(m.motion.is_still for m in self.meshes)
            if not (all_still and self._placed_still):
                for rows, placed in zip(self._mesh_rows, meshes, strict=True):
                    if placed[0] == "turning":
                        self._d_tri[rows].copy_to_device(np.ascontiguousarray(placed[1]))
                launch(gk.place_triangles, self.n_tri, self._d_rest, self._d_tri_mesh,
                       self._views["shift"], self._d_tri)  # fmt: skip
                launch(gk.triangle_normals, self.n_tri, self._d_tri, self._d_normal)
                self._placed_still = all_still

    def _moved_too_far(self, placement) -> bool:
        meshes, meshes0 = placement[4], self._found_at[4]
        allowance = self._allowance[2]
        if walls_moved_too_far(placement, self._found_at, self._allowance):
            return True
        for now, then in zip(meshes, meshes0, strict=True):
            if now[0] == "turning":
                moved = np.sqrt(((now[1] - then[1]) ** 2).sum(axis=2).max())
            else:
                moved = np.sqrt(((now[2] - then[2]) ** 2).sum())
            if moved > allowance:
                return True
        return False

    def _find_near(self, p, n: int, r_max: float, placement) -> None:
        from numba import cuda

        pool = self.pool
        meshes = placement[4]
        self._allowance = planes, cylinders, mesh_allowance = travel_allowances(self, self.skin)
        mesh_margin = self.skin + mesh_allowance
        tri = self._host_triangles(meshes)
        lo, dims, cell, start, items = triangle_grid(tri, r_max, mesh_margin)
        grid = (float(lo[0]), float(lo[1]), float(lo[2]), float(cell), int(dims[0]),
                int(dims[1]), int(dims[2]))  # fmt: skip
        d_start = cuda.to_device(start)
        d_items = cuda.to_device(items if len(items) else np.zeros(1, np.int64))
        d_pm = cuda.to_device(self.skin + planes if len(planes) else np.zeros(1))
        d_cm = cuda.to_device(self.skin + cylinders if len(cylinders) else np.zeros(1))
        mask = pool.get("near.mask", n, np.int64)
        v = self._views
        launch(gk.near_geometry, n, p["position"], p["radius"], d_pm, v["pp"], v["pn"], d_cm,
               v["cb"], v["ca"], self._cyl_radius, self._cyl_len, *grid, d_start,
               mask)  # fmt: skip
        at = exclusive_scan(pool, mask, n, "near.at")
        m = int(at[n : n + 1].copy_to_host()[0])
        near = pool.get("near.index", m, np.int64)
        launch(gk.compact, n, mask, at, near, self.count)
        tri_count = pool.get("near.tri_count", m, np.int64)
        empty = pool.get("empty.i64", 0, np.int64)
        args = (p["position"], p["radius"], mesh_margin, near, self._d_tri, self._d_normal,
                *grid, d_start, d_items)  # fmt: skip
        launch(gk.near_triangles, m, *args, tri_count, empty, empty)
        tri_start = exclusive_scan(pool, tri_count, m, "near.tri_start")
        total = int(tri_start[m : m + 1].copy_to_host()[0])
        tri_items = pool.get("near.tri_items", max(total, 1), np.int64)
        launch(gk.near_triangles, m, *args, tri_count, tri_start, tri_items)
        self.near, self.n_near = near, m
        self._tri_start, self._tri_items = tri_start, tri_items
        self._keep = (d_start, d_items, d_pm, d_cm)  # alive while the kernels may read them
        self._found_at = placement

    # ------------------------------------------------------------------ forces
    def add_forces(self, p, n: int, r_max: float, t: float, dt: float, tables, options,
                   record_row: int) -> None:  # fmt: skip
        """Add the geometry contact forces at time *t* to the device particle arrays *p*
        (frozen particles skipped), sum them per geometry into :attr:`last` (and into row
        *record_row* of :attr:`record` when ≥ 0), widening the slots if a particle needs more
        (see the module note)."""
        g = len(self.geometries)
        self._last_valid = False
        if g == 0 or n == 0:
            launch(fill, 7 * max(g, 1), self._last.reshape(7 * max(g, 1)), 0.0)
            if g and record_row >= 0:
                launch(gk.store_sums, 7 * g, self._zeros(g), self._last, self.record, record_row)
            return
        placement = self._placement(t)
        self._upload(t, placement)
        if self.near is None or self._moved_too_far(placement):
            self._find_near(p, n, r_max, placement)
        m = self.n_near
        pool = self.pool
        rec = pool.get("geo.rec", (m, self.capacity, gk.N_RECORD))
        rec_count = pool.get("geo.rec_count", m, np.int64)
        overflow = pool.get("geo.overflow", m, np.int64)
        v = self._views
        redo = False
        while m:
            blocks = launch(
                gk.geometry_forces, m, self.near, p["active"], p["position"], p["velocity"],
                p["angular_velocity"], p["radius"], p["mass"], p["material"], p["force"],
                p["torque"], p["rolling"], self.key, self.delta0, self.spring, self.count,
                v["pp"], v["pn"], self._plane_geom, v["cb"], v["ca"], self._cyl_radius,
                self._cyl_len, self._cyl_geom, self._d_tri, self._d_normal, self._d_tri_geom,
                self._tri_start, self._tri_items, self._mat, v["vel"], v["omega"], v["center"],
                tables, dt, options.cohesion_code, options.normal_dashpot,
                options.limits_use_net_force, options.rolling_spring, options.tangential_mindlin,
                options.rolling_damping, rec, rec_count, overflow, redo, self.status_row,
            )  # fmt: skip
            self.status_row.copy_to_host(self._part_host)  # waits for the kernel
            needed = int(self._part_host[:blocks].max())
            if needed == 0:
                break
            rec = self._widen(needed, m)
            redo = True
        rows = max(1, -(-m // gk.GROUP))
        level = pool.get("geo.sum0", (rows, 7 * g))
        launch(gk.geometry_partials, rows * g, rec, rec_count, m, g, level)
        depth = 0
        while rows > 1:
            depth += 1
            up = max(1, -(-rows // gk.GROUP))
            nxt = pool.get(f"geo.sum{depth}", (up, 7 * g))
            launch(gk.reduce_groups, up * 7 * g, level, rows, nxt)
            level, rows = nxt, up
        launch(gk.store_sums, 7 * g, level, self._last, self.record, record_row)

    def _widen(self, needed: int, m: int = 0):
        """Give every particle at least *needed* contact slots (history, and the slot loads of
        the *m* near particles computed so far, kept); return the widened load records. Raises
        when the capacity is fixed, or past the device's ``MAX_SLOTS``."""
        refuse_fixed_capacity(self, needed)
        wider = min(max(needed, 2 * self.capacity), gk.MAX_SLOTS)
        if wider <= self.capacity:
            raise InputError(
                "run.geometry_capacity", needed,
                f"at most {gk.MAX_SLOTS} geometry contacts per particle on run.backend 'cuda' "
                f"(a particle touches {needed} geometry features at once): run it with "
                "run.backend = 'cpu', whose slots have no such limit",
            )  # fmt: skip
        log.info("geometry contact slots widened %d -> %d per particle (cuda)", self.capacity,
                 wider)  # fmt: skip
        pool, n, w = self.pool, self.n, self.history_width
        for name, attr, rest in (("geo.key", "key", ()), ("geo.d0", "delta0", ()),
                                 ("geo.xi", "spring", (w,))):  # fmt: skip
            old = getattr(self, attr)
            new = pool.get(name + "'", (n, wider, *rest), old.dtype)
            launch(gk.widen_slots, n, _as3(old), _as3(new))
            pool._buffers[name], pool._buffers[name + "'"] = (pool._buffers[name + "'"],
                                                              pool._buffers[name])  # fmt: skip
            setattr(self, attr, new)
        old_rec = pool.get("geo.rec", (m, self.capacity, gk.N_RECORD))
        rec = pool.get("geo.rec'", (m, wider, gk.N_RECORD))
        launch(gk.widen_slots, m, old_rec, rec)
        pool._buffers["geo.rec"], pool._buffers["geo.rec'"] = (pool._buffers["geo.rec'"],
                                                              pool._buffers["geo.rec"])  # fmt: skip
        self.capacity = wider
        return rec

    def _zeros(self, g):
        z = self.pool.get("geo.zeros", (1, 7 * g))
        launch(fill, 7 * g, z.reshape(7 * g), 0.0)
        return z

    @property
    def last(self) -> np.ndarray:
        """Per geometry: force on it (N), torque about its reference point (N·m), contact
        count, at the last force computation (a host copy, made when first read)."""
        if not self._last_valid:
            g = len(self.geometries)
            self._last_host = self._last.copy_to_host()[:g]
            self._last_valid = True
        return self._last_host

    # ------------------------------------------------------------------ checkpoints
    def arrays(self) -> dict[str, np.ndarray]:
        """History in the CPU's checkpoint layout (one row per particle holding contacts)."""
        count = self.count.copy_to_host() if self.n else np.zeros(0, np.int64)
        rows = np.flatnonzero(count > 0)
        key = self.key.copy_to_host()[rows] if self.n else np.zeros((0, self.capacity), np.int64)
        d0 = self.delta0.copy_to_host()[rows] if self.n else np.zeros((0, self.capacity))
        xi = (self.spring.copy_to_host()[rows] if self.n
              else np.zeros((0, self.capacity, self.history_width)))  # fmt: skip
        count = count[rows]
        unused = np.arange(self.capacity)[None, :] >= count[:, None]
        return {
            "geo_rows": rows.astype(np.int64),
            "geo_key": np.where(unused, 0, key),
            "geo_delta0": np.where(unused, 0.0, d0),
            "geo_spring": np.where(unused[:, :, None], 0.0, xi),
            "geo_count": count,
            "geo_last": self.last.copy(),
        }

    def load_arrays(self, arrays, n: int) -> None:
        """Restore what :meth:`arrays` (or the CPU's ``GeometryContacts.arrays``) returned, for
        *n* particles."""
        count = np.asarray(arrays["geo_count"])
        rows = arrays.get("geo_rows")
        keep = np.arange(len(count)) if rows is not None else np.flatnonzero(count > 0)
        rows = np.asarray(rows if rows is not None else keep, np.int64)
        self._fit_slots(np.asarray(arrays["geo_key"]).shape[1], int(count.max(initial=0)))
        cap, w = self.capacity, self.history_width
        key = np.zeros((n, cap), np.int64)
        d0 = np.zeros((n, cap))
        xi = np.zeros((n, cap, w))
        cnt = np.zeros(n, np.int64)
        src_key = np.asarray(arrays["geo_key"])[keep]
        width = min(cap, src_key.shape[1]) if src_key.ndim == 2 else cap
        key[rows, :width] = src_key[:, :width]
        d0[rows, :width] = np.asarray(arrays["geo_delta0"])[keep][:, :width]
        xi[rows, :width] = widen_springs(np.asarray(arrays["geo_spring"])[keep], w)[:, :width]
        cnt[rows] = count[keep]
        self._empty_history(n)
        if n:
            self.key.copy_to_device(key)
            self.delta0.copy_to_device(d0)
            self.spring.copy_to_device(xi)
            self.count.copy_to_device(cnt)
        g = len(self.geometries)
        last = np.zeros((max(g, 1), 7))
        saved_last = np.asarray(arrays["geo_last"])
        if saved_last.shape == (g, 7):  # else a scene with other geometry: recomputed next step
            last[:g] = saved_last
        self._last.copy_to_device(last)
        self._last_valid = False
        self.invalidate()

    def _fit_slots(self, saved: int, used: int) -> None:
        """The slots for a loaded history *saved* slots wide with at most *used* contacts per
        particle, as the CPU's ``GeometryContacts._fit_slots`` (within ``MAX_SLOTS``)."""
        if used > self.capacity and self.fixed_capacity:
            self._widen(used)  # raises: the state holds more contacts than allowed
        if used > gk.MAX_SLOTS:
            self.capacity = gk.MAX_SLOTS
            self._widen(used)  # raises: past the device's limit
        if saved > self.capacity and not self.fixed_capacity:
            self.capacity = min(saved, gk.MAX_SLOTS)

    def host_history(self) -> dict[str, np.ndarray]:
        """Per-particle history slots as host arrays (key, delta0, spring, count)."""
        return {
            "key": self.key.copy_to_host(),
            "delta0": self.delta0.copy_to_host(),
            "spring": self.spring.copy_to_host(),
            "count": self.count.copy_to_host(),
        }


def _as3(a):
    """A slot array as (rows, slots, columns): 2-D ones get one column."""
    return a if a.ndim == 3 else a.reshape(a.shape[0], a.shape[1], 1)
