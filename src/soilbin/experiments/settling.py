"""Settling under gravity until the contact count stops increasing (the paper's criterion).

The particle–particle contact count and the kinetic energy are sampled every
``check_interval``; once at least ``min_time`` has passed the bed is settled (:func:`has_settled`)
when

- the count has risen by less than ``tolerance`` (relative) over each of the last ``patience``
  intervals, or
- the count's trend over the last ``2 patience + 1`` samples (a least-squares slope) is below
  ``tolerance`` per interval **and** the kinetic energy has stayed below ``energy_floor`` of its
  peak over those samples: the bed is nearly still and its count no longer rises, but moves by
  more than ``tolerance`` from sample to sample. A long bin of a bouncy soil breathes so after
  its fill lands (benchmarks/RESULTS.md, "The calibrated cohesive soil at paper scale"), and the
  first test alone then runs on to ``max_time``. On a count that rises ever more slowly the
  second test never ends settling before the first.

The samples so far are plain values (``history``), so an interrupted settling continues from a
checkpoint and ends at the same step as an uninterrupted one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from soilbin.errors import InputError


@dataclass
class SettlingReport:
    """How settling went: time taken (s), whether the criterion was met, the contact counts
    and kinetic energies (J) sampled every check interval."""

    criterion: str
    settled: bool
    time: float
    contact_counts: list[int] = field(default_factory=list)
    kinetic_energies: list[float] = field(default_factory=list)

    def to_dict(self) -> dict:
        """Plain values for a report."""
        return {
            "criterion": self.criterion,
            "settled": self.settled,
            "time_s": self.time,
            "final_contact_count": self.contact_counts[-1] if self.contact_counts else 0,
        }


def has_settled(counts, energies, tolerance=0.002, patience=3, energy_floor=0.01) -> bool:
    """Whether the sampled contact *counts* and kinetic *energies* (J) say the bed has settled
    (the two tests of the module notes; *min_time* is the caller's).

    Examples
    --------
    A count that still rises, and one that has levelled within 0.2 % per sample:

    >>> has_settled([100, 200, 300, 400], [5.0, 4.0, 3.0, 2.0])
    False
    >>> has_settled([1000, 1001, 1002, 1002], [5.0, 4.0, 3.0, 2.0])
    True

    A count that moves ±0.6 % about a level while the bed is nearly still, and the same count
    while the bed still moves:

    >>> level = [1000, 994, 1006, 994, 1006, 994, 1006, 1000]
    >>> has_settled(level, [100.0] + [0.1] * 7)
    True
    >>> has_settled(level, [100.0] + [5.0] * 7)
    False
    """
    if len(counts) <= patience:
        return False
    recent = counts[-patience - 1 :]
    if all(b - a <= tolerance * max(a, 1) for a, b in pairwise(recent)):
        return True
    window = 2 * patience + 1
    if len(counts) < window:
        return False
    level = np.asarray(counts[-window:], float)
    slope = np.polyfit(np.arange(window), level, 1)[0]
    peak = max(energies)
    still = peak > 0 and max(energies[-window:]) <= energy_floor * peak
    return bool(still and slope <= tolerance * max(level.mean(), 1.0))


def settle(
    sim,
    max_time: float = 3.0,
    check_interval: float = 0.05,
    tolerance: float = 0.002,
    patience: int = 3,
    min_time: float = 0.2,
    energy_floor: float = 0.01,
    progress: bool | None = None,
    label: str = "settling",
    history: dict | None = None,
    on_check: Callable[[dict], None] | None = None,
) -> SettlingReport:
    """Run *sim* until its contact count stops increasing (:func:`has_settled`), or *max_time*
    (s).

    *history* continues an interrupted settling (the dict *on_check* was last given:
    ``start_steps``, ``counts``, ``energies`` in J); *on_check*, when given, is called with that
    dict after every sample (a checkpoint taken there resumes exactly).

    Examples
    --------
    >>> from soilbin.engine.factory import fill_box
    >>> from soilbin.engine.simulation import Simulation
    >>> from soilbin.engine.walls import box_walls
    >>> from soilbin.materials import paper_loam
    >>> p = fill_box((0, 0, 0), (0.05, 0.05, 0.1), 0.008, 2000.0, method="random", seed=1)
    >>> sim = Simulation(p, paper_loam(), box_walls((0, 0, 0), (0.05, 0.05, 0.2), 1), threads=1)
    >>> report = settle(sim, max_time=1.0, min_time=0.2, progress=False)
    >>> report.settled, report.contact_counts[-1] > report.contact_counts[0]
    (True, True)
    """
    for name, value in (("max_time", max_time), ("check_interval", check_interval)):
        if not value > 0.0:
            raise InputError(f"settling.{name}", value, "> 0")
    if history is None:
        history = {"start_steps": sim.steps, "counts": [sim.contact_count],
                   "energies": [sim.kinetic_energy()]}  # fmt: skip
    else:
        history = {k: (list(v) if isinstance(v, list) else v) for k, v in history.items()}
    counts: list[int] = history["counts"]
    energies: list[float] = history["energies"]
    start_steps = int(history["start_steps"])

    def check(s):
        counts.append(s.contact_count)
        energies.append(s.kinetic_energy())
        done = (s.steps - start_steps) * s.dt >= min_time and has_settled(
            counts, energies, tolerance, patience, energy_floor
        )
        if on_check is not None:
            on_check(history)
        return done

    total = math.ceil(max_time / sim.dt - 1e-9)
    left = max(0, total - (sim.steps - start_steps))
    met = sim.run_until(check, left * sim.dt, check_interval=check_interval, progress=progress,
                        label=label)  # fmt: skip
    criterion = (
        f"contact count rose by < {tolerance:.1%} per {check_interval} s over {patience} "
        f"intervals, or its trend over {2 * patience + 1} samples did with the kinetic energy "
        f"below {energy_floor:.0%} of its peak (after at least {min_time} s)"
    )
    return SettlingReport(criterion, met, (sim.steps - start_steps) * sim.dt, counts, energies)
