"""Particle–geometry contact bookkeeping: per-particle history slots, the geometry arrays at the
current time, the triangle grid, the particles near geometry, and the per-geometry force,
torque and contact count.

Only particles that may touch some geometry are visited each step. They are found (with the
triangle grid) when the neighbour list is rebuilt, and again whenever some geometry has moved
farther than its travel allowance since: between list rebuilds a particle moves at most half
the skin from where the list was built, so at most one skin from where the near set was
found; a geometry that was still when they were found has no allowance, a moving one
``TRAVEL`` skins. So every particle within R + skin + allowance of a geometry is kept. A
geometry turned (a rotated plane or cylinder axis) is found again every step it turns.

The contact history (plastic overlap and tangential spring per contact slot) is kept only for
the near particles, one row each, in their order: a particle farther than R from every
geometry has no contact to remember. When the near set is found again, rows move to their
particle's new place by a sorted search; when the particles are reordered or deleted, the rows
follow their particles.

The slots per particle grow on demand: a particle touching more features than there are slots
is skipped by the kernel (no force, no history written), the slots are widened, and that
particle alone is computed again in the same step, so the result equals a run started with
wide slots. A fixed capacity (``capacity=N``) raises a :class:`~soilbin.errors.CapacityError`
instead. The loads on each geometry are summed in particle order from per-slot contributions,
whatever the threads and whichever non-touching particles were visited.
"""

from __future__ import annotations

import logging

import numpy as np

from soilbin.engine.geometry_kernels import (
    GeometryHistory,
    GeometryMotion,
    PairLaw,
    Shapes,
    build_triangle_grid,
    geometry_forces,
    near_geometry,
    near_triangles,
    sum_geometry_loads,
    triangle_normals,
)
from soilbin.engine.neighbors import widen_springs
from soilbin.engine.records import law_choices, soil_arrays
from soilbin.engine.walls import Cylinder, Plane, TriangleMesh
from soilbin.errors import CapacityError, InputError

TRAVEL = 2.0  # how far (in skins) a moving geometry may go before its near set is found again
INITIAL_SLOTS = 6  # geometry contact slots per particle to start with when they may grow
log = logging.getLogger("soilbin")


class GeometryContacts:
    """The geometries of a simulation and the contact history of every particle with them.

    Parameters
    ----------
    geometries : list of Plane, Cylinder, TriangleMesh
    capacity : int, optional
        A fixed number of geometry contacts one particle may have at once (overflow raises
        :class:`~soilbin.errors.CapacityError` naming ``run.geometry_capacity``); None (the
        default) starts with ``INITIAL_SLOTS`` and widens the slots whenever a particle needs
        more.
    skin : float
        The neighbour list's skin, m (see the module note); 0 finds the near particles anew
        every step any geometry moves.
    history_width : int
        Spring history per contact slot: 3 (tangential spring) or 6 (and the type C rolling
        torque).
    """

    def __init__(
        self, geometries, capacity: int | None = None, skin: float = 0.0, history_width: int = 3
    ):
        self.geometries = list(geometries)
        self.planes, self.cylinders, self.meshes, self.index = sort_geometries(self.geometries)
        if capacity is not None and int(capacity) < 1:
            raise InputError("run.geometry_capacity", capacity, "an integer >= 1 (or unset)")
        self.fixed_capacity = capacity is not None
        self.capacity = int(capacity) if capacity is not None else INITIAL_SLOTS
        self.history_width = int(history_width)
        self._empty_history()
        n_tri = sum(len(m.faces) for m in self.meshes)
        self.tri_geom = np.empty(n_tri, np.int64)
        at = 0
        for m in self.meshes:
            self.tri_geom[at : at + len(m.faces)] = self.index[m.name]
            at += len(m.faces)
        self.last = np.zeros((len(self.geometries), 7))
        self._plane_geom = np.array([self.index[p.name] for p in self.planes], np.int64)
        self._cylinder_geom = np.array([self.index[c.name] for c in self.cylinders], np.int64)
        self.skin = float(skin)
        self.material_index = np.array(
            [g.material if isinstance(g.material, int) else -1 for g in self.geometries], np.int64
        )  # resolved by set_materials when materials are named
        self.near = None  # particles that may touch geometry; None: find them at the next step
        self._found_at = None  # geometry placement when they were found
        self._allowance = None  # and how far each geometry may move before they are found again
        self._triangles = None  # candidate triangles of each near particle (CSR)

    def set_materials(self, indices) -> None:
        """The material index of each geometry, in order (names resolved by the simulation)."""
        self.material_index = np.asarray(indices, np.int64)

    def _empty_history(self) -> None:
        self.rows = np.zeros(0, np.int64)  # particle of each history row, ascending
        self.key = np.zeros((0, self.capacity), np.int64)
        self.delta0 = np.zeros((0, self.capacity))
        self.spring = np.zeros((0, self.capacity, self.history_width))
        self.count = np.zeros(0, np.int64)

    def resize(self, n: int) -> None:
        """Empty history (for a new set of *n* particles)."""
        self._empty_history()
        self.invalidate()

    def reorder(self, order: np.ndarray) -> None:
        """Apply the particles' new-to-old permutation (or selection) to the history."""
        order = np.asarray(order, np.int64)
        size = max(int(order.max()) + 1 if len(order) else 0,
                   int(self.rows.max()) + 1 if len(self.rows) else 0)  # fmt: skip
        new_index = np.full(size, -1, np.int64)
        new_index[order] = np.arange(len(order))
        moved = new_index[self.rows]
        keep = np.flatnonzero(moved >= 0)  # rows of deleted particles go
        keep = keep[np.argsort(moved[keep], kind="stable")]
        self.rows = moved[keep]
        self.key, self.delta0 = self.key[keep], self.delta0[keep]
        self.spring, self.count = self.spring[keep], self.count[keep]
        self.invalidate()

    def invalidate(self) -> None:
        """Forget the near particles (after the particles were moved, reordered or rebuilt)."""
        self.near = None

    def _placement(self, t: float):
        """Plane points and normals, cylinder bases and axes, and triangles at *t* (m)."""
        pp = np.array([_placed(p, p.point, t) for p in self.planes], float)
        pn = np.array([_turned(p, p.unit_normal(), t) for p in self.planes], float)
        cb = np.array([_placed(c, c.base, t) for c in self.cylinders], float)
        ca = np.array([_turned(c, _unit(c.axis), t) for c in self.cylinders], float)
        if self.meshes:
            tri = np.ascontiguousarray(np.concatenate([m.triangles(t) for m in self.meshes]))
        else:
            tri = np.zeros((0, 3, 3))
        return pp.reshape(-1, 3), pn.reshape(-1, 3), cb.reshape(-1, 3), ca.reshape(-1, 3), tri

    def _moved_too_far(self, placement) -> bool:
        """Has some geometry gone past its travel allowance (or turned) since the near
        particles were found?"""
        tri, tri0 = placement[4], self._found_at[4]
        meshes = self._allowance[2]
        if walls_moved_too_far(placement, self._found_at, self._allowance):
            return True
        return bool(len(tri) and np.sqrt(((tri - tri0) ** 2).sum(axis=2).max()) > meshes)

    def _find_near(self, p, placement, normal) -> None:
        pp, pn, cb, ca, tri = placement
        r_max = float(p["radius"].max())
        self._allowance = planes, cylinders, meshes = travel_allowances(self, self.skin)
        mesh_margin = self.skin + meshes
        lo, dims, cell, start, items = triangle_grid(tri, r_max, mesh_margin)
        radius = np.array([c.radius for c in self.cylinders], float)
        length = np.array([c.length for c in self.cylinders], float)
        mask = near_geometry(p["position"], p["radius"], self.skin + planes, pp, pn,
                             self.skin + cylinders, cb, ca, radius, length, lo, cell, dims,
                             start)  # fmt: skip
        self.near = np.flatnonzero(mask)
        self._move_rows(self.near)
        self._triangles = near_triangles(p["position"], p["radius"], mesh_margin, self.near, tri,
                                         normal, lo, cell, dims, start, items)  # fmt: skip
        self._found_at = placement

    def _move_rows(self, near: np.ndarray) -> None:
        """Give every particle of *near* a history row: its old one if it had one, else an
        empty one (an old row left out held no contact: its particle is not near)."""
        m = len(near)
        key = np.zeros((m, self.capacity), np.int64)
        delta0 = np.zeros((m, self.capacity))
        spring = np.zeros((m, self.capacity, self.history_width))
        count = np.zeros(m, np.int64)
        if len(self.rows):
            at = np.minimum(np.searchsorted(self.rows, near), len(self.rows) - 1)
            had = np.flatnonzero(self.rows[at] == near)
            old = at[had]
            key[had], delta0[had], spring[had] = self.key[old], self.delta0[old], self.spring[old]
            count[had] = self.count[old]
        self.rows = near
        self.key, self.delta0, self.spring, self.count = key, delta0, spring, count

    def _arrays(self, t: float, placement, normal):
        g = len(self.geometries)
        mat = self.material_index
        vel, omega, center = geometry_motion(self.geometries, t, max(g, 1))
        pp, pn, cb, ca, tri = placement
        planes = (pp, pn, self._plane_geom)
        cylinders = (
            cb,
            ca,
            np.array([c.radius for c in self.cylinders], float),
            np.array([c.length for c in self.cylinders], float),
            self._cylinder_geom,
        )
        return (
            mat,
            vel,
            omega,
            center,
            planes,
            cylinders,
            (tri, normal, self.tri_geom, *self._triangles),
        )

    def add_forces(self, p, t, dt, tables, options) -> np.ndarray:
        """Add geometry contact forces to the particle arrays *p*; return per-geometry sums.

        Returns
        -------
        ndarray (G, 7)
            Force on each geometry (N), torque about its reference point (N·m), contact count.
        """
        n = len(p["radius"])
        g = len(self.geometries)
        if g == 0 or n == 0:
            self.last = np.zeros((g, 7))
            return self.last
        placement = self._placement(t)
        normal = triangle_normals(placement[4])
        if self.near is None or self._moved_too_far(placement):
            self._find_near(p, placement, normal)
        mat, vel, omega, center, planes, cylinders, meshes = self._arrays(t, placement, normal)
        soil = soil_arrays(p)
        shapes = Shapes(*planes, *cylinders, *meshes)
        motion = GeometryMotion(mat, vel, omega, center)
        law = PairLaw(*(tables[name] for name in PairLaw._fields))
        choices = law_choices(options)
        rows = len(self.near)
        overflow = np.zeros(rows, np.int64)
        todo = np.arange(rows, dtype=np.int64)
        while len(todo):
            contrib = self._contributions(rows)
            history = GeometryHistory(self.key, self.delta0, self.spring, self.count, contrib,
                                      overflow)  # fmt: skip
            skipped = geometry_forces(todo, self.near, soil, history, shapes, motion, law,
                                      choices, dt)  # fmt: skip
            if not skipped:
                break
            self._widen(int(overflow.max()))
            todo = np.flatnonzero(overflow > 0).astype(np.int64)
        self.last = sum_geometry_loads(self._contributions(rows), self.count, self.near,
                                       p["active"], g)  # fmt: skip
        return self.last

    def _contributions(self, rows: int) -> np.ndarray:
        """The per-slot load buffer (rows, capacity, 7), reused step after step."""
        buf = getattr(self, "_contrib", None)
        if buf is None or buf.shape[0] < rows or buf.shape[1] != self.capacity:
            buf = np.empty((max(rows, 16), self.capacity, 7))
            self._contrib = buf
        return buf

    def _widen(self, needed: int) -> None:
        """Give every particle at least *needed* contact slots (history kept), or raise when
        the capacity is fixed."""
        refuse_fixed_capacity(self, needed)
        wider = max(needed, 2 * self.capacity)
        log.info("geometry contact slots widened %d -> %d per particle", self.capacity, wider)
        m, extra = len(self.rows), wider - self.capacity
        self.key = np.concatenate([self.key, np.zeros((m, extra), np.int64)], axis=1)
        self.delta0 = np.concatenate([self.delta0, np.zeros((m, extra))], axis=1)
        shape = (m, extra, self.history_width)
        self.spring = np.concatenate([self.spring, np.zeros(shape)], axis=1)
        self.capacity = wider
        # rows widened in the middle of a step: the slot loads computed so far are kept
        old = getattr(self, "_contrib", None)
        self._contrib = None
        buf = self._contributions(m)
        if old is not None:
            buf[: old.shape[0], : old.shape[1]] = old[: buf.shape[0]]

    def arrays(self) -> dict[str, np.ndarray]:
        """History arrays by name (for checkpoints), unused slots zeroed."""
        unused = np.arange(self.capacity)[None, :] >= self.count[:, None]
        return {
            "geo_rows": self.rows,
            "geo_key": np.where(unused, 0, self.key),
            "geo_delta0": np.where(unused, 0.0, self.delta0),
            "geo_spring": np.where(unused[:, :, None], 0.0, self.spring),
            "geo_count": self.count,
            "geo_last": self.last,
        }

    def load_arrays(self, arrays) -> None:
        """Restore what :meth:`arrays` returned (or the first format's one row per particle)."""
        count = np.ascontiguousarray(arrays["geo_count"])
        rows = arrays.get("geo_rows")
        keep = np.arange(len(count)) if rows is not None else np.flatnonzero(count > 0)
        self.rows = np.ascontiguousarray(rows if rows is not None else keep, np.int64)
        self.key = np.ascontiguousarray(arrays["geo_key"][keep])
        self.delta0 = np.ascontiguousarray(arrays["geo_delta0"][keep])
        self.spring = widen_springs(arrays["geo_spring"][keep], self.history_width)
        self.count = count[keep]
        last = np.asarray(arrays["geo_last"])
        g = len(self.geometries)
        self.last = np.ascontiguousarray(last) if last.shape == (g, 7) else np.zeros((g, 7))
        self._fit_slots()
        self._contrib = None
        self.invalidate()

    def _fit_slots(self) -> None:
        """Make the loaded history as wide as the slots (a state saved with other slots)."""
        saved = self.key.shape[1]
        used = int(self.count.max()) if len(self.count) else 0
        if saved > self.capacity and (not self.fixed_capacity or used > self.capacity):
            if self.fixed_capacity:
                self._widen(used)  # raises: the state holds more contacts than allowed
            self.capacity = saved
            return
        width = self.capacity
        self.key = _columns(self.key, width)
        self.delta0 = _columns(self.delta0, width)
        self.spring = _columns(self.spring, width)


def sort_geometries(geometries: list):
    """The planes, cylinders and triangle meshes among *geometries*, and each geometry's
    index by name (names must be unique).

    Examples
    --------
    >>> floor = Plane("floor", 0, point=(0, 0, 0), normal=(0, 0, 1))
    >>> sort_geometries([floor])[3]
    {'floor': 0}
    """
    names = [g.name for g in geometries]
    if len(set(names)) != len(names):
        raise InputError("geometries", names, "unique names")
    planes = [g for g in geometries if isinstance(g, Plane)]
    cylinders = [g for g in geometries if isinstance(g, Cylinder)]
    meshes = [g for g in geometries if isinstance(g, TriangleMesh)]
    return planes, cylinders, meshes, {g.name: k for k, g in enumerate(geometries)}


def travel_allowances(contacts, skin: float):
    """Travel allowance (m) of each plane and cylinder of *contacts* (the ``planes``,
    ``cylinders`` and ``meshes`` it holds) and of its meshes: none for a geometry that is
    still now, ``TRAVEL`` × *skin* (m) for a moving one."""

    def allowance(geometry):
        return 0.0 if geometry.motion.is_still else TRAVEL * skin

    planes = np.array([allowance(g) for g in contacts.planes], float)
    cylinders = np.array([allowance(g) for g in contacts.cylinders], float)
    meshes = max((allowance(g) for g in contacts.meshes), default=0.0)
    return planes, cylinders, meshes


def walls_moved_too_far(placement, found_at, allowance) -> bool:
    """Has a plane or cylinder gone past its travel allowance (m), or turned, between the
    placements *found_at* and *placement* (plane points and normals, cylinder bases and axes
    first)?"""
    pp, pn, cb, ca = placement[:4]
    pp0, pn0, cb0, ca0 = found_at[:4]
    planes, cylinders = allowance[:2]
    if not (np.array_equal(pn, pn0) and np.array_equal(ca, ca0)):
        return True
    if len(pp) and np.any(np.abs(np.einsum("ij,ij->i", pp - pp0, pn)) > planes):
        return True
    return bool(len(cb) and np.any(np.linalg.norm(cb - cb0, axis=1) > cylinders))


def triangle_grid(tri: np.ndarray, r_max: float, mesh_margin: float):
    """The grid of triangles *tri* (m) for particles of radius up to *r_max* (m) within
    *mesh_margin* (m): ``(lo, dims, cell, start, items)`` of :func:`build_triangle_grid`, a
    one-cell empty grid without triangles."""
    if len(tri):
        reach = r_max + mesh_margin
        extent = np.ptp(tri.reshape(-1, 3), axis=0) + 2 * reach
        cell = max(2.0 * r_max, float(np.cbrt(np.prod(extent) / 4e6)))
        lo, dims, start, items = build_triangle_grid(tri, reach, cell)
        return lo, dims, cell, start, items
    return np.zeros(3), np.ones(3, np.int64), 1.0, np.zeros(2, np.int64), np.zeros(0, np.int64)


def geometry_motion(geometries: list, t: float, rows: int):
    """Velocity (m/s), angular velocity (rad/s) and reference point (m) of each geometry at
    *t* (s), as three (rows, 3) arrays (zero past the geometries)."""
    vel = np.zeros((rows, 3))
    omega = np.zeros((rows, 3))
    center = np.zeros((rows, 3))
    for k, geo in enumerate(geometries):
        if geo.motion.is_still:
            center[k] = geo.motion.center
            continue
        vel[k] = geo.motion.velocity_at(t)
        omega[k] = geo.motion.omega_at(t)
        center[k] = geo.reference_point(t)
    return vel, omega, center


def refuse_fixed_capacity(contacts, needed: int) -> None:
    """Raise :class:`~soilbin.errors.CapacityError` when *contacts* has a fixed capacity
    and a particle needs *needed* slots."""
    if contacts.fixed_capacity:
        raise CapacityError(
            f"geometry contact capacity {contacts.capacity} per particle exceeded: a particle "
            f"touches {needed} geometry features at once; raise run.geometry_capacity or "
            "leave it unset (the slots then grow)", "run.geometry_capacity", needed,
        )  # fmt: skip


def _columns(a: np.ndarray, width: int) -> np.ndarray:
    """*a* with *width* slot columns (axis 1): cut, or padded with zeros."""
    out = np.zeros((a.shape[0], width, *a.shape[2:]), a.dtype)
    keep = min(width, a.shape[1])
    out[:, :keep] = a[:, :keep]
    return out


def _placed(geometry, point, t: float):
    """*point* (given at time 0) of *geometry* at *t*, m."""
    if geometry.motion.is_still:
        return point
    return geometry.transform(np.array([point], float), t)[0]


def _turned(geometry, direction, t: float):
    """*direction* (at time 0) of *geometry* turned to *t*."""
    if not any(geometry.motion.angular_velocity):
        return direction
    return geometry.motion.rotation(t) @ direction


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    length = np.linalg.norm(v)
    if length == 0.0:
        raise InputError("axis", v.tolist(), "a non-zero vector")
    return v / length
