"""Particle–geometry contact bookkeeping: per-particle history slots, the geometry arrays at the
current time, the triangle grid, and the per-geometry force, torque and contact count."""

from __future__ import annotations

import numpy as np

from soilbin.engine.geometry_kernels import build_triangle_grid, geometry_forces
from soilbin.engine.state import take_rows
from soilbin.engine.walls import Cylinder, Plane, TriangleMesh
from soilbin.errors import CapacityError, InputError


class GeometryContacts:
    """The geometries of a simulation and the contact history of every particle with them.

    Parameters
    ----------
    geometries : list of Plane, Cylinder, TriangleMesh
    capacity : int
        Geometry contacts one particle may have at once; overflow raises naming it.
    """

    def __init__(self, geometries, capacity: int = 6):
        names = [g.name for g in geometries]
        if len(set(names)) != len(names):
            raise InputError("geometries", names, "unique names")
        self.geometries = list(geometries)
        self.capacity = int(capacity)
        self.key = np.zeros((0, self.capacity), np.int64)
        self.delta0 = np.zeros((0, self.capacity))
        self.spring = np.zeros((0, self.capacity, 3))
        self.count = np.zeros(0, np.int64)
        self.planes = [g for g in self.geometries if isinstance(g, Plane)]
        self.cylinders = [g for g in self.geometries if isinstance(g, Cylinder)]
        self.meshes = [g for g in self.geometries if isinstance(g, TriangleMesh)]
        self.index = {g.name: k for k, g in enumerate(self.geometries)}
        n_tri = sum(len(m.faces) for m in self.meshes)
        self.tri_geom = np.empty(n_tri, np.int64)
        at = 0
        for m in self.meshes:
            self.tri_geom[at : at + len(m.faces)] = self.index[m.name]
            at += len(m.faces)
        self.last = np.zeros((len(self.geometries), 7))

    def resize(self, n: int) -> None:
        """Empty history for *n* particles."""
        self.key = np.zeros((n, self.capacity), np.int64)
        self.delta0 = np.zeros((n, self.capacity))
        self.spring = np.zeros((n, self.capacity, 3))
        self.count = np.zeros(n, np.int64)

    def reorder(self, order: np.ndarray) -> None:
        """Apply the particles' new-to-old permutation (or selection) to the history."""
        self.key = take_rows(self.key, order)
        self.delta0 = take_rows(self.delta0, order)
        self.spring = take_rows(self.spring.reshape(len(self.spring), -1), order).reshape(
            -1, self.capacity, 3
        )
        self.count = take_rows(self.count, order)

    def _arrays(self, t: float, r_max: float):
        g = len(self.geometries)
        mat = np.array([geo.material for geo in self.geometries], np.int64)
        vel = np.zeros((max(g, 1), 3))
        omega = np.zeros((max(g, 1), 3))
        center = np.zeros((max(g, 1), 3))
        for k, geo in enumerate(self.geometries):
            vel[k] = geo.motion.velocity_at(t)
            omega[k] = geo.motion.omega_at(t)
            center[k] = geo.reference_point(t)
        pp = np.array([p.transform(np.array([p.point], float), t)[0] for p in self.planes])
        pn = np.array([p.motion.rotation(t) @ p.unit_normal() for p in self.planes])
        cb = np.array([c.transform(np.array([c.base], float), t)[0] for c in self.cylinders])
        ca = np.array([c.motion.rotation(t) @ _unit(c.axis) for c in self.cylinders])
        planes = (
            pp.reshape(-1, 3),
            pn.reshape(-1, 3),
            np.array([self.index[p.name] for p in self.planes], np.int64),
        )
        cylinders = (
            cb.reshape(-1, 3),
            ca.reshape(-1, 3),
            np.array([c.radius for c in self.cylinders], float),
            np.array([c.length for c in self.cylinders], float),
            np.array([self.index[c.name] for c in self.cylinders], np.int64),
        )
        if self.meshes:
            tri = np.ascontiguousarray(np.concatenate([m.triangles(t) for m in self.meshes]))
            extent = np.ptp(tri.reshape(-1, 3), axis=0) + 2 * r_max
            cell = max(2.0 * r_max, float(np.cbrt(np.prod(extent) / 4e6)))
            lo, dims, start, items = build_triangle_grid(tri, r_max, cell)
            normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            length = np.linalg.norm(normal, axis=1)
            normal = np.ascontiguousarray(normal / np.where(length > 0, length, 1.0)[:, None])
        else:
            tri = np.zeros((0, 3, 3))
            normal = np.zeros((0, 3))
            lo, dims, cell = np.zeros(3), np.ones(3, np.int64), 1.0
            start, items = np.zeros(2, np.int64), np.zeros(0, np.int64)
        return (
            mat,
            vel,
            omega,
            center,
            planes,
            cylinders,
            (tri, normal, self.tri_geom, lo, cell, dims, start, items),
        )

    def add_forces(self, p, t, dt, tables, options, threads) -> np.ndarray:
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
        mat, vel, omega, center, planes, cylinders, meshes = self._arrays(
            t, float(p["radius"].max())
        )
        nchunks = max(1, min(8 * threads, n // 256 or 1))
        out = np.empty((nchunks, g, 7))
        worst = geometry_forces(
            nchunks, p["position"], p["velocity"], p["angular_velocity"], p["radius"], p["mass"],
            p["material"], p["force"], p["torque"], p["rolling"], self.key, self.delta0,
            self.spring, self.count, *planes, *cylinders, *meshes, mat, vel, omega, center,
            tables["k1_per_radius"], tables["inv_e2"], tables["kt_factor"], tables["damping"],
            tables["mu_s"], tables["mu_r"], tables["cohesion"], dt, options.cohesion_code,
            options.normal_dashpot, options.limits_use_net_force, out,
        )  # fmt: skip
        if worst > self.capacity:
            raise CapacityError(
                f"geometry contact capacity {self.capacity} per particle exceeded: a particle "
                f"touched {int(worst)} geometry features at once; raise geometry_capacity"
            )
        self.last = out.sum(axis=0)
        return self.last

    def arrays(self) -> dict[str, np.ndarray]:
        """History arrays by name (for checkpoints)."""
        return {
            "geo_key": self.key,
            "geo_delta0": self.delta0,
            "geo_spring": self.spring,
            "geo_count": self.count,
            "geo_last": self.last,
        }

    def load_arrays(self, arrays) -> None:
        """Restore what :meth:`arrays` returned."""
        self.key = np.ascontiguousarray(arrays["geo_key"])
        self.delta0 = np.ascontiguousarray(arrays["geo_delta0"])
        self.spring = np.ascontiguousarray(arrays["geo_spring"])
        self.count = np.ascontiguousarray(arrays["geo_count"])
        self.last = np.ascontiguousarray(arrays["geo_last"])


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    length = np.linalg.norm(v)
    if length == 0.0:
        raise InputError("axis", v.tolist(), "a non-zero vector")
    return v / length
