"""The CUDA backend's simulation loop: :class:`CudaSimulation`, the interface of
:class:`soilbin.engine.simulation.Simulation` with the particles on the device.

Memory layout: every per-particle array of the CPU engine (position, velocity,
angular_velocity, radius, mass, inertia, material, ids, force, torque, rolling, x_build) lives
on the device, float64 struct-of-arrays in the CPU's shapes ((N, 3) or (N,)), in the same
cell-sorted order. Reordering gathers into a second buffer and swaps. The half neighbour list
and its history, the lower (transposed) list, and the geometry history slots live on the
device too (:mod:`soilbin.engine.cuda.neighbors`, :mod:`soilbin.engine.cuda.geometry`).

A step is the CPU's: kick–drift (with the previous step's deferred closing half kick), rebuild
if some particle moved more than half the skin, particle–particle forces, geometry forces, and
the closing half kick deferred until something looks at the particles. What crosses to the host
each step is one small array of per-block partial results (the largest displacement, which
decides the rebuild exactly as on the CPU; the contact counts; the geometry slot use), and what
goes to the device is one packed array of geometry placement (a few numbers per geometry).
Per-geometry force sums are recorded on the device and copied in batches, when
:attr:`CudaSimulation.forces` is read, or every
:data:`~soilbin.engine.cuda.geometry.RECORD_ROWS` records.

:attr:`CudaSimulation.state` is the CPU's read-only :class:`~soilbin.engine.state.StateView`
over host copies made when an array is first read after a change (and reused until the next
step): reading ``sim.state.position`` costs one copy, not reading costs nothing.
:meth:`CudaSimulation.set_velocity` is the way to change velocities, as on the CPU.

Far-field freezing (:meth:`CudaSimulation.freeze`) runs on the device with the CPU's rules
(:mod:`soilbin.engine.cuda.freezing`): frozen particles are not integrated, pairs of two
frozen particles are skipped with their history kept, the geometry skips frozen particles,
and the wake checks run every ``check_interval`` steps. The background drag
(:attr:`CudaSimulation.drag`) is the CPU's factor per half kick.

Capacities: the neighbour rows grow without limit (the list is counted, then filled); the
geometry contact slots grow up to 16 per particle (see :mod:`soilbin.engine.cuda.geometry`),
which costs one small device-to-host copy per step after the geometry kernel.

Determinism and agreement with the CPU: no floating-point atomics anywhere; each particle sums
its own contacts in a fixed order, the pair law is evaluated once per pair orientation and both
particles use the same result. For a system small enough for the CPU's pair pass to run as one
chunk, the contributions to each particle are added in the CPU's order; what still differs is
rounding inside expressions (the device contracts a·b + c into fused multiply–adds, the CPU
kernels contract differently), about 1e-16 relative per operation, which a dense granular bed
then amplifies like any other rounding difference (see ``benchmarks/RESULTS.md``).
"""

from __future__ import annotations

import os
import time as _time

import numpy as np
from numba import cuda

from soilbin.engine.cuda import freezing as _freezing
from soilbin.engine.cuda import geometry as _geometry
from soilbin.engine.cuda import geometry_kernels as gk
from soilbin.engine.cuda.geometry import DeviceGeometryContacts
from soilbin.engine.cuda.integrate import half_kick, kick_drift
from soilbin.engine.cuda.neighbors import DeviceNeighborList
from soilbin.engine.cuda.pairs import pair_forces, pair_parameters
from soilbin.engine.cuda.runtime import MAX_BLOCKS, Pool, cuda_status, launch
from soilbin.engine.cuda.scan import copy2, exclusive_scan, fill, take
from soilbin.engine.diagnostics import contact_statistics
from soilbin.engine.freezing import Freezing
from soilbin.engine.simulation import GeometryForceSeries, SimulationBase
from soilbin.engine.state import Particles
from soilbin.errors import InputError

_STATE_KEYS = ("position", "velocity", "angular_velocity", "radius", "mass", "inertia",
               "material", "ids", "active", "resting")  # fmt: skip
_SCRATCH_KEYS = ("force", "torque", "rolling", "x_build")
_PARTICLE_KEYS = _STATE_KEYS + _SCRATCH_KEYS
_GEOMETRY_TABLES = ("k1_per_radius", "inv_e2", "kt_factor", "damping", "mu_s", "mu_r",
                    "cohesion", "g_star")  # fmt: skip
_DTYPES = {"material": np.int32, "ids": np.int64, "active": np.bool_, "resting": np.int32}


class HostView:
    """The arrays behind :attr:`CudaSimulation.state`: host copies of the device particle
    arrays, made on first access after a change and reused until the simulation next changes
    them."""

    def __init__(self, sim):
        self._sim = sim
        self._cache: dict = {}
        self._version = -1

    def __getitem__(self, key: str) -> np.ndarray:
        sim = self._sim
        if self._version != sim._version:
            self._cache.clear()
            self._version = sim._version
        if key not in self._cache:
            self._cache[key] = sim.d[key].copy_to_host()
        return self._cache[key]

    def __contains__(self, key) -> bool:
        return key in self._sim.d

    def __iter__(self):
        return iter(self._sim.d)

    def __len__(self) -> int:
        return len(self._sim.d)

    def keys(self):
        """The array names."""
        return self._sim.d.keys()

    def items(self):
        """(name, host copy) pairs."""
        return [(k, self[k]) for k in self._sim.d]

    def get(self, key, default=None):
        """``self[key]`` if the array exists, else *default*."""
        return self[key] if key in self._sim.d else default


class CudaSimulation(SimulationBase):
    """A DEM simulation of spheres and geometry on an NVIDIA GPU (numba-cuda).

    Takes the parameters of :class:`soilbin.engine.simulation.Simulation` and offers its
    public interface (``state``, ``particles``, ``set_velocity``, ``contact_statistics``,
    ``n``, ``time``, ``dt``, ``steps``, ``drag``, ``contact_count``, ``forces``,
    ``geometry.last``, ``geometry.index``, ``freeze``, ``unfreeze``, ``active_count``,
    ``freezing``, ``run``, ``run_until``, ``step``, ``synchronize``, ``add_recorder``,
    ``add_event``, ``delete_particles``, ``delete_above``, ``state_arrays``, ``state_meta``,
    ``load_state``, ``kinetic_energy``, ``timings``), so the experiments run on it unchanged.
    Checkpoints have the CPU's layout: either backend resumes the other's.

    Parameters
    ----------
    particles, materials, geometries, gravity, dt, options, skin, neighbor_capacity, domain,
    steps_per_contact_period
        As for :class:`~soilbin.engine.simulation.Simulation` (the neighbour rows grow when
        ``neighbor_capacity`` is unset).
    threads : int, optional
        CPU threads for the host-side work (triangle grid), default all cores.
    geometry_capacity : int, optional
        A fixed number of geometry contact slots per particle, at most 16 on this backend;
        unset (the default), the slots grow as on the CPU, up to 16.

    Attributes
    ----------
    drag : float
        Background viscous drag γ, 1/s, as on the CPU (preparations only).
    """

    backend = "cuda"

    def _check_backend(self) -> None:
        ok, what = cuda_status()
        if not ok:
            raise InputError("run.backend", "cuda", f"'cpu' on this machine ({what})")
        self.device_name = what

    def _geometry_contacts(self, geometries, geometry_capacity, skin):
        self.pool = Pool()
        return DeviceGeometryContacts(self.pool, geometries, geometry_capacity, skin,
                                      self.options.history_width)  # fmt: skip

    def _neighbor_list(self, neighbor_capacity, skin):
        return DeviceNeighborList(self.pool, neighbor_capacity, skin, self.options.history_width)

    def _set_up_backend(self, n_materials: int) -> None:
        self._n_mat = n_materials
        self._params = cuda.to_device(pair_parameters(self.tables))
        self._geo_tables = cuda.to_device(np.ascontiguousarray(
            np.stack([self.tables[k] for k in _GEOMETRY_TABLES])))  # fmt: skip
        self._status = cuda.to_device(np.zeros((3, MAX_BLOCKS)))
        self._status_host = cuda.pinned_array((3, MAX_BLOCKS))
        self.geometry.status_row = self._status[2]
        self._blocks = {"kick": 0, "pairs": 0}
        self._counted_step = -1
        self._contact_count = 0
        self.sync_stages = os.environ.get("SOILBIN_CUDA_SYNC_STAGES") == "1"
        self._series = GeometryForceSeries([g.name for g in self.geometry.geometries])
        self._pending: list[int] = []  # record rows on the device not yet in the series
        self._version = 0
        self._gen: dict[str, int] = {}
        self.d: dict = {}
        self._p = HostView(self)
        self.r_max = 0.0

    def _first_forces(self) -> None:
        self._compute_forces(-1)

    # ----------------------------------------------------------------- arrays
    def _buffer(self, key: str, shape, dtype, spare: bool = False):
        gen = self._gen.get(key, 0) ^ (1 if spare else 0)
        return self.pool.get(f"p.{key}.{gen}", shape, dtype)

    def _put(self, key: str, host: np.ndarray) -> None:
        host = np.ascontiguousarray(host, _DTYPES.get(key, np.float64))
        dev = self._buffer(key, host.shape, host.dtype)
        if host.size:
            dev.copy_to_device(host)
        self.d[key] = dev

    def _gather(self, keys, index) -> None:
        """Reorder (or select) the device arrays *keys* by *index* (device int64)."""
        for k in keys:
            src = self.d[k]
            gen = self._gen.get(k, 0) ^ 1
            self.d[k] = take(self.pool, f"p.{k}.{gen}", src, index)
            self._gen[k] = gen

    def _zero_scratch(self, n: int) -> None:
        for k, shape in (("force", (n, 3)), ("torque", (n, 3)), ("rolling", (n,))):
            dev = self._buffer(k, shape, np.float64)
            launch(fill, dev.size, dev.reshape(dev.size), 0.0)
            self.d[k] = dev

    def _changed(self) -> None:
        self._version += 1

    # ----------------------------------------------------------------- particles
    def _load_particles(self, particles: Particles, source=None) -> None:
        n = len(particles)
        for k, v in particles.arrays().items():
            self._put(k, v)
        self._put("active", np.ones(n, np.bool_))
        self._put("resting", np.zeros(n, np.int32))  # consecutive freezing checks at rest
        self._zero_scratch(n)
        if source is None:
            self.geometry.resize(n)
            source = np.full(n, -1, np.int64)
        self._rebuild(self._device_index(source), n)

    def _device_index(self, index: np.ndarray):
        index = np.ascontiguousarray(index, np.int64)
        return cuda.to_device(index if len(index) else np.zeros(0, np.int64))

    def contact_statistics(self) -> tuple[np.ndarray, np.ndarray]:
        """Each particle's deepest overlap δ/min(R_i, R_j) and its number of particle
        contacts, in the engine's order (:func:`soilbin.engine.diagnostics.contact_statistics`
        on host copies of the positions and the half list)."""
        self.synchronize()
        nl = self.neighbors
        nbr = nl.nbr.copy_to_host() if nl.entries else np.zeros(0, np.int32)
        return contact_statistics(self._p["position"], self._p["radius"],
                                  nl.start.copy_to_host(), nbr)  # fmt: skip

    def set_velocity(self, velocity, mask=None) -> None:
        """Set the velocity (m/s, (3,) or (N, 3)) of the particles selected by *mask* (all by
        default), e.g. to kick or shear a bed in a test; frozen particles stay at rest."""
        select, target = self._selected_velocity(velocity, mask)
        v = self._p["velocity"].copy()
        v[select] = target[select]
        if v.size:
            self.d["velocity"].copy_to_device(v)
        self._changed()

    @property
    def particles(self) -> Particles:
        """The particles now (host copies, in the engine's order)."""
        self.synchronize()
        return Particles.from_arrays({k: self._p[k] for k in _STATE_KEYS})

    @property
    def n(self) -> int:
        """Number of particles."""
        return int(self.d["radius"].shape[0])

    @property
    def contact_count(self) -> int:
        """Particle pairs in contact at the last force computation (pairs of two frozen
        particles are not computed, nor counted, as on the CPU)."""
        if self._counted_step != self.steps:
            self._read_status()
            self._contact_count = self._counts()
            self._counted_step = self.steps
        return self._contact_count

    @property
    def forces(self) -> GeometryForceSeries:
        """Per-geometry force, torque, contact count and reference position each
        ``forces.every`` steps (the records still on the device are copied first)."""
        self._flush_records()
        return self._series

    def _flush_records(self) -> None:
        if self._pending:
            rows = self.geometry.record[: len(self._pending)].copy_to_host()
            g = len(self.geometry.geometries)
            self._series.values.extend(rows[k, :g].copy() for k in range(len(rows)))
            self._pending = []

    def delete_particles(self, mask: np.ndarray) -> int:
        """Remove the particles where *mask* is True; return how many were removed (forces
        recomputed, contact history left as this step made it, as on the CPU)."""
        keep = self._kept_rows(mask)
        removed = self.n - len(keep)
        if removed == 0:
            return 0
        index = self._device_index(keep)
        self._gather(_STATE_KEYS, index)
        self.geometry.reorder(index, len(keep))
        self._zero_scratch(len(keep))
        self._rebuild(index, len(keep))
        saved = self._save_geometry_history()
        self._compute_forces(-1)
        self.neighbors.swap_history()  # back to the history before this recomputation
        self._restore_geometry_history(saved)
        self._changed()
        return removed

    def _save_geometry_history(self):
        g = self.geometry
        return [take(self.pool, f"saved.{name}", arr, self._identity(g.n))
                for name, arr in (("key", g.key), ("d0", g.delta0), ("xi", g.spring),
                                  ("count", g.count))]  # fmt: skip

    def _restore_geometry_history(self, saved) -> None:
        g = self.geometry
        if saved[0].shape[1:] != g.key.shape[1:]:  # the recomputation widened the slots
            saved = [_geometry._as3(a) for a in saved[:3]] + [saved[3]]
            for k, (name, attr) in enumerate((("key", "key"), ("d0", "delta0"),
                                              ("xi", "spring"))):  # fmt: skip
                wide = self.pool.get(f"saved.{name}.wide", getattr(g, attr).shape,
                                     getattr(g, attr).dtype)  # fmt: skip
                launch(gk.widen_slots, g.n, saved[k], _geometry._as3(wide))
                saved[k] = wide
        for dst, src in zip((g.key, g.delta0, g.spring, g.count), saved, strict=True):
            if dst.size:
                flat_dst = dst.reshape(dst.shape[0], -1) if dst.ndim > 1 else dst.reshape(-1, 1)
                flat_src = src.reshape(src.shape[0], -1) if src.ndim > 1 else src.reshape(-1, 1)
                launch(copy2, dst.shape[0], flat_src, flat_dst)
        g.invalidate()

    def _identity(self, n: int):
        return self._device_index(np.arange(n, dtype=np.int64))

    def delete_above(self, z: float) -> int:
        """Remove particles whose centre lies above height *z* (m)."""
        self.synchronize()
        return self.delete_particles(self._p["position"][:, 2] > z)

    def _rebuild(self, source, n: int, keep_forces: bool = True) -> None:
        """Sort by cell and rebuild the list (device), reordering the particle state; the force
        accumulators follow unless *keep_forces* is False."""
        t0 = _time.perf_counter()
        pool = self.pool
        if self.domain is not None and n:
            n, source = self._drop_outside(source, n, keep_forces)
        if n:
            order, grid = self.neighbors.cell_order(self.d["position"], self.d["radius"], n)
            self._gather(_PARTICLE_KEYS[:-1] if keep_forces else _STATE_KEYS, order)
            self.geometry.reorder(order, n)
            src = take(pool, "rebuild.source", source, order)
            self.r_max = self.neighbors.r_max
            self.neighbors.build(self.d["position"], self.d["radius"], src, n, grid)
        else:
            self.neighbors.load(np.zeros(1, np.int64), np.zeros(0, np.int32), np.zeros(0),
                                np.zeros((0, self.options.history_width)))  # fmt: skip
        if self.d["force"].shape[0] != n:
            self._zero_scratch(n)
        xb = self._buffer("x_build", (n, 3), np.float64)
        launch(copy2, n, self.d["position"], xb)
        self.d["x_build"] = xb
        self.geometry.invalidate()
        self._changed()
        self._stage("neighbors", t0)

    def _drop_outside(self, source, n: int, keep_forces: bool):
        lo, hi = self.domain
        mask = self.pool.get("domain.mask", n, np.int64)
        launch(_inside, n, self.d["position"], lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], mask)
        at = exclusive_scan(self.pool, mask, n, "domain.at")
        kept = int(at[n : n + 1].copy_to_host()[0])
        if kept == n:
            return n, source
        keep = self.pool.get("domain.keep", kept, np.int64)
        scratch = self.pool.get("domain.scratch", n, np.int64)
        launch(gk.compact, n, mask, at, keep, scratch)
        self.lost_particles += n - kept
        self._gather(_PARTICLE_KEYS if keep_forces else _STATE_KEYS, keep)
        self.geometry.reorder(keep, kept)
        source = take(self.pool, "domain.source", source, keep)
        return kept, source

    # ----------------------------------------------------------------- stepping
    def _stage(self, name: str, t0: float) -> None:
        if self.sync_stages:
            cuda.synchronize()
        self.timings[name] += _time.perf_counter() - t0

    def _compute_forces(self, record_row: int) -> None:
        t0 = _time.perf_counter()
        n = self.n
        self._blocks["pairs"] = pair_forces(self.d, self.neighbors, self._params, self._n_mat,
                                            self.dt, self.options, self._status[1])  # fmt: skip
        self._stage("pairs", t0)
        t1 = _time.perf_counter()
        self.geometry.add_forces(self.d, n, self.r_max, self.time, self.dt, self._geo_tables,
                                 self.options, record_row)  # fmt: skip
        self._stage("geometry", t1)
        self._changed()

    def _read_status(self) -> None:
        self._status.copy_to_host(self._status_host)

    def _counts(self) -> int:
        return round(float(self._status_host[1, : self._blocks["pairs"]].sum()))

    def _half_kick(self) -> None:
        d, g = self.d, self.gravity
        launch(half_kick, self.n, d["velocity"], d["angular_velocity"], d["force"], d["torque"],
               d["rolling"], d["mass"], d["inertia"], g[0], g[1], g[2], 0.5 * self.dt,
               self._damping(), d["active"], self.options.rolling_limiter)  # fmt: skip
        self._changed()

    def _advance(self) -> None:
        d = self.d
        t0 = _time.perf_counter()
        g = self.gravity
        n = self.n
        moved2 = 0.0
        if n:
            blocks = launch(kick_drift, n, d["position"], d["velocity"], d["angular_velocity"],
                            d["force"], d["torque"], d["rolling"], d["mass"], d["inertia"], g[0],
                            g[1], g[2], self.dt, d["x_build"], 2 if self._kick_pending else 1,
                            self._damping(), d["active"], self.options.rolling_limiter,
                            self._status[0])  # fmt: skip
            self._read_status()  # waits for the device: this step's kick, the last step's rest
            self._contact_count, self._counted_step = self._counts(), self.steps
            moved2 = float(self._status_host[0, :blocks].max())
        self._kick_pending = False
        self._changed()
        self._stage("integrate", t0)
        if self._count_step(moved2):
            self._rebuild_in_place(keep_forces=False)
        series = self._series
        row = -1
        if self.steps % series.every == 0:
            if len(self._pending) >= _geometry.RECORD_ROWS:
                self._flush_records()
            row = len(self._pending)
            self._pending.append(self.steps)
            series.time.append(self.time)
            series.positions.append(self._reference_points())
        self._compute_forces(row)
        self._kick_pending = True
        self._wake_and_record()

    def _rebuild_in_place(self, keep_forces: bool = True) -> None:
        """Build the list again over the particles as they are (each its own source)."""
        self._rebuild(self._identity(self.n), self.n, keep_forces)

    # ----------------------------------------------------------------- freezing
    def freeze(self, settings: Freezing) -> int:
        """Freeze every particle farther than ``settings.wake_distance`` from the watched
        geometries (see :mod:`soilbin.engine.freezing`); return how many were frozen."""
        self.synchronize()
        self.freezing = settings
        before = self.active_count
        d = self.d
        launch(_freezing.freeze_outside, self.n, d["position"], d["radius"], self._boxes(),
               d["active"], d["velocity"], d["angular_velocity"])  # fmt: skip
        launch(fill, self.n, d["resting"], 0)
        self._changed()
        return before - self.active_count

    def unfreeze(self) -> None:
        """Wake every particle and stop freezing."""
        self.freezing = None
        launch(fill, self.n, self.d["active"], True)
        self._changed()

    @property
    def active_count(self) -> int:
        """Particles that move (all of them unless some are frozen)."""
        return int(np.count_nonzero(self._p["active"])) if self.n else 0

    def _boxes(self):
        """The watched boxes as a device array (B, 6): lo, hi."""
        boxes = self._watched_boxes()
        host = np.array([np.concatenate([lo, hi]) for lo, hi in boxes], float).reshape(-1, 6)
        return cuda.to_device(host if len(host) else np.zeros((0, 6)))

    def _wake(self) -> None:
        """The CPU's wake check (and, with ``sleep_speed``, the check that freezes soil come to
        rest again), as kernels."""
        d, nl, settings = self.d, self.neighbors, self.freezing
        n = self.n
        if not n:
            return
        near = self.pool.get("freezing.near", n, np.bool_)
        launch(_freezing.wake_inside, n, d["position"], d["radius"], self._boxes(), d["active"],
               near)  # fmt: skip
        launch(_freezing.wake_touched, n, d["position"], d["velocity"], d["radius"], nl.start,
               nl.nbr, d["active"], settings.wake_speed**2)  # fmt: skip
        if settings.sleep_speed is not None:
            checks = max(1, round(settings.sleep_time / (settings.check_interval * self.dt)))
            launch(_freezing.fall_asleep, n, d["velocity"], d["angular_velocity"], d["radius"],
                   d["active"], near, d["resting"], settings.sleep_speed**2, checks)  # fmt: skip
        self._changed()

    # ----------------------------------------------------------------- state
    def state_arrays(self) -> dict[str, np.ndarray]:
        """Everything a restart needs, by name, as host arrays in the CPU's layout."""
        self.synchronize()
        out = {k: self._p[k].copy() for k in _PARTICLE_KEYS}
        out.update(self.neighbors.arrays())
        out.update(self.geometry.arrays())
        return out

    def load_state(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        """Restore a state saved with :meth:`state_arrays` (on either backend) into a
        simulation built with the same scene; the continued run reproduces the original.

        As on the CPU: the scene may add geometry (the history of the geometries both scenes
        share is kept, by their order); the state's skin is kept unless this simulation was
        given one, and then a list built with another skin is rebuilt at once (its history
        carried). The arrays given are copied to the device, never changed."""
        for k in _PARTICLE_KEYS:
            if k in ("active", "resting") and k not in arrays:
                fresh = np.ones if k == "active" else np.zeros
                self._put(k, fresh(len(arrays["radius"]), _DTYPES[k]))
                continue
            self._put(k, arrays[k])
        n = self.n
        self.neighbors.load(arrays["nbr_start"], arrays["nbr"], arrays["nbr_delta0"],
                            arrays["nbr_spring"])  # fmt: skip
        self.geometry.load_arrays(arrays, n)
        self.r_max = float(np.max(arrays["radius"])) if n else 0.0
        self._restore_meta(meta)
        self._counted_step = -1
        self._pending = []
        self._changed()
        self._restore_skin(meta)


@cuda.jit
def _inside(x, lo0, lo1, lo2, hi0, hi1, hi2, mask):
    # 1 where a particle lies inside the domain box (bounds included), as the CPU's check
    for i in range(cuda.grid(1), x.shape[0], cuda.gridsize(1)):
        inside = (lo0 <= x[i, 0] <= hi0) and (lo1 <= x[i, 1] <= hi1) and (lo2 <= x[i, 2] <= hi2)
        mask[i] = 1 if inside else 0
