"""The engine benchmark: a settled cohesive bed of the paper's soil (Table 3, 8 mm particles)
with a shank driven through it at 1.34 m/s under the full contact law (HSCM + tangential
history + linear cohesion + rolling friction).

The bed is built by tiling one settled block (prepared once with the ``tall-fill`` protocol,
the paper's 0.9 m fill trimmed to 0.25 m, and cached on disk) along x and y to the requested
particle count, then relaxed briefly so the seams heal; the timed steps start with the tool
entering the bed. (With type C rolling friction, the default, the tile's earlier 0.7 m fill
settled to 0.240 m, below the trim, and a fresh machine could not build it.)
"""

from __future__ import annotations

import os
import resource
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from soilbin.config import BedConfig
from soilbin.engine import ContactOptions, Particles
from soilbin.engine.backend import check_backend, make_simulation
from soilbin.engine.walls import Motion, TriangleMesh, box_walls
from soilbin.errors import InputError
from soilbin.experiments.bed import load_bed, prepare_bed, save_bed
from soilbin.materials import STEEL

TILE = BedConfig(length=0.1, width=0.1, depth=0.25, particle_diameter=0.008, protocol="tall-fill",
                 fill_height=0.9, settle_max_time=1.5, relax_time=0.05, seed=1)  # fmt: skip


@dataclass
class BenchmarkResult:
    """One benchmark (rates in particle-steps per second, memory in bytes): with several
    repeats, the figures of the median run, and every run's rate in ``runs``. ``backend`` is
    "numba-cpu" or "cuda" and ``device`` the processor or GPU; on the CUDA backend the memory
    figures are the GPU's (memory in use after the runs, and its growth per particle) and
    ``threads`` the host threads."""

    particles: int
    steps: int
    particle_steps_per_second: float
    peak_memory_bytes: int
    memory_per_particle_bytes: float
    backend: str
    device: str
    threads: int
    contacts_per_particle: float
    neighbor_rebuilds: int
    stage_seconds: dict
    wall_time_s: float
    runs: list
    active_fraction: float = 1.0

    def to_dict(self) -> dict:
        """Plain values (for ``--json``)."""
        return asdict(self)


def _cache_dir() -> Path:
    base = os.environ.get("SOILBIN_CACHE") or os.path.join(Path.home(), ".cache", "soilbin")
    path = Path(base)
    path.mkdir(parents=True, exist_ok=True)
    return path


def settled_tile(progress: bool | None = None) -> Particles:
    """The settled block the benchmark bed is tiled from (cached after the first call)."""
    path = _cache_dir() / "benchmark_tile_v4.h5"
    if not path.is_file():
        save_bed(path, prepare_bed(TILE, progress=progress))
    tile = load_bed(path).particles
    tile.velocity[:] = 0.0  # copies side by side start at rest, and relax together
    tile.angular_velocity[:] = 0.0
    return tile


def tiled_bed(n_particles: int, tile: Particles) -> tuple[Particles, tuple[float, float]]:
    """At least *n_particles* particles: copies of *tile* side by side in x (and y for large
    counts, keeping the bed about 2.5 × longer than wide); returns it and (length, width)."""
    per_tile = len(tile)
    tiles = max(1, int(np.ceil(n_particles / per_tile)))
    ny = max(1, round(np.sqrt(tiles / 2.5)))
    nx = int(np.ceil(tiles / ny))
    parts = []
    for i in range(nx):
        for j in range(ny):
            copy = tile.take(np.arange(per_tile))
            copy.position[:, 0] += i * TILE.length
            copy.position[:, 1] += (j + 0.5) * TILE.width - 0.5 * ny * TILE.width
            parts.append(copy)
    bed = parts[0]
    for p in parts[1:]:
        bed = bed.concatenate(p)
    # drop particles from the far end so the kept bed stays a box
    order = np.argsort(-bed.position[:, 0], kind="stable")
    keep = np.ones(len(bed), bool)
    keep[order[: len(bed) - n_particles]] = False
    bed = bed.take(keep)
    length = float(bed.position[:, 0].max() + bed.radius.max())
    return bed, (length, ny * TILE.width)


def run_engine_benchmark(
    n_particles: int,
    steps: int = 400,
    threads: int | None = None,
    progress: bool | None = None,
    repeat: int = 1,
    rolling_model: str | None = None,
    freeze: bool = False,
    backend: str = "cpu",
) -> BenchmarkResult:
    """Time *steps* steps of a tool entering a settled bed of about *n_particles* particles,
    *repeat* times from the same start (the median run is reported: two-thread timings on a
    shared machine vary by ±20 %), with rolling friction of type *rolling_model* ("A" or "C";
    None: the engine's default, C); with *freeze*, the soil farther than 0.15 m from the tool is
    frozen as in a pass (the rate still counts every particle, frozen or not); on engine
    *backend* ("cpu" or "cuda").

    Examples
    --------
    From the shell (the first call prepares and caches the settled tile, a few minutes)::

        soilbin bench engine --particles 200000 --steps 300 --repeat 3 --json
    """
    if n_particles < 1000:
        raise InputError("particles", n_particles, ">= 1000")
    if steps < 1:
        raise InputError("steps", steps, ">= 1")
    if repeat < 1:
        raise InputError("repeat", repeat, ">= 1")
    check_backend(backend)
    options = (
        ContactOptions() if rolling_model is None else ContactOptions(rolling_model=rolling_model)
    )
    baseline = _memory_in_use(backend)
    tile = settled_tile(progress)
    bed, (length, width) = tiled_bed(n_particles, tile)
    from soilbin.geometry import build_bioinspired_shank

    mesh = build_bioinspired_shank(rake_angle_deg=35.0)
    mesh.apply_translation((-0.005, 0.0, -0.2))
    tool = TriangleMesh.from_trimesh("tool", STEEL, mesh, Motion(velocity=(1.34, 0, 0),
                                     start_time=0.0, center=(-0.005, 0, -0.2)))  # fmt: skip
    walls = box_walls((0.0, -0.5 * width, -TILE.depth), (length, 0.5 * width, 1.0), STEEL)
    results = [_timed_run(bed, [*walls, tool], steps, threads, progress, options, freeze,
                          backend)
               for _ in range(repeat)]  # fmt: skip
    peak = _memory_in_use(backend)
    rates = [r["particle_steps_per_second"] for r in results]
    median = results[int(np.argsort(rates)[(len(rates) - 1) // 2])]
    per_particle = (peak - baseline) / median["particles"]
    return BenchmarkResult(**median, peak_memory_bytes=peak, memory_per_particle_bytes=per_particle,
                           backend="cuda" if backend == "cuda" else "numba-cpu",
                           runs=rates)  # fmt: skip


def _timed_run(bed, geometries, steps, threads, progress, options, freeze=False,
               backend="cpu") -> dict:  # fmt: skip
    # a copy of the bed each run: the engine steps the arrays it is given in place
    sim = make_simulation(bed.take(np.arange(len(bed))), TILE.soil.material_table(), geometries,
                          threads=threads, options=options, backend=backend)  # fmt: skip
    sim.run(20 * sim.dt, progress=False)  # the seams heal; the tool moves 1.3 mm meanwhile
    if freeze:
        from soilbin.engine.freezing import Freezing

        sim.freeze(Freezing(("tool",), wake_distance=0.15))
    for key in sim.timings:
        sim.timings[key] = 0.0
    builds = sim.neighbors.builds
    start = time.perf_counter()
    sim.run(steps * sim.dt, progress=progress, label="benchmark")
    wall = time.perf_counter() - start
    return dict(
        particles=sim.n, steps=steps, particle_steps_per_second=sim.n * steps / wall,
        threads=sim.threads, contacts_per_particle=2.0 * sim.contact_count / sim.n,
        neighbor_rebuilds=sim.neighbors.builds - builds,
        stage_seconds={k: round(v, 4) for k, v in sim.timings.items()}, wall_time_s=wall,
        active_fraction=sim.active_count / sim.n,
        device=getattr(sim, "device_name", None) or _processor(),
    )  # fmt: skip


def _peak_rss() -> int:
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


def _memory_in_use(backend: str) -> int:
    """Peak resident memory of this process (CPU), or GPU memory in use (CUDA), bytes."""
    if backend != "cuda":
        return _peak_rss()
    from numba import cuda

    from soilbin.engine.cuda.runtime import simulator_enabled

    if simulator_enabled():
        return _peak_rss()
    free, total = cuda.current_context().get_memory_info()
    return int(total - free)


def _processor() -> str:
    """The CPU's model name (Linux), else the platform's processor string."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    import platform

    return platform.processor() or platform.machine()


__all__ = ["BenchmarkResult", "run_engine_benchmark"]
