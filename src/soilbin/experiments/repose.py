"""The lifting-cylinder test (the paper, §2.3.1): pile height and angle of repose.

A pipe (90 mm inner diameter, 250 mm tall) stands in a cap (100 mm inner diameter, 28 mm deep)
on a floor at z = 0. It is filled to 150 mm with loose soil, the fill settles, the pipe rises
at 36.7 mm/s until its lower rim is clear of the soil, and the soil left in the cap comes to
rest as a pile. Geometry: two open thin-walled :class:`~soilbin.engine.walls.Cylinder` walls
(the pipe, radius 45 mm, and the cap wall, radius 50 mm, 28 mm high) and a floor
:class:`~soilbin.engine.walls.Plane`, all of steel (material 1); the soil is material 0.

Filling (``fill_mode``): a random (non-overlapping) fill at solid fraction
``fill_solid_fraction`` inside the pipe, then settled under gravity;

- ``"trimmed"`` (the default before the calibration study): the fill is tall enough to
  settle above the fill height (1.15 × fill height × 0.85 / solid fraction), and once settled
  every particle whose centre lies above ``fill_height`` − d/2 is deleted — the kept column
  was compacted by the soil above it and by the fall of a ~0.5 m fill;
- ``"loose"`` (default): the pipe holds only the particles of a ``fill_height`` column at
  ``loose_solid_fraction`` (a loose random packing, 0.55 by default), which are laid down
  gently — settled under a background drag ``loose_drag`` (1/s; terminal speed g/γ, 0.1 m/s by
  default, so no particle lands hard enough to flatten its contacts) and then without it;
  a column that lands taller than ``fill_height`` (the gentle fill packs looser) is cut to it,
  a shorter one is kept and its height reported: the paper's "filled to a depth of 150 mm with
  loose soil", its contacts flattened by the column's own weight only.

The pile is measured by :func:`soilbin.analysis.pile.measure_pile` (height, profile, angle).

Scenario files are TOML with a ``[soil]`` table (:class:`~soilbin.config.SoilConfig`) and a
``[test]`` table (:class:`~soilbin.config.ReposeTestConfig`); every field has the
paper's default.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from soilbin.analysis.pile import PileMeasure, measure_pile
from soilbin.config import ReposeScenario, ReposeTestConfig, SoilConfig
from soilbin.errors import InputError
from soilbin.materials import STEEL


@dataclass
class ReposeResult:
    """What a lifting-cylinder run did and measured."""

    pile: PileMeasure
    particles: int
    fill_particles: int
    settle: dict
    lift_time_s: float
    rest_time_s: float
    at_rest: bool
    simulated_time_s: float
    wall_time_s: float
    dt: float
    column_height: float = math.nan
    cap_depth: float = 0.028

    def metrics(self) -> tuple[dict, dict]:
        """Scalar metrics and their units, for ``metrics.json``."""
        p = self.pile
        values = {
            "pile_height": p.pile_height,
            "pile_height_above_cap_rim": p.pile_height - self.cap_depth,
            "column_height": self.column_height,
            "angle_of_repose": p.angle_of_repose_deg,
            "cone_formed": p.cone_formed,
            "profile_fit_r2": p.profile_fit_r2,
            "pile_particles": p.pile_particles,
            "stray_particles": p.stray_particles,
            "particles": self.particles,
            "at_rest": self.at_rest,
            "lift_time": self.lift_time_s,
            "rest_time": self.rest_time_s,
            "simulated_time": self.simulated_time_s,
            "wall_time": self.wall_time_s,
            "dt": self.dt,
        }
        units = {
            "pile_height": "m (above the table, the cap's floor)",
            "pile_height_above_cap_rim": "m", "column_height": "m (settled, before the lift)",
            "angle_of_repose": "deg", "cone_formed": "1",
            "profile_fit_r2": "1", "pile_particles": "1", "stray_particles": "1",
            "particles": "1", "at_rest": "1", "lift_time": "s", "rest_time": "s",
            "simulated_time": "s", "wall_time": "s", "dt": "s",
        }  # fmt: skip
        return values, units

    def to_dict(self) -> dict:
        """Plain values (for JSON)."""
        return asdict(self)


def _fill_pipe(test: ReposeTestConfig, soil: SoilConfig):
    from soilbin.engine.factory import fill_cylinder

    r_pipe = 0.5 * test.pipe_inner_diameter
    d_max = test.particle_diameter * test.size_max
    if test.fill_mode == "loose":
        # the particles of a loose column of fill_height, spread over the taller random fill
        fill_top = test.fill_height * test.loose_solid_fraction / test.fill_solid_fraction
        fill_top /= math.pi / 4  # the square box's fill is clipped to the pipe's circle
    else:
        # soft cohesive columns settle to solid fractions up to ~0.75, and the clip to the
        # pipe loses ~15 % of the box fill: fill tall enough to trim to fill_height always
        fill_top = 1.15 * test.fill_height * 0.85 / test.fill_solid_fraction
    return fill_cylinder(
        (0.0, 0.0),
        r_pipe - 0.01 * d_max,
        (0.0, fill_top),
        test.particle_diameter,
        soil.particle_density,
        distribution=test.size_distribution,
        size_range=(test.size_min, test.size_max),
        seed=test.seed,
        method="random",
        solid_fraction=test.fill_solid_fraction,
    )


def run_lifting_cylinder(
    test: ReposeTestConfig,
    soil: SoilConfig,
    threads: int | None = None,
    progress: bool | None = None,
):
    """Fill, settle, lift the pipe and let the pile come to rest; measure it.

    Parameters
    ----------
    test : ReposeTestConfig
    soil : SoilConfig
    threads, progress : int or None, bool or None
        Engine threads and progress display, as for :func:`.virtual_test.run_virtual_test`.

    Returns
    -------
    particles : Particles
        The particles at rest.
    result : ReposeResult

    Examples
    --------
    >>> test = ReposeTestConfig(pipe_inner_diameter=0.06, cap_inner_diameter=0.07,
    ...     fill_height=0.04, particle_diameter=0.014, lift_speed=0.3, settle_max_time=0.4,
    ...     rest_max_time=0.3)
    >>> _, result = run_lifting_cylinder(test, SoilConfig(), threads=1, progress=False)
    >>> 0.0 < result.pile.pile_height < 0.06
    True
    """
    from soilbin.engine.simulation import Simulation
    from soilbin.engine.walls import Cylinder, Motion, Plane
    from soilbin.experiments.settling import settle

    start_wall = time.perf_counter()
    r_pipe, r_cap = 0.5 * test.pipe_inner_diameter, 0.5 * test.cap_inner_diameter
    particles = _fill_pipe(test, soil)
    pipe = Cylinder("pipe", STEEL, Motion(), base=(0.0, 0.0, 0.0), radius=r_pipe,
                    length=test.pipe_height)  # fmt: skip
    cap = Cylinder("cap", STEEL, base=(0.0, 0.0, 0.0), radius=r_cap, length=test.cap_depth)
    floor = Plane("floor", STEEL, point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0))
    extent = 4.0 * r_cap + test.pipe_height
    domain = ((-extent, -extent, -0.05), (extent, extent, 2.0 * extent))
    sim = Simulation(particles, soil.material_table(), [floor, cap, pipe],
                     options=soil.contact_options(),
                     threads=threads, domain=domain)  # fmt: skip
    if test.fill_mode == "loose":
        sim.drag = test.loose_drag
        settle(sim, max(test.settle_max_time, 4.0 * test.fill_height * sim.drag / 9.81),
               progress=progress, label="laying the column down")  # fmt: skip
        sim.drag = 0.0
    settled = settle(sim, test.settle_max_time, progress=progress, label="settling column")
    tops = sim.state.position[:, 2] + sim.state.radius
    column = float(np.median(np.sort(tops)[-max(1, len(tops) // 20) :]))
    if test.fill_mode == "trimmed" and column < test.fill_height:
        raise InputError("test.fill_solid_fraction", test.fill_solid_fraction,
                         f"high enough for the settled column ({column:.3f} m) to reach "
                         f"test.fill_height ({test.fill_height} m)")  # fmt: skip
    if column > test.fill_height:  # a loose column laid down taller than asked is cut too
        sim.delete_above(test.fill_height - 0.5 * test.particle_diameter)
        column = test.fill_height
    n_column = sim.n

    lift_distance = test.fill_height + 1.5 * test.particle_diameter * test.size_max
    lift_time = lift_distance / test.lift_speed
    pipe.motion = Motion(velocity=(0.0, 0.0, test.lift_speed), start_time=sim.time,
                         stop_time=sim.time + lift_time)  # fmt: skip
    sim.run(lift_time, progress=progress, label="lifting pipe")
    pipe.motion = Motion(velocity=(0.0, 0.0, 0.0))
    pipe.base = (0.0, 0.0, 10.0 * extent)  # parked far above, out of reach
    t0 = sim.time

    def at_rest(s) -> bool:
        if s.time - t0 < test.rest_min_time:
            return False
        speed = np.linalg.norm(s.state.velocity, axis=1)
        return bool(np.percentile(speed, 95) < test.rest_speed) if len(speed) else True

    rested = sim.run_until(at_rest, test.rest_max_time, check_interval=0.02, progress=progress,
                           label="pile coming to rest")  # fmt: skip
    rest_time = sim.time - t0
    final = sim.particles.take(np.arange(sim.n))
    pile = measure_pile(final.position, final.radius, 0.0, r_cap, test.central_radius,
                        test.cone_r2)  # fmt: skip
    result = ReposeResult(
        pile=pile, particles=sim.n, fill_particles=n_column, settle=settled.to_dict(),
        lift_time_s=lift_time, rest_time_s=rest_time, at_rest=rested,
        simulated_time_s=sim.time, wall_time_s=time.perf_counter() - start_wall, dt=sim.dt,
        column_height=column, cap_depth=test.cap_depth,
    )  # fmt: skip
    return final, result


def write_pile_test(
    scenario: ReposeScenario, folder: Path, threads: int | None = None, progress: bool | None = None
) -> ReposeResult:
    """Run the lifting-cylinder test of *scenario* and write into *folder* the pile at rest
    (``particles.csv``: x, y, z, radius in m) and its side view (``figures/pile.png``); the
    step :func:`soilbin.experiments.virtual_test.run_virtual_test` runs in a run folder."""
    import pandas as pd

    from soilbin.analysis.figures import plot_pile

    final, result = run_lifting_cylinder(scenario.test, scenario.soil, threads, progress)
    x, y, z = final.position.T
    pd.DataFrame({"x": x, "y": y, "z": z, "radius": final.radius}).to_csv(
        folder / "particles.csv", index=False
    )
    r_cap = 0.5 * scenario.test.cap_inner_diameter
    figure = folder / "figures" / "pile.png"
    plot_pile(final.position, final.radius, result.pile, figure, r_cap, scenario.test.cap_depth)
    return result
