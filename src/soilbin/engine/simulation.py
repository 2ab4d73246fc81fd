"""The simulation loop: ``step = neighbours → forces → geometry → integrate``, with time-series
recorders, snapshot callbacks, timed events, particle deletion and checkpoint state.

A step is velocity Verlet: half kick with F(t) and drift (one pass over the particles), move
the geometry, rebuild the list if some particle moved more than half the skin, compute
F(t + Δt), half kick. Inside :meth:`Simulation.run` the closing half kick is deferred into the
next step's pass (same arithmetic, one pass over the particles fewer) and applied before
anything looks at the particles: recorders, events, run conditions, the end of the run, and
:attr:`Simulation.particles`.
"""

from __future__ import annotations

import contextlib
import functools
import math
import sys
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import numba
import numpy as np

from soilbin.engine.contacts import live_rows, pair_forces
from soilbin.engine.diagnostics import contact_statistics
from soilbin.engine.freezing import Freezing, fall_asleep, inside_boxes, wake_touched
from soilbin.engine.geometry_contacts import GeometryContacts
from soilbin.engine.integrate import half_kick, kick_drift
from soilbin.engine.neighbors import NeighborList
from soilbin.engine.options import ContactOptions
from soilbin.engine.state import Particles, StateView, take_rows
from soilbin.engine.timestep import choose_time_step
from soilbin.engine.walls import Cylinder, TriangleMesh
from soilbin.errors import InputError
from soilbin.materials import MaterialTable

_STATE_KEYS = ("position", "velocity", "angular_velocity", "radius", "mass", "inertia",
               "material", "ids", "active", "resting")  # fmt: skip
_SCRATCH_KEYS = ("force", "torque", "rolling", "x_build")  # recomputed after every rebuild
_PARTICLE_KEYS = _STATE_KEYS + _SCRATCH_KEYS


@dataclass
class GeometryForceSeries:
    """Force (N), torque about the reference point (N·m), contact count and reference
    position (m) of each geometry, sampled every ``every`` steps."""

    names: list[str]
    every: int = 1
    time: list = field(default_factory=list)
    values: list = field(default_factory=list)
    positions: list = field(default_factory=list)

    def as_arrays(self) -> dict[str, np.ndarray]:
        """``time`` (T,), and per geometry ``<name>`` (T, 7) and ``<name>.position`` (T, 3)."""
        vals = np.array(self.values).reshape(-1, len(self.names), 7)
        pos = np.array(self.positions).reshape(-1, len(self.names), 3)
        out = {"time": np.array(self.time)}
        for k, name in enumerate(self.names):
            out[name] = vals[:, k, :]
            out[f"{name}.position"] = pos[:, k, :]
        return out


@contextlib.contextmanager
def numba_threads(threads: int):
    """Within the block, Numba's parallel kernels called from this thread use *threads*
    threads; the count before is restored after it (Numba's count is per calling thread).

    Examples
    --------
    >>> before = numba.get_num_threads()
    >>> with numba_threads(1):
    ...     numba.get_num_threads()
    1
    >>> numba.get_num_threads() == before
    True
    """
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        yield
    finally:
        numba.set_num_threads(before)


def on_own_threads(method):
    """Decorate a :class:`SimulationBase` method that runs kernels: it runs them on the
    simulation's own thread count (:func:`numba_threads`), whatever other simulations in the
    process use."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with numba_threads(self.threads):
            return method(self, *args, **kwargs)

    return wrapper


class SimulationBase:
    """What the CPU engine (:class:`Simulation`) and the CUDA one
    (:class:`soilbin.engine.cuda.simulation.CudaSimulation`) share: the checks of their
    parameters, the step's bookkeeping, the run loop with its recorders, events and conditions,
    the watched boxes of freezing and the checkpoint's scalars. The parameters are
    :class:`Simulation`'s; each backend builds its own geometry contacts, neighbour list, state
    and forces through the hooks ``_check_backend``, ``_geometry_contacts``,
    ``_neighbor_list``, ``_set_up_backend``, ``_load_particles`` and ``_first_forces``."""

    def __init__(
        self,
        particles: Particles,
        materials: MaterialTable,
        geometries=(),
        gravity=(0.0, 0.0, -9.81),
        dt: float | None = None,
        options: ContactOptions | None = None,
        threads: int | None = None,
        skin: float | None = None,
        neighbor_capacity: int | None = None,
        geometry_capacity: int | None = None,
        domain=None,
        steps_per_contact_period: float = 20.0,
    ):
        self._check_backend()
        self.materials = materials
        self.options = options or ContactOptions()
        self.tables = materials.pair_arrays()
        self.gravity = np.asarray(gravity, float)
        self.threads = int(numba.config.NUMBA_NUM_THREADS if threads is None else threads)
        if not 1 <= self.threads <= numba.config.NUMBA_NUM_THREADS:
            raise InputError("threads", threads, f"1..{numba.config.NUMBA_NUM_THREADS}")
        n_mat = len(materials.materials)
        if len(particles) and (particles.material.min() < 0 or particles.material.max() >= n_mat):
            raise InputError("particles.material", int(particles.material.max()), f"< {n_mat}")
        self._skin_given = skin is not None
        if skin is None:
            skin = 0.3 * float(np.mean(particles.radius)) if len(particles) else 0.0
        self.geometry = self._geometry_contacts(geometries, geometry_capacity, skin)
        self.geometry.set_materials([self._material_index(g, materials)
                                     for g in self.geometry.geometries])  # fmt: skip
        self.domain = None
        if domain is not None:
            lo, hi = (np.asarray(d, float) for d in domain)
            self.domain = (lo, hi)
            outside = ~np.all((particles.position >= lo) & (particles.position <= hi), axis=1)
            if outside.any():
                raise InputError(
                    "particles.position", f"{int(outside.sum())} particles outside the domain",
                    f"inside {lo.tolist()}..{hi.tolist()}",
                )  # fmt: skip
        with numba_threads(self.threads):  # this simulation's count, not the process's
            self.time_step = choose_time_step(
                particles.radius, particles.mass, particles.material,
                list(self.geometry.material_index), materials, dt, steps_per_contact_period,
            )  # fmt: skip
            self.dt = self.time_step.dt
            self.neighbors = self._neighbor_list(neighbor_capacity, skin)
            self.time = 0.0
            self.steps = 0
            self.drag = 0.0  # background viscous drag, 1/s: preparation only (see integrate)
            self.freezing = None  # far-field freezing settings (see freeze)
            self.lost_particles = 0
            self.recorders: list[tuple[int, Callable]] = []
            self.events: list[tuple[float, Callable]] = []
            self.timings = {"neighbors": 0.0, "pairs": 0.0, "geometry": 0.0, "integrate": 0.0}
            self._kick_pending = False  # the last step's closing half kick is still to apply
            self._set_up_backend(n_mat)
            self._load_particles(particles)
            self._first_forces()

    def _check_backend(self) -> None:
        """Refuse to start where the backend cannot run (the CPU always can)."""

    @staticmethod
    def _material_index(geometry, materials: MaterialTable) -> int:
        """The material of *geometry* (a name in *materials*, or an index) as an index."""
        if isinstance(geometry.material, str):
            names = [m.name for m in materials.materials]
            if geometry.material not in names:
                raise InputError(f"geometry[{geometry.name}].material", geometry.material,
                                 f"one of {names}")  # fmt: skip
            return names.index(geometry.material)
        n_mat = len(materials.materials)
        if not 0 <= int(geometry.material) < n_mat:
            raise InputError(f"geometry[{geometry.name}].material", geometry.material,
                             f"a material name or 0..{n_mat - 1}")  # fmt: skip
        return int(geometry.material)

    @property
    def state(self) -> StateView:
        """The particles now, read-only, in the engine's order (:class:`StateView`, over host
        copies on the CUDA backend; valid until the next step)."""
        self.synchronize()
        return StateView(self._p)

    def _selected_velocity(self, velocity, mask):
        """For :meth:`set_velocity`: the moving particles *mask* selects (all by default) and
        the velocities (m/s) given, one row a particle."""
        self.synchronize()
        select = np.ones(self.n, bool) if mask is None else np.asarray(mask, bool)
        select &= self._p["active"]
        target = np.broadcast_to(np.asarray(velocity, float), (self.n, 3))
        return select, target

    @on_own_threads
    def synchronize(self) -> None:
        """Apply a deferred closing half kick, so velocities are those at :attr:`time`."""
        if self._kick_pending:
            t0 = _time.perf_counter()
            self._half_kick()
            self._kick_pending = False
            self._stage("integrate", t0)

    def _stage(self, name: str, t0: float) -> None:
        """Add the time since *t0* (s, :func:`time.perf_counter`) to stage *name*'s timing."""
        self.timings[name] += _time.perf_counter() - t0

    def _kept_rows(self, mask) -> np.ndarray:
        """For :meth:`delete_particles`: the rows kept when the particles where *mask* is True
        are removed."""
        mask = np.asarray(mask, bool)
        self.synchronize()
        return np.flatnonzero(~mask)

    def _damping(self) -> float:
        """Velocity factor per half kick of the background drag (1.0 without it)."""
        return math.exp(-0.5 * self.drag * self.dt) if self.drag > 0.0 else 1.0

    @on_own_threads
    def step(self) -> None:
        """Advance one time step."""
        self._advance()
        self.synchronize()

    def _count_step(self, moved2: float) -> bool:
        """Count a step whose largest squared displacement since the last list build was
        *moved2* (m²); returns whether the list must be built again."""
        self.time += self.dt
        self.steps += 1
        if not math.isfinite(moved2):
            raise FloatingPointError(
                f"particle positions became non-finite at step {self.steps} (t = {self.time} s): "
                "two particle centres coincide or the time step is far too large"
            )
        return moved2 > (0.5 * self.neighbors.skin) ** 2

    def _reference_points(self) -> np.ndarray:
        """The geometries' reference points now, (G, 3), m."""
        return np.array([g.reference_point(self.time) for g in self.geometry.geometries])

    def _wake_and_record(self) -> None:
        """The end of a step: the freezing check when due, then the recorders that are due."""
        if self.freezing is not None and self.steps % self.freezing.check_interval == 0:
            self._wake()
        for every, recorder in self.recorders:
            if self.steps % every == 0:
                self.synchronize()
                recorder(self)

    def _watched_boxes(self) -> list:
        boxes = []
        reach = self.freezing.wake_distance
        for name in self.freezing.watch:
            if name not in self.geometry.index:
                raise InputError("freezing.watch", name, f"one of {sorted(self.geometry.index)}")
            geometry = self.geometry.geometries[self.geometry.index[name]]
            if isinstance(geometry, TriangleMesh):
                corners = geometry.transform(geometry.vertices, self.time)
            elif isinstance(geometry, Cylinder):
                base = geometry.transform(np.array([geometry.base], float), self.time)[0]
                axis = np.asarray(geometry.axis, float) / np.linalg.norm(geometry.axis)
                top = base + geometry.length * axis
                corners = np.array([base - geometry.radius, base + geometry.radius,
                                    top - geometry.radius, top + geometry.radius])  # fmt: skip
            else:
                raise InputError("freezing.watch", name, "a triangle mesh or a cylinder")
            boxes.append((corners.min(axis=0) - reach, corners.max(axis=0) + reach))
        return boxes

    def add_recorder(self, callback: Callable, interval: float) -> None:
        """Call ``callback(sim)`` every *interval* seconds of simulated time."""
        self.recorders.append((max(1, round(interval / self.dt)), callback))

    def add_event(self, at_time: float, callback: Callable) -> None:
        """Call ``callback(sim)`` once, at the first step reaching *at_time* (s)."""
        self.events.append((float(at_time), callback))
        self.events.sort(key=lambda e: e[0])

    def _fire_events(self) -> None:
        while self.events and self.events[0][0] <= self.time + 0.5 * self.dt:
            self.synchronize()
            _, callback = self.events.pop(0)
            callback(self)

    def run(
        self,
        duration: float,
        progress: bool | None = None,
        label: str = "DEM",
        span: tuple[float, float] | None = None,
    ) -> None:
        """Advance *duration* seconds of simulated time.

        *span* = (done, total), in s, places this run in a longer stage run in parts (a pass
        in checkpoint segments): the progress then counts the stage's time, from *done* of
        *total*, and its time left is the stage's, at this part's rate.
        """
        if not duration >= 0.0:
            raise InputError("duration", duration, ">= 0")
        self.run_until(None, duration, progress=progress, label=label, span=span)

    @on_own_threads
    def run_until(
        self,
        condition: Callable | None,
        max_duration: float,
        check_interval: float | None = None,
        progress: bool | None = None,
        label: str = "DEM",
        span: tuple[float, float] | None = None,
    ) -> bool:
        """Step until ``condition(sim)`` is true (checked every *check_interval* s) or
        *max_duration* s have passed; return whether the condition was met (a *condition* of
        None runs the whole duration; *span* as in :meth:`run`)."""
        n_steps = math.ceil(max_duration / self.dt - 1e-9)
        check = max(1, round((check_interval or self.dt) / self.dt))
        done, total = span if span is not None else (0.0, n_steps * self.dt)
        bar = _Progress(label, total, self, progress, done=done, open_ended=condition is not None)
        met = False
        with bar:
            for k in range(n_steps):
                self._fire_events()
                self._advance()
                if condition is not None and (k + 1) % check == 0:
                    self.synchronize()
                    if condition(self):
                        met = True
                        break
                if k % 50 == 0:
                    bar.update(k + 1)
            self.synchronize()
        return met

    def state_meta(self) -> dict:
        """Scalars a restart needs."""
        return {"time": self.time, "steps": self.steps, "dt": self.dt,
                "lost_particles": self.lost_particles, "skin": self.neighbors.skin}  # fmt: skip

    def _restore_meta(self, meta: dict) -> None:
        """The clock and the counters of a state saved with :meth:`state_meta`."""
        self.time = float(meta["time"])
        self.steps = int(meta["steps"])
        self.dt = float(meta["dt"])
        self.lost_particles = int(meta.get("lost_particles", 0))
        self._kick_pending = False

    def _restore_skin(self, meta: dict) -> None:
        """Keep the saved skin unless this simulation was given one; then rebuild a list built
        with another (its history carried)."""
        saved_skin = float(meta.get("skin", self.neighbors.skin))
        if not self._skin_given:
            self.neighbors.skin = self.geometry.skin = saved_skin
        elif saved_skin != self.neighbors.skin:
            self._rebuild_in_place()

    def kinetic_energy(self) -> float:
        """Kinetic energy of all particles, J."""
        return self.particles.kinetic_energy()


class Simulation(SimulationBase):
    """A DEM simulation of spheres and geometry.

    Parameters
    ----------
    particles : Particles
    materials : MaterialTable
    geometries : list, optional
        :class:`~soilbin.engine.walls.Plane`, ``Cylinder`` and ``TriangleMesh`` objects.
    gravity : sequence of 3 floats
        m/s².
    dt : float, optional
        Time step, s; default from :func:`~soilbin.engine.timestep.choose_time_step`, and a
        requested value above the stable limit is refused.
    options : ContactOptions, optional
    threads : int, optional
        Worker threads (default: all cores).
    skin : float, optional
        Verlet skin, m (default 0.15 × the mean diameter: the fastest setting of
        ``soilbin bench engine``, see benchmarks/RESULTS.md).
    neighbor_capacity, geometry_capacity : int, optional
        Fixed limits on neighbours and on geometry contacts per particle, whose overflow raises
        a :class:`~soilbin.errors.CapacityError`; unset (the default), both grow as needed.
    domain : (lo, hi), optional
        Box (m); particles must start inside, and are removed when they leave it.
    steps_per_contact_period : float
        Default Δt = T_c / this (see :mod:`soilbin.engine.timestep`).

    Attributes
    ----------
    drag : float
        Background viscous drag γ, 1/s (0 by default): each half kick multiplies velocities
        and spins by exp(−γ Δt/2). For preparations only (laying a loose fill down gently).

    Examples
    --------
    >>> from soilbin.materials import paper_loam
    >>> from soilbin.engine.walls import box_walls
    >>> p = Particles.from_spheres([[0.05, 0.05, 0.0045]], 0.004, 2000.0)
    >>> sim = Simulation(p, paper_loam(), box_walls((0, 0, 0), (0.1, 0.1, 0.1), 1), threads=1)
    >>> sim.run(0.01, progress=False)
    >>> round(float(sim.particles.position[0, 2]), 4) < 0.0045
    True
    """

    def _geometry_contacts(self, geometries, geometry_capacity, skin):
        return GeometryContacts(geometries, geometry_capacity, skin,
                                history_width=self.options.history_width)  # fmt: skip

    def _neighbor_list(self, neighbor_capacity, skin):
        return NeighborList(neighbor_capacity, skin, self.options.history_width)

    def _set_up_backend(self, n_materials: int) -> None:
        self._frozen_version = 0  # changes whenever particles freeze or wake
        self.contact_count = 0
        self.forces = GeometryForceSeries([g.name for g in self.geometry.geometries])

    def _first_forces(self) -> None:
        self._compute_forces()

    # ----------------------------------------------------------------- particles
    def _load_particles(self, particles: Particles, source=None) -> None:
        n = len(particles)
        p = {k: np.ascontiguousarray(v) for k, v in particles.arrays().items()}
        p["active"] = np.ones(n, np.bool_)
        p["resting"] = np.zeros(n, np.int32)  # consecutive freezing checks found at rest
        p["force"] = np.zeros((n, 3))
        p["torque"] = np.zeros((n, 3))
        p["rolling"] = np.zeros(n)
        self._p = p
        if source is None:
            self.geometry.resize(n)
            source = np.full(n, -1, np.int64)
        self._rebuild(source)

    @on_own_threads
    def contact_statistics(self) -> tuple[np.ndarray, np.ndarray]:
        """Each particle's deepest overlap δ/min(R_i, R_j) and its number of particle
        contacts, in the engine's order (:func:`soilbin.engine.diagnostics.contact_statistics`).
        """
        self.synchronize()
        return contact_statistics(self._p["position"], self._p["radius"], self.neighbors.start,
                                  self.neighbors.nbr)  # fmt: skip

    def set_velocity(self, velocity, mask=None) -> None:
        """Set the velocity (m/s, (3,) or (N, 3)) of the particles selected by *mask* (all by
        default), e.g. to kick or shear a bed in a test; frozen particles stay at rest."""
        select, target = self._selected_velocity(velocity, mask)
        self._p["velocity"][select] = target[select]

    @property
    def particles(self) -> Particles:
        """The particles now (views of the engine's arrays, in the engine's order, valid until
        the next step)."""
        self.synchronize()
        return Particles.from_arrays(self._p)

    @property
    def n(self) -> int:
        """Number of particles."""
        return len(self._p["radius"])

    @on_own_threads
    def delete_particles(self, mask: np.ndarray) -> int:
        """Remove the particles where *mask* is True; return how many were removed.

        The forces are recomputed without the removed particles; the contact history is
        left as this step made it (recomputing would otherwise advance the springs twice)."""
        keep = self._kept_rows(mask)
        removed = self.n - len(keep)
        if removed == 0:
            return 0
        for k in _STATE_KEYS:
            self._p[k] = take_rows(self._p[k], keep)
        self.geometry.reorder(keep)
        self._rebuild(keep.astype(np.int64))
        nl = self.neighbors
        pair_history = (nl.delta0.copy(), nl.spring.copy())
        geometry_history = self.geometry.arrays()
        self._compute_forces_after_change()
        nl.delta0[:], nl.spring[:] = pair_history
        geometry_history["geo_last"] = self.geometry.last  # the recomputed geometry forces
        self.geometry.load_arrays(geometry_history)
        return removed

    def delete_above(self, z: float) -> int:
        """Remove particles whose centre lies above height *z* (m)."""
        return self.delete_particles(self._p["position"][:, 2] > z)

    def _rebuild(self, source, keep_forces: bool = True) -> None:
        """Rebuild the list and reorder the particle state; the force accumulators follow
        unless *keep_forces* is False (inside a step they are about to be recomputed)."""
        t0 = _time.perf_counter()
        if self.domain is not None and self.n:
            lo, hi = self.domain
            inside = np.all((self._p["position"] >= lo) & (self._p["position"] <= hi), axis=1)
            if not inside.all():
                keep = np.flatnonzero(inside)
                self.lost_particles += self.n - len(keep)
                for k in _PARTICLE_KEYS if keep_forces else _STATE_KEYS:
                    self._p[k] = take_rows(self._p[k], keep)
                self.geometry.reorder(keep)
                source = np.asarray(source)[keep]
        if self.n:
            p = self._p
            order = self.neighbors.rebuild(p["position"], p["radius"], np.asarray(source))
            for k in _PARTICLE_KEYS[:-1] if keep_forces else _STATE_KEYS:
                self._p[k] = take_rows(self._p[k], order)
            self.geometry.reorder(order)
        n = self.n
        if len(self._p.get("force", ())) != n:
            self._p["force"] = np.zeros((n, 3))
            self._p["torque"] = np.zeros((n, 3))
            self._p["rolling"] = np.zeros(n)
        self._p["x_build"] = self._p["position"].copy()
        self._stage("neighbors", t0)

    def _compute_forces_after_change(self) -> None:
        self._p["force"][:] = 0.0
        self._p["torque"][:] = 0.0
        self._p["rolling"][:] = 0.0
        self._compute_forces()

    # ----------------------------------------------------------------- stepping
    def _compute_forces(self) -> None:
        t0 = _time.perf_counter()
        self.contact_count = pair_forces(
            self._p,
            self.neighbors,
            self.tables,
            self.dt,
            self.options,
            self.threads,
            self._live_rows(),
        )
        t1 = _time.perf_counter()
        self.geometry.add_forces(self._p, self.time, self.dt, self.tables, self.options)
        t2 = _time.perf_counter()
        self.timings["pairs"] += t1 - t0
        self.timings["geometry"] += t2 - t1

    def _half_kick(self) -> None:
        p = self._p
        g = self.gravity
        half_kick(p["velocity"], p["angular_velocity"], p["force"], p["torque"], p["rolling"],
                  p["mass"], p["inertia"], g[0], g[1], g[2], 0.5 * self.dt,
                  self._damping(), p["active"], self.options.rolling_limiter)  # fmt: skip

    def _advance(self) -> None:
        """One step, leaving its closing half kick pending unless a recorder needs it."""
        p = self._p
        t0 = _time.perf_counter()
        g = self.gravity
        nchunks = max(1, min(8 * self.threads, self.n // 1024 or 1))
        moved2 = kick_drift(p["position"], p["velocity"], p["angular_velocity"], p["force"],
                            p["torque"], p["rolling"], p["mass"], p["inertia"], g[0], g[1], g[2],
                            self.dt, p["x_build"], nchunks, 2 if self._kick_pending else 1,
                            self._damping(), p["active"], self.options.rolling_limiter)  # fmt: skip
        self._kick_pending = False
        self._stage("integrate", t0)
        if self._count_step(moved2):
            self._rebuild_in_place(keep_forces=False)
        self._compute_forces()
        self._kick_pending = True
        if self.steps % self.forces.every == 0:
            self.forces.time.append(self.time)
            self.forces.values.append(self.geometry.last.copy())
            self.forces.positions.append(self._reference_points())
        self._wake_and_record()

    def _rebuild_in_place(self, keep_forces: bool = True) -> None:
        """Build the list again over the particles as they are (each its own source)."""
        self._rebuild(np.arange(self.n, dtype=np.int64), keep_forces)

    # ----------------------------------------------------------------- freezing
    @on_own_threads
    def freeze(self, settings: Freezing) -> int:
        """Freeze every particle farther than ``settings.wake_distance`` from the watched
        geometries (see :mod:`soilbin.engine.freezing`); return how many were frozen."""
        self.synchronize()
        self.freezing = settings
        p = self._p
        keep = inside_boxes(p["position"], p["radius"], self._watched_boxes())
        frozen = ~keep & p["active"]
        p["active"] &= keep
        p["velocity"][frozen] = 0.0
        p["angular_velocity"][frozen] = 0.0
        p["resting"][:] = 0
        self._frozen_version += 1
        return int(frozen.sum())

    @on_own_threads
    def unfreeze(self) -> None:
        """Wake every particle and stop freezing."""
        self.freezing = None
        self._p["active"][:] = True
        self._frozen_version += 1

    @property
    def active_count(self) -> int:
        """Particles that move (all of them unless some are frozen)."""
        return int(np.count_nonzero(self._p["active"]))

    def _live_rows(self):
        """Rows of the list the pair kernel must visit (None: all of them, nothing frozen);
        found again after each list build and each change of the frozen set."""
        if self.freezing is None:
            return None
        key = (self.neighbors.builds, self._frozen_version)
        if getattr(self, "_live_key", None) != key:
            if len(getattr(self, "_live", ())) != self.n:
                self._live = np.empty(self.n, np.bool_)
            live_rows(self.neighbors.start, self.neighbors.nbr, self._p["active"], self._live)
            self._live_key = key
        return self._live

    def _wake(self) -> None:
        p, settings = self._p, self.freezing
        if settings.sleep_speed is None and p["active"].all():
            return
        before = self.active_count
        near = inside_boxes(p["position"], p["radius"], self._watched_boxes())
        if not p["active"].all():
            p["active"] |= near
            nl = self.neighbors
            wake_touched(p["position"], p["velocity"], p["radius"], nl.start, nl.nbr,
                         p["active"], settings.wake_speed**2)  # fmt: skip
        if settings.sleep_speed is not None:
            checks = max(1, round(settings.sleep_time / (settings.check_interval * self.dt)))
            fall_asleep(p["velocity"], p["angular_velocity"], p["radius"], p["active"], near,
                        p["resting"], settings.sleep_speed**2, checks)  # fmt: skip
        if self.active_count != before:
            self._frozen_version += 1

    # ----------------------------------------------------------------- state
    def state_arrays(self) -> dict[str, np.ndarray]:
        """Everything a restart needs, by name (particle arrays, list, histories)."""
        self.synchronize()
        out = {k: self._p[k] for k in _PARTICLE_KEYS}
        out.update(self.neighbors.arrays())
        out.update(self.geometry.arrays())
        return out

    @on_own_threads
    def load_state(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        """Restore a state saved with :meth:`state_arrays` and :meth:`state_meta` into a
        simulation built with the same scene; the continued run reproduces the original.

        The scene may add geometry (a tool added to a prepared bed): the history of the
        geometries both scenes share is kept, by their order. The state's skin is kept unless
        this simulation was given one; then a list built with another skin is rebuilt at once
        (its history carried)."""
        arrays = {k: np.array(v, order="C") for k, v in arrays.items()}  # copies: the state
        # given (a bed reused by several passes) is never changed by this simulation
        arrays.setdefault("active", np.ones(len(arrays["radius"]), np.bool_))
        arrays.setdefault("resting", np.zeros(len(arrays["radius"]), np.int32))
        for k in _PARTICLE_KEYS:
            self._p[k] = arrays[k]
        self.neighbors.load_arrays(arrays)
        self.geometry.load_arrays(arrays)
        self._restore_meta(meta)
        self._restore_skin(meta)


class _Progress:
    """A rich progress bar on a terminal (simulated time, particle-steps/s, time left); where
    stderr is not a terminal, a progress line every 30 s (:mod:`soilbin.progress`).

    The stage is *total* s of simulated time long, *done* of them before this run began (a
    stage run in parts); the time left is the stage's, at this run's rate. An *open_ended*
    stage ends when its condition holds, so its length and time left are upper bounds, and
    say so ("of at most", "ETA at most")."""

    def __init__(self, label, total_time, sim, enabled, done=0.0, open_ended=False):
        tty = sys.stderr.isatty()
        self.bar_mode = bool(enabled) if enabled is not None else tty
        self.line_mode = enabled is None and not tty
        self.sim = sim
        self.total = total_time
        self.done0 = done
        self.label = label
        self.open_ended = open_ended

    def __enter__(self):
        self.t0 = _time.perf_counter()
        self.s0 = self.sim.steps
        self.time0 = self.sim.time
        if self.line_mode:
            from soilbin.progress import ProgressLines

            self.lines = ProgressLines(self.label)
        if self.bar_mode:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self.bar = Progress(
                TextColumn("{task.description}"), BarColumn(),
                TextColumn("t = {task.fields[t]:.4f} s"), TextColumn("{task.fields[rate]}"),
                TimeElapsedColumn(), TextColumn("ETA {task.fields[left]}"), transient=False,
            )  # fmt: skip
            self.bar.start()
            self.task = self.bar.add_task(
                self.label, total=self.total, completed=self.done0, t=self.sim.time, rate="",
                left="?",
            )  # fmt: skip
        return self

    def _rate(self) -> str:
        elapsed = max(_time.perf_counter() - self.t0, 1e-9)
        rate = (self.sim.steps - self.s0) * self.sim.n / elapsed
        return f"{rate / 1e6:.2f} M particle-steps/s"

    def _left(self, done: float) -> float:
        """Wall s left to the stage's end at this run's rate of simulated time."""
        ran = self.sim.time - self.time0
        elapsed = _time.perf_counter() - self.t0
        return elapsed * max(self.total - done, 0.0) / ran if ran > 0 else float("inf")

    def update(self, _k):
        if not (self.bar_mode or self.line_mode):
            return
        from soilbin.progress import format_duration

        done = self.done0 + self.sim.time - self.time0
        left = self._left(done)
        if self.bar_mode:
            left = ("≤ " if self.open_ended else "") + format_duration(left)
            rate = self._rate()
            self.bar.update(self.task, completed=done, t=self.sim.time, rate=rate, left=left)
        else:
            fraction = min(1.0, done / self.total) if self.total > 0 else 1.0
            bound = "at most " if self.open_ended else ""
            line = f"t = {done:.3f} of {bound}{self.total:.3f} s"
            self.lines.update(line, fraction, self._rate(), left=left, bound=self.open_ended)

    def __exit__(self, *exc):
        if self.bar_mode:
            done = self.done0 + self.sim.time - self.time0
            self.bar.update(self.task, completed=done, t=self.sim.time, left="0:00:00")
            self.bar.stop()
