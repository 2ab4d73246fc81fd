"""Soil-bed preparation in a bin: fill, settle until the contact count stops rising, trim to
depth, relax; saved to a file and reused by every tool run on the same seed.

Because HSCM keeps plastic overlap, the overburden present while the bed settles sets its
density (docs/contact_models.md, "Bed density comes from the fill protocol"). Three
protocols:

- ``tall-fill`` — the paper's: fill ``fill_height`` (0.9 m), settle, delete everything above
  the surface z = 0, relax;
- ``surcharge`` — the cheap equivalent: fill ``surcharge_fill_height``, settle, press a plate on
  the top with ``surcharge_stress`` (the missing overburden, ≈ ρ_b g Δh), hold until settled,
  lift it off, trim, relax;
- ``direct`` — fill ``DIRECT_FILL_RATIO`` (3.2) × the depth (a random fill at solid fraction
  0.3 settles to about 0.41 of its height), settle, trim, relax: the loosest bed, for quick
  tests.

Each protocol refuses a fill too low for the settled bed to stand above the surface.

Relaxing (every protocol): at least ``relax_time``, then until the bed is at rest (99 % of the
particles slower than ``rest_speed``) or ``relax_max_time`` has passed, under a background drag
``relax_drag`` (1/s; the drag only removes the trimmed bed's residual motion sooner, a
particle at rest feels none of it). The report's ``relax`` stage records whether it came to
rest and its 99th-percentile speed.

The bed spans x ∈ [0, length], y ∈ [−width/2, width/2], z ∈ [−depth, 0].
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from soilbin.config import BedConfig, SoilConfig
from soilbin.engine import Particles
from soilbin.engine.backend import make_simulation
from soilbin.engine.factory import fill_box
from soilbin.engine.walls import Motion, Plane, box_walls
from soilbin.errors import InputError
from soilbin.experiments.settling import SettlingReport, settle
from soilbin.io.checkpoint import load_checkpoint, save_checkpoint
from soilbin.materials import STEEL
from soilbin.progress import task_progress

log = logging.getLogger("soilbin")


@dataclass
class PackingMeasure:
    """Packing in a control volume: bulk density (kg/m³), solid fraction, coordination
    number (contacts per particle) and mean overlap over the mean radius."""

    bulk_density: float
    solid_fraction: float
    coordination_number: float
    mean_overlap_ratio: float
    particles: int


@dataclass
class BedReport:
    """What preparing a bed did and measured (SI units; ``speed_median`` and ``speed_max``:
    particle speeds when preparation ended, m/s)."""

    protocol: str
    particles_filled: int
    particles_kept: int
    settle: dict
    settled_height: float
    surface_height: float
    packing: PackingMeasure
    wall_time_s: float
    stages: list[dict] = field(default_factory=list)
    speed_median: float = 0.0
    speed_max: float = 0.0
    simulated_time_s: float = 0.0

    def to_dict(self) -> dict:
        """Plain values (for JSON)."""
        out = asdict(self)
        out["packing"] = asdict(self.packing)
        return out


def measure_packing(positions, radii, masses, lo, hi) -> PackingMeasure:
    """Packing statistics of the particles whose centres lie in the box ``lo``–``hi`` (m).

    Density counts the mass of centres inside over the box volume (unbiased away from walls);
    coordination counts every overlapping neighbour of those particles (found with a k-d tree).

    Examples
    --------
    >>> g = np.arange(10) * 0.008
    >>> x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    >>> m = measure_packing(x, np.full(len(x), 0.00401), np.ones(len(x)), [0.02] * 3, [0.05] * 3)
    >>> m.coordination_number
    6.0
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    inside = np.all((positions >= lo) & (positions <= hi), axis=1)
    volume = float(np.prod(hi - lo))
    density = float(masses[inside].sum() / volume)
    solid = float((4.0 / 3.0 * np.pi * radii[inside] ** 3).sum() / volume)
    tree = cKDTree(positions)
    pairs = tree.query_pairs(2.0 * float(radii.max()), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    overlap = radii[i] + radii[j] - np.linalg.norm(positions[j] - positions[i], axis=1)
    touching = overlap > 0
    i, j, overlap = i[touching], j[touching], overlap[touching]
    per_particle = np.bincount(i, minlength=len(radii)) + np.bincount(j, minlength=len(radii))
    n_in = int(inside.sum())
    coordination = float(per_particle[inside].mean()) if n_in else 0.0
    either = inside[i] | inside[j]
    mean_ratio = float(overlap[either].mean() / radii.mean()) if either.any() else 0.0
    return PackingMeasure(density, solid, coordination, mean_ratio, n_in)


def control_volume(bed: BedConfig) -> tuple[np.ndarray, np.ndarray]:
    """Central box of the bed where walls and surface bias the density little (m): the middle
    half in x and y, and in z three diameters (at most a quarter of the depth) clear of the
    floor and the surface."""
    margin = min(3 * bed.particle_diameter, 0.25 * bed.depth)
    lo = np.array([0.25 * bed.length, -0.25 * bed.width, -bed.depth + margin])
    hi = np.array([0.75 * bed.length, 0.25 * bed.width, -margin])
    return lo, hi


def _servo_plate(plate: Plane, g: int, target: float, max_speed: float):
    """Callback driving *plate* (geometry index *g*) down until the bed pushes back with
    *target* (N), at most *max_speed* (m/s)."""

    def control(s):
        load = s.geometry.last[g, 2]  # the bed pushes the plate up (+z)
        speed = -max_speed * float(np.clip((target - load) / max(target, 1e-12), -1.0, 1.0))
        plate.motion.velocity = (0.0, 0.0, speed)
        plate.point = (plate.point[0], plate.point[1], plate.point[2] + speed * s.dt)

    return control


@dataclass
class _ServoMotion(Motion):
    """Motion whose velocity a controller sets every step (the plate's position is moved by
    the controller itself, so the displacement here stays zero)."""

    def displacement(self, t):
        return np.zeros(3)

    def velocity_at(self, t):
        return np.asarray(self.velocity, float)


BED_FORMAT = "soilbin-bed"
BED_VERSION = 2  # version 1 held the particle arrays only
PREPARATION_FILE = "bed_preparation.h5"
CHECKPOINT_INTERVAL = 0.1  # s of simulated time between preparation checkpoints


@dataclass
class Bed:
    """A prepared bed: the engine's whole state when preparation ended, and how it was made.

    The state is what :meth:`~soilbin.engine.simulation.Simulation.state_arrays` returns —
    particles with their velocities and spins, the neighbour list with every pair's plastic
    overlap and tangential (and rolling) spring, the wall contacts' history — and ``engine``
    the scalars of :meth:`~soilbin.engine.simulation.Simulation.state_meta` (time, steps, Δt).
    A tool pass adds its tool to this state and changes nothing else, so the tool meets the bed
    the protocol made (the plastic history of the overburden included).

    Attributes
    ----------
    state : dict of str to ndarray
        Engine state arrays (SI units; particles in the engine's order).
    engine : dict
        Engine scalars (``time`` s, ``steps``, ``dt`` s, ...).
    report : dict
        :class:`BedReport` as plain values.
    config : dict
        The :class:`~soilbin.config.BedConfig` that made it, as plain values.
    """

    state: dict
    engine: dict
    report: dict
    config: dict

    @property
    def particles(self) -> Particles:
        """The bed's particles (copies), in the engine's order."""
        return Particles.from_arrays({k: np.array(v) for k, v in self.state.items()})

    def __len__(self) -> int:
        return len(self.state["radius"])

    def save(self, path: str | Path) -> Path:
        """Write the bed to *path* (HDF5) atomically."""
        meta = {"format": BED_FORMAT, "version": BED_VERSION, "engine": self.engine,
                "report": self.report, "bed": self.config}  # fmt: skip
        return save_checkpoint(path, self.state, meta)

    @classmethod
    def load(cls, path: str | Path) -> Bed:
        """Read a bed written by :meth:`save`; a file without the engine state (written by an
        older soilbin) is refused with a one-line error that says how to rebuild it."""
        arrays, meta = load_checkpoint(path)
        if meta.get("format") != BED_FORMAT or "engine" not in meta or "nbr" not in arrays:
            raise InputError(
                "bed file", str(path),
                "a bed holding the engine's contact history (this file holds particles only, "
                "from an older soilbin): rebuild it with `soilbin bed prepare SCENARIO --out "
                f"{path}`",
            )  # fmt: skip
        return cls(arrays, meta["engine"], meta["report"], meta["bed"])


def save_bed(path: str | Path, bed: Bed) -> Path:
    """Write a prepared bed (see :meth:`Bed.save`)."""
    return bed.save(path)


def load_bed(path: str | Path) -> Bed:
    """Read a prepared bed (see :meth:`Bed.load`)."""
    return Bed.load(path)


class _Preparation:
    """The protocol's stages on one simulation, checkpointed into a work folder so that an
    interrupted preparation continues where it stopped and ends exactly as an uninterrupted
    one: checkpoints are taken only where the stages check their conditions."""

    def __init__(self, bed: BedConfig, threads, progress, work_dir, checkpoint_interval, engine):
        self.bed = bed
        self.progress = progress
        self.checkpoint = Path(work_dir) / PREPARATION_FILE if work_dir is not None else None
        self.interval = float(checkpoint_interval)
        soil = bed.soil
        fill_top = self.fill_top = bed.fill_top
        lo = np.array([0.0, -0.5 * bed.width, -bed.depth])
        hi = np.array([bed.length, 0.5 * bed.width, -bed.depth + fill_top])
        walls = box_walls(lo, hi + np.array([0, 0, 0.5 * fill_top]), STEEL)
        self.plate = None
        if bed.protocol == "surcharge":
            self.plate = Plane("surcharge-plate", STEEL, motion=_ServoMotion(),
                               point=(0.0, 0.0, hi[2] + 0.01), normal=(0, 0, -1))  # fmt: skip
            walls.append(self.plate)
        self.progress_meta = {"stage": "settle", "stages": [], "stage_start_steps": 0,
                              "settle": None, "particles_filled": 0}  # fmt: skip
        resumed = self._resume_state()
        if resumed is None:
            particles = fill_box(
                lo, hi, bed.particle_diameter, soil.particle_density, 0, bed.size_distribution,
                (bed.size_min, bed.size_max), seed=bed.seed, method="random",
                solid_fraction=bed.fill_solid_fraction,
            )  # fmt: skip
            self.progress_meta["particles_filled"] = len(particles)
        else:
            particles = Particles.from_arrays(resumed[0])
        self.sim = make_simulation(particles, soil.material_table(), walls,
                                   options=soil.contact_options(), threads=threads,
                                   **(engine or {}))  # fmt: skip
        if resumed is not None:
            arrays, meta = resumed
            self.sim.load_state(arrays, meta["engine"])
            self.progress_meta = meta["preparation"]
            if self.plate is not None:
                self.plate.point = tuple(meta["plate"]["point"])
                self.plate.motion.velocity = tuple(meta["plate"]["velocity"])
            log.info("bed preparation resumed from %s at t = %.4f s (stage %s)",
                     self.checkpoint, self.sim.time, self.progress_meta["stage"])  # fmt: skip
        self._saved_at = self.sim.time

    def _resume_state(self):
        if self.checkpoint is None or not self.checkpoint.is_file():
            return None
        arrays, meta = load_checkpoint(self.checkpoint)
        if meta.get("bed") != self.bed.model_dump(mode="json"):
            log.info("%s belongs to another bed configuration: starting afresh", self.checkpoint)
            return None
        return arrays, meta

    def save(self, force: bool = False) -> None:
        """Checkpoint the preparation if one is due (or *force*)."""
        if self.checkpoint is None:
            return
        if not force and self.sim.time - self._saved_at < self.interval - 0.5 * self.sim.dt:
            return
        meta = {"bed": self.bed.model_dump(mode="json"), "engine": self.sim.state_meta(),
                "preparation": self.progress_meta}  # fmt: skip
        if self.plate is not None:
            meta["plate"] = {"point": list(self.plate.point),
                             "velocity": list(self.plate.motion.velocity)}  # fmt: skip
        self.checkpoint.parent.mkdir(parents=True, exist_ok=True)
        save_checkpoint(self.checkpoint, self.sim.state_arrays(), meta)
        self._saved_at = self.sim.time

    def _stage_steps_left(self, duration: float) -> float:
        """Simulated time left of a stage of *duration* s begun at ``stage_start_steps``."""
        done = self.sim.steps - self.progress_meta["stage_start_steps"]
        return max(0, math.ceil(duration / self.sim.dt - 1e-9) - done) * self.sim.dt

    def _enter(self, stage: str) -> None:
        self.progress_meta["stage"] = stage
        self.progress_meta["stage_start_steps"] = self.sim.steps
        self.progress_meta["settle"] = None
        self.save(force=True)

    def _settle(self, label: str) -> SettlingReport:
        def on_check(history):
            self.progress_meta["settle"] = history
            self.save()

        return settle(self.sim, self.bed.settle_max_time, progress=self.progress, label=label,
                      history=self.progress_meta["settle"], on_check=on_check)  # fmt: skip

    def run(self) -> Bed:
        bed, sim, meta = self.bed, self.sim, self.progress_meta
        stages = meta["stages"]
        order = ["settle", "press", "surcharge", "trim", "relax", "done"]
        if meta["stage"] == "settle":
            report = self._settle("settling bed")
            tops = np.sort(sim.state.position[:, 2] + sim.state.radius)
            settled_height = float(np.median(tops[-max(1, len(tops) // 20) :]) + bed.depth)
            if settled_height < bed.depth + 0.5 * bed.particle_diameter:
                allowed = (f"a fill whose settled bed ({settled_height:.3f} m) stands above "
                           f"bed.depth ({bed.depth} m) + half a particle; the {bed.protocol} "
                           f"protocol's fill was {self.fill_top:g} m tall")  # fmt: skip
                raise InputError(f"bed.{bed.fill_field}", getattr(bed, bed.fill_field), allowed)
            stages.append({"stage": "settle", **report.to_dict()})
            meta["settled_height"] = settled_height
            meta["settle_report"] = report.to_dict()
            if self.plate is not None:
                top = float((sim.state.position[:, 2] + sim.state.radius).max())
                self.plate.point = (0.0, 0.0, top + 0.25 * bed.particle_diameter)
            self._enter("press" if self.plate is not None else "trim")
        if meta["stage"] == "press":
            target = bed.surcharge_stress * bed.length * bed.width
            g = sim.geometry.index[self.plate.name]
            sim.add_recorder(_servo_plate(self.plate, g, target, 0.2), sim.dt)

            def pressed(s) -> bool:
                self.save()
                return bool(s.geometry.last[g, 2] >= 0.95 * target)

            reached = sim.run_until(pressed, self._stage_steps_left(bed.settle_max_time),
                                    check_interval=0.005, progress=self.progress,
                                    label="pressing")  # fmt: skip
            meta["press_reached"] = bool(reached or sim.geometry.last[g, 2] >= 0.95 * target)
            self._enter("surcharge")
        if meta["stage"] == "surcharge":
            g = sim.geometry.index[self.plate.name]
            if not sim.recorders:  # resumed in this stage: the servo goes on holding the load
                target = bed.surcharge_stress * bed.length * bed.width
                sim.add_recorder(_servo_plate(self.plate, g, target, 0.2), sim.dt)
            held = self._settle("surcharge")
            stages.append({"stage": "surcharge", "stress_Pa": bed.surcharge_stress,
                           "reached": meta["press_reached"],
                           "plate_load_N": float(sim.geometry.last[g, 2]),
                           **held.to_dict()})  # fmt: skip
            sim.recorders.clear()
            self.plate.point = (0.0, 0.0, 10.0)  # lift the plate clear
            self.plate.motion.velocity = (0.0, 0.0, 0.0)
            self._enter("trim")
        if meta["stage"] == "trim":
            removed = sim.delete_above(0.0)
            stages.append({"stage": "trim", "removed": removed, "surface_z": 0.0})
            self._enter("relax")
        if meta["stage"] == "relax":
            longest = max(bed.relax_time, bed.relax_max_time)
            start = meta["stage_start_steps"]

            def at_rest(s) -> bool:
                self.save()
                if (s.steps - start) * s.dt < bed.relax_time - 0.5 * s.dt:
                    return False
                speed = np.linalg.norm(s.state.velocity, axis=1)
                return bool(np.percentile(speed, 99) <= bed.rest_speed)

            if longest > 0:
                sim.drag = bed.relax_drag  # set again when a preparation resumes here
                rested = sim.run_until(at_rest, self._stage_steps_left(longest),
                                       check_interval=0.05, progress=self.progress,
                                       label="relaxing bed")  # fmt: skip
                sim.drag = 0.0
                speed = np.linalg.norm(sim.state.velocity, axis=1)
                stages.append({"stage": "relax", "time_s": (sim.steps - start) * sim.dt,
                               "at_rest": bool(rested), "drag_per_s": bed.relax_drag,
                               "speed_p99": float(np.percentile(speed, 99))})  # fmt: skip
            self._enter("done")
        assert meta["stage"] == order[-1]
        return self._finish()

    def _finish(self) -> Bed:
        bed, sim, meta = self.bed, self.sim, self.progress_meta
        p = sim.particles
        top = p.position[:, 2] + p.radius
        surface = float(np.median(np.sort(top)[-max(1, len(top) // 20) :]))
        cv_lo, cv_hi = control_volume(bed)
        packing = measure_packing(p.position, p.radius, p.mass, cv_lo, cv_hi)
        speed = np.linalg.norm(p.velocity, axis=1)
        report = BedReport(
            protocol=bed.protocol, particles_filled=int(meta["particles_filled"]),
            particles_kept=sim.n, settle=meta["settle_report"],
            settled_height=float(meta["settled_height"]), surface_height=surface,
            packing=packing, wall_time_s=0.0, stages=list(meta["stages"]),
            speed_median=float(np.median(speed)), speed_max=float(speed.max()),
            simulated_time_s=sim.time,
        )  # fmt: skip
        state = {k: np.array(v) for k, v in sim.state_arrays().items()}
        return Bed(state, sim.state_meta(), report.to_dict(), bed.model_dump(mode="json"))


def prepare_bed(
    bed: BedConfig,
    soil: SoilConfig | None = None,
    threads: int | None = None,
    progress: bool | None = None,
    work_dir: str | Path | None = None,
    checkpoint_interval: float = CHECKPOINT_INTERVAL,
    engine: dict | None = None,
) -> Bed:
    """Fill, settle, (press,) trim and relax a bed; return it as the engine's whole state.

    *soil*, when given, replaces ``bed.soil`` (handy for calibration designs). With *work_dir*
    the preparation checkpoints itself there every *checkpoint_interval* s of simulated time
    (``bed_preparation.h5``) and a later call with the same configuration continues from the
    checkpoint, ending with the same bed as an uninterrupted preparation. *engine* holds further
    :class:`~soilbin.engine.simulation.Simulation` settings (``skin``, the capacities, and
    ``backend``: see :meth:`soilbin.config.RunConfig.engine_settings`).

    Examples
    --------
    >>> from soilbin.config import BedConfig
    >>> cfg = BedConfig(length=0.12, width=0.08, depth=0.05, particle_diameter=0.012,
    ...                 fill_height=0.14, settle_max_time=0.4, relax_time=0.05)
    >>> bed = prepare_bed(cfg, threads=1, progress=False)
    >>> bool((bed.particles.position[:, 2] <= 0).all()), bed.report["protocol"]
    (True, 'tall-fill')
    """
    start_wall = time.perf_counter()
    if soil is not None:
        bed = bed.model_copy(update={"soil": soil})
    engine = {k: v for k, v in (engine or {}).items() if k != "threads"}
    preparation = _Preparation(bed, threads, progress, work_dir, checkpoint_interval, engine)
    done = preparation.run()
    done.report["wall_time_s"] = time.perf_counter() - start_wall
    return done


BED_FILE = "bed.h5"


def prepare_bed_from_params(bed_params: dict, bed_dir: Path) -> None:
    """Study interface: prepare the bed of a ``bed`` table into ``bed_dir/bed.h5``.

    Also writes ``bed_dir/bed.json`` (the report); the preparation checkpoints into
    *bed_dir* and resumes there. Used by :mod:`soilbin.studies`.
    """
    import json

    from soilbin.config import validate

    config = validate(BedConfig, bed_params, "bed")
    bed_dir = Path(bed_dir)
    bed_dir.mkdir(parents=True, exist_ok=True)
    bed = prepare_bed(config, progress=task_progress(), work_dir=bed_dir)
    save_bed(bed_dir / BED_FILE, bed)
    (bed_dir / "bed.json").write_text(json.dumps(bed.report, indent=2))
    (bed_dir / PREPARATION_FILE).unlink(missing_ok=True)


__all__ = [
    "Bed",
    "BedReport",
    "PackingMeasure",
    "SettlingReport",
    "control_volume",
    "load_bed",
    "measure_packing",
    "prepare_bed",
    "prepare_bed_from_params",
    "save_bed",
]
