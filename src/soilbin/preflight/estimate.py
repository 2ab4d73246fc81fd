"""Run-time and memory estimates of long jobs, from the engine's measured speed and footprint.

Basis: ``benchmarks/RESULTS.md`` (the engine benchmark on the project's 2-core machine, a shank
in a settled cohesive bed, 50 k – 1 M particles):

- speed: 6.0 – 6.4 M particle-steps/s on one thread, 10 – 12 M on two, flat from 200 k to 1 M
  particles; :data:`RATE_PER_THREAD` (5.8 M per thread) is assumed to scale with the engine's
  threads, and type C rolling friction costs :data:`ROLLING_C_RATE` of it;
- memory: 0.9 – 1.3 kB per particle above a start-up of about 200 MiB;
  :data:`BYTES_PER_PARTICLE` takes the top of that range (type C rolling adds
  :data:`ROLLING_C_BYTES`);
- particle counts: the random fill holds exactly what :func:`fill_count` computes (the same
  arithmetic as :func:`soilbin.engine.factory.fill_box`); the settled and trimmed bed holds
  about :data:`SETTLED_SOLID_FRACTION` of its volume (by rolling model), so a 0.9 m tall fill
  holds about 1.5 × (type C; 1.7 × for type A) the particles of the 0.25 m bed it is trimmed
  to.

The time of a settling stage is not known before it runs (it stops when the contact count stops
rising): the estimate takes the fall time of the fill plus the settling's minimum time, and the
bound (``wall_time_max_s``) every stage run to ``settle_max_time``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

from soilbin.progress import format_duration

RATE_PER_THREAD = 5.8e6
"""Particle-steps per second per engine thread (benchmarks/RESULTS.md)."""
ROLLING_C_RATE = 0.9
"""Share of the speed left with type C rolling friction (benchmarks/RESULTS.md: ~10 % slower)."""
BYTES_PER_PARTICLE = 1300.0
"""Engine memory per particle above the start-up, bytes (benchmarks/RESULTS.md: 0.9–1.3 kB)."""
ROLLING_C_BYTES = 200.0
"""Extra bytes per particle of type C rolling friction's history (benchmarks/RESULTS.md)."""
START_UP_BYTES = 200.0 * 2**20
"""Memory of a soilbin process before its particles (the 50 k benchmark less its particles)."""
START_UP_S = 10.0
"""Wall time of a process's start and of loading the engine's compiled kernels, s."""
SETTLED_SOLID_FRACTION = {"A": 0.62, "C": 0.72}
"""Solid fraction of a settled, trimmed bed by rolling model (sphere volume over bed volume,
overlaps counted twice; type A's demo beds 0.61–0.64, type C's 0.71–0.76: benchmarks/CALIBRATION.md,
section 4)."""
LOOSE_SETTLED_FRACTION = {"A": 0.55, "C": 0.65}
"""The loosest a settled fill packs by rolling model: a fill predicted to settle below the
surface even at this fraction cannot make the bed (type C lets the fill roll into a denser
packing: a random fill at 0.3 settles to about 0.41 of its height)."""
SETTLE_MIN_TIME = 0.2
"""Shortest settling, s (:func:`soilbin.experiments.settling.settle`'s ``min_time``)."""
GRAVITY = 9.81
"""m/s²."""
MEMORY_HEADROOM = 0.9
"""Share of the machine's memory a job may plan to use."""
BASIS = (f"basis: benchmarks/RESULTS.md, {RATE_PER_THREAD / 1e6:.1f} M particle-steps/s per "
         f"thread, {BYTES_PER_PARTICLE / 1e3:.1f} kB per particle")  # fmt: skip


@dataclass(frozen=True)
class Estimate:
    """What a job will cost, estimated before it starts (see the module docstring's basis).

    Attributes
    ----------
    particles_filled : int
        Particles the fill creates (0 when a prepared bed is reused).
    particles_kept : int
        Particles of the settled, trimmed bed (the tool pass's).
    particle_steps : float
        Particles × time steps over the whole job.
    wall_time_s : float
        Likely wall time on this machine, s.
    wall_time_max_s : float
        Wall time if every settling stage runs to its ``settle_max_time``, s.
    peak_memory_bytes : float
        Largest memory the job holds at once (all its processes), bytes.
    threads : int
        Engine threads per process.
    processes : int
        Processes working at once (a study's or a calibration's workers).

    Examples
    --------
    >>> e = Estimate(41_000, 40_000, 3.2e9, 290.0, 560.0, 2.6e8, 2)
    >>> for part in e.line(memory_total=24e9).split("; "):  # doctest: +ELLIPSIS
    ...     print(part)
    estimate: 41 k particles filled, 40 k kept
    3.2e+09 particle-steps
    about 0:04:50 (at most 0:09:20) on 2 threads
    peak memory about 0.24 GiB of 22 GiB (basis: benchmarks/RESULTS.md, ...)
    """

    particles_filled: int
    particles_kept: int
    particle_steps: float
    wall_time_s: float
    wall_time_max_s: float
    peak_memory_bytes: float
    threads: int
    processes: int = 1

    def line(self, memory_total: float | None = None) -> str:
        """The estimate as the one line a command prints before it starts."""
        total = machine_memory() if memory_total is None else memory_total
        counts = (f"{_count(self.particles_filled)} particles filled, "
                  f"{_count(self.particles_kept)} kept") if self.particles_filled else (
                  f"{_count(self.particles_kept)} particles")  # fmt: skip
        where = f"{self.threads} thread{'s' if self.threads > 1 else ''}"
        if self.processes > 1:
            where = f"{self.processes} processes × {where}"
        return (f"estimate: {counts}; {self.particle_steps:.2g} particle-steps; about "
                f"{format_duration(self.wall_time_s)} (at most "
                f"{format_duration(self.wall_time_max_s)}) on {where}; peak memory about "
                f"{_gib(self.peak_memory_bytes)} of {_gib(total)} ({BASIS})")  # fmt: skip


def _count(n: int) -> str:
    if n >= 1e6:
        return f"{n / 1e6:.2g} M"
    if n >= 1e3:
        return f"{n / 1e3:.3g} k"
    return str(n)


def _gib(n: float) -> str:
    return f"{n / 2**30:.2g} GiB"


def in_sequence(*parts: Estimate) -> Estimate:
    """Jobs run one after another in one process: times add, memory is the largest.

    Examples
    --------
    >>> a = Estimate(10, 5, 100.0, 1.0, 2.0, 300.0, 1)
    >>> in_sequence(a, a).particle_steps, in_sequence(a, a).peak_memory_bytes
    (200.0, 300.0)
    """
    return Estimate(
        particles_filled=max(p.particles_filled for p in parts),
        particles_kept=max(p.particles_kept for p in parts),
        particle_steps=sum(p.particle_steps for p in parts),
        wall_time_s=sum(p.wall_time_s for p in parts),
        wall_time_max_s=sum(p.wall_time_max_s for p in parts),
        peak_memory_bytes=max(p.peak_memory_bytes for p in parts),
        threads=max(p.threads for p in parts),
    )


def in_parallel(parts: list[Estimate], workers: int) -> Estimate:
    """Jobs shared among *workers* processes: the wall time is the work over the workers (at
    least the longest job), the memory that of the busiest processes at once.

    Examples
    --------
    >>> a = Estimate(10, 5, 100.0, 10.0, 20.0, 300.0, 1)
    >>> e = in_parallel([a, a, a, a], 2)
    >>> e.wall_time_s, e.peak_memory_bytes, e.processes
    (20.0, 600.0, 2)
    """
    busy = max(1, min(workers, len(parts)))
    one = in_sequence(*parts)
    return replace(
        one,
        wall_time_s=max(one.wall_time_s / busy, max(p.wall_time_s for p in parts)),
        wall_time_max_s=max(one.wall_time_max_s / busy, max(p.wall_time_max_s for p in parts)),
        peak_memory_bytes=busy * one.peak_memory_bytes,
        processes=busy,
    )


def engine_rate(threads: int, rolling_model: str = "C") -> float:
    """Particle-steps per second of the engine on *threads* threads.

    Examples
    --------
    >>> engine_rate(2, "A") / 1e6
    11.6
    """
    return RATE_PER_THREAD * threads * (ROLLING_C_RATE if rolling_model == "C" else 1.0)


def particle_bytes(rolling_model: str = "C") -> float:
    """Engine memory per particle, bytes.

    Examples
    --------
    >>> particle_bytes("C")
    1500.0
    """
    return BYTES_PER_PARTICLE + (ROLLING_C_BYTES if rolling_model == "C" else 0.0)


def engine_threads(threads: int | None) -> int:
    """The engine threads a run gets: *threads*, else every core (the engine's default).

    Examples
    --------
    >>> engine_threads(3)
    3
    """
    return int(threads) if threads else max(1, os.cpu_count() or 1)


def fill_count(lo, hi, diameter: float, size_range: tuple[float, float],
               solid_fraction: float) -> int:  # fmt: skip
    """Particles a random fill of the box ``lo``–``hi`` (m) creates: the solid fraction of the
    room the centres have over the mean particle volume (the arithmetic of
    :func:`soilbin.engine.factory.fill_box`'s ``random`` method).

    Examples
    --------
    >>> fill_count((0, 0, 0), (0.1, 0.1, 0.1), 0.008, (1.0, 1.0), 0.3)
    871
    """
    lo_s, hi_s = size_range
    mean_volume = math.pi / 6.0 * diameter**3 * 0.5 * (lo_s**3 + hi_s**3)
    room = 1.0
    for a, b in zip(lo, hi, strict=True):
        room *= max(0.0, b - a - diameter * hi_s)
    return int(solid_fraction * room / mean_volume)


def mean_particle_volume(diameter: float, size_range: tuple[float, float]) -> float:
    """Mean sphere volume of a size range, m³ (the fill's own estimate).

    Examples
    --------
    >>> round(mean_particle_volume(0.01, (1.0, 1.0)) * 1e9, 2)
    523.6
    """
    lo_s, hi_s = size_range
    return math.pi / 6.0 * diameter**3 * 0.5 * (lo_s**3 + hi_s**3)


def settle_time(fill_top: float, max_time: float) -> float:
    """Likely settling time of a fill *fill_top* (m) tall: its fall time plus the settling's
    minimum, at most *max_time* (s).

    Examples
    --------
    >>> round(settle_time(0.9, 3.0), 2)
    0.63
    """
    return min(max_time, math.sqrt(2.0 * max(fill_top, 0.0) / GRAVITY) + SETTLE_MIN_TIME)


def machine_memory() -> float:
    """This machine's memory, bytes: ``MemTotal`` of ``/proc/meminfo`` (else the physical pages),
    or the control group's limit where that is lower.

    Examples
    --------
    >>> machine_memory() > 0
    True
    """
    total = math.inf
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                total = float(line.split()[1]) * 1024.0
                break
    except OSError:
        pass
    if not math.isfinite(total):
        try:
            total = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
        except (ValueError, OSError, AttributeError):
            total = math.inf
    for limit in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(limit).read_text().strip()
        except OSError:
            continue
        if text.isdigit():
            total = min(total, float(text))
    return total
