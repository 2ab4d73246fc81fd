"""Settling under gravity until the contact count stops increasing (the paper's criterion).

The particle–particle contact count is sampled every ``check_interval``; the bed is settled
once the count has risen by less than ``tolerance`` (relative) over each of the last
``patience`` intervals, and at least ``min_time`` has passed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise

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


def settle(
    sim,
    max_time: float = 3.0,
    check_interval: float = 0.05,
    tolerance: float = 0.002,
    patience: int = 3,
    min_time: float = 0.2,
    progress: bool | None = None,
    label: str = "settling",
) -> SettlingReport:
    """Run *sim* until its contact count stops increasing, or *max_time* (s).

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
    start = sim.time
    counts: list[int] = [sim.contact_count]
    energies: list[float] = [sim.kinetic_energy()]

    def check(s):
        counts.append(s.contact_count)
        energies.append(s.kinetic_energy())
        if s.time - start < min_time or len(counts) <= patience:
            return False
        recent = counts[-patience - 1 :]
        return all(b - a <= tolerance * max(a, 1) for a, b in pairwise(recent))

    met = sim.run_until(check, max_time, check_interval=check_interval, progress=progress,
                        label=label)  # fmt: skip
    criterion = (
        f"contact count rose by < {tolerance:.1%} per {check_interval} s over {patience} "
        f"intervals (after at least {min_time} s)"
    )
    return SettlingReport(criterion, met, sim.time - start, counts, energies)
