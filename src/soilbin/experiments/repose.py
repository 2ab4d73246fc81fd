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

Measures (:func:`measure_pile`), robust to stray particles:

- only the *connected pile* counts: the particles linked to the floor inside the cap through
  chains of touching particles (gap ≤ 5 % of the diameter); a particle bouncing in the air or
  lying apart is ignored;
- the **pile height** is the median, over the x–y cells (one diameter square) whose centres lie
  within ``central_radius`` of the axis, of the highest particle top in each cell: one particle
  perched on the crest moves it by at most one cell's vote;
- the **surface profile** is the highest particle top in radial bins one diameter wide; the
  **angle of repose** is the slope of a straight line fitted to it between ``central_radius``
  and the cap rim. A cone has formed when that line fits (R² ≥ ``cone_r2``); otherwise the
  pile is a dome (the paper's case) and no angle is reported.

Scenario files are TOML with a ``[soil]`` table (:class:`~soilbin.config.SoilConfig`) and a
``[test]`` table (:class:`ReposeTestConfig`); every field has the paper's default.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator
from scipy import stats
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from soilbin.config import SoilConfig, _Model, read_toml, validate
from soilbin.errors import InputError

STEEL = "steel"  # the material of the pipe, cap and floor (SoilConfig.material_table())


class ReposeTestConfig(_Model):
    """Geometry and protocol of the lifting-cylinder test (SI units; defaults: the paper's)."""

    pipe_inner_diameter: float = Field(0.09, gt=0, description="m")
    pipe_height: float = Field(0.25, gt=0, description="m")
    fill_height: float = Field(0.15, gt=0, description="m of loose soil in the pipe")
    lift_speed: float = Field(0.0367, gt=0, description="m/s")
    cap_inner_diameter: float = Field(0.10, gt=0, description="m")
    cap_depth: float = Field(0.028, gt=0, description="m")
    particle_diameter: float = Field(0.008, gt=0, description="m, nominal")
    size_distribution: str = Field("normal", pattern="^(uniform|normal)$")
    size_min: float = Field(0.95, gt=0)
    size_max: float = Field(1.05, gt=0)
    fill_solid_fraction: float = Field(0.3, gt=0, le=0.36)
    fill_mode: Literal["trimmed", "loose"] = "loose"
    loose_solid_fraction: float = Field(
        0.55, gt=0, lt=0.74, description="of the loose column the 'loose' fill makes"
    )
    loose_drag: float = Field(
        98.1, ge=0, description="1/s of background drag while the loose fill settles"
    )
    settle_max_time: float = Field(1.5, gt=0, description="s")
    rest_max_time: float = Field(3.0, gt=0, description="s after the pipe is clear")
    rest_min_time: float = Field(0.5, ge=0, description="s after the pipe is clear")
    rest_speed: float = Field(0.005, gt=0, description="m/s: at rest below this 95th pct speed")
    central_radius: float | None = Field(None, gt=0, description="m; default one particle diameter")
    cone_r2: float = Field(0.95, gt=0, le=1)
    seed: int = 1

    @model_validator(mode="after")
    def _check(self):
        if self.size_min > self.size_max:
            raise InputError("test.size_min", self.size_min, f"<= test.size_max ({self.size_max})")
        if self.cap_inner_diameter <= self.pipe_inner_diameter:
            raise InputError(
                "test.cap_inner_diameter",
                self.cap_inner_diameter,
                f"> test.pipe_inner_diameter ({self.pipe_inner_diameter} m)",
            )
        if self.fill_height >= self.pipe_height:
            raise InputError(
                "test.fill_height", self.fill_height, f"< test.pipe_height ({self.pipe_height} m)"
            )
        if self.pipe_inner_diameter < 3 * self.particle_diameter * self.size_max:
            raise InputError(
                "test.particle_diameter",
                self.particle_diameter,
                "at most a third of test.pipe_inner_diameter",
            )
        return self


class ReposeScenario(_Model):
    """A lifting-cylinder scenario: the soil and the test."""

    name: str = "repose"
    soil: SoilConfig = SoilConfig()
    test: ReposeTestConfig = ReposeTestConfig()


def parse_model(model: type[BaseModel], data: dict, source: str = "scenario"):
    """Validate *data* into *model*; raise :class:`InputError` naming the first bad field
    (:func:`soilbin.config.validate`; *source* names a model-level error).

    Examples
    --------
    >>> parse_model(ReposeScenario, {"test": {"lift_speed": 0.05}}).test.lift_speed
    0.05
    >>> parse_model(ReposeScenario, {"test": {"lift_speed": -1}})
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: test.lift_speed = -1 is not allowed: must be greater than 0
    """
    return validate(model, data, source, nested=False)


def load_model_file(model: type[BaseModel], path: str | Path, overrides=()):
    """Read a TOML file, set its ``KEY=VALUE`` *overrides* (``--set``;
    :func:`soilbin.config.apply_overrides`) and validate it into *model* (see
    :func:`parse_model`)."""
    from soilbin.config import apply_overrides

    return parse_model(model, apply_overrides(read_toml(path), overrides), str(path))


@dataclass
class PileMeasure:
    """The pile left in the cap (m, degrees; heights above the floor).

    Attributes
    ----------
    pile_height : float
        Median of the highest particle tops in the central cells.
    angle_of_repose_deg : float or None
        Slope angle of the line fitted to the surface profile; None when no cone formed.
    cone_formed : bool
        Whether the straight line fits the profile (R² ≥ the threshold).
    profile_fit_r2 : float
        R² of that line (NaN when the flank has fewer than three bins).
    pile_particles, stray_particles : int
        Particles in the connected pile, and particles not connected to it.
    profile_radius, profile_height : list of float
        The surface profile: bin centres and highest tops.
    """

    pile_height: float
    angle_of_repose_deg: float | None
    cone_formed: bool
    profile_fit_r2: float
    pile_particles: int
    stray_particles: int
    profile_radius: list = field(default_factory=list)
    profile_height: list = field(default_factory=list)
    fit_intercept: float = math.nan
    fit_slope: float = math.nan


def find_connected_pile(positions, radii, floor_z, cap_radius, gap=0.05) -> np.ndarray:
    """Mask of the particles joined to the floor inside the cap through touching neighbours.

    Two particles are linked when the gap between their surfaces is at most *gap* × the mean
    diameter; a particle rests on the floor when its bottom is within that gap of *floor_z*.

    Examples
    --------
    >>> x = np.array([[0, 0, 0.004], [0, 0, 0.012], [0, 0, 0.05]])
    >>> find_connected_pile(x, np.full(3, 0.004), 0.0, 0.05).tolist()
    [True, True, False]
    """
    positions = np.asarray(positions, float)
    radii = np.asarray(radii, float)
    n = len(radii)
    if n == 0:
        return np.zeros(0, bool)
    tol = gap * 2.0 * float(radii.mean())
    tree = cKDTree(positions)
    pairs = tree.query_pairs(2.0 * float(radii.max()) + tol, output_type="ndarray")
    if len(pairs):
        dist = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
        pairs = pairs[dist <= radii[pairs[:, 0]] + radii[pairs[:, 1]] + tol]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    r_axis = np.hypot(positions[:, 0], positions[:, 1])
    grounded = (positions[:, 2] - radii <= floor_z + tol) & (r_axis <= cap_radius)
    return np.isin(labels, np.unique(labels[grounded]))


def measure_pile(
    positions,
    radii,
    floor_z: float = 0.0,
    cap_radius: float = 0.05,
    central_radius: float | None = None,
    cone_r2: float = 0.95,
) -> PileMeasure:
    """Pile height, surface profile and angle of repose of the particles on the floor.

    Parameters
    ----------
    positions : ndarray (N, 3)
        Particle centres, m, the pile's axis along z through x = y = 0.
    radii : ndarray (N,)
        m.
    floor_z : float
        Height of the floor, m (heights are reported above it).
    cap_radius : float
        Inner radius of the cap, m: the profile is fitted up to it.
    central_radius : float, optional
        Radius of the central region giving the height, m (default: one mean diameter).
    cone_r2 : float
        R² of the straight profile fit from which a cone (and an angle) is reported.

    Returns
    -------
    PileMeasure

    Examples
    --------
    A cone 40 mm tall with 30° flanks built of 2 mm spheres:

    >>> g = np.arange(-0.05, 0.05, 0.002)
    >>> x, y, z = (a.ravel() for a in np.meshgrid(g, g, np.arange(0.001, 0.05, 0.002)))
    >>> keep = z + 0.001 <= 0.04 - np.tan(np.radians(30)) * np.hypot(x, y)
    >>> m = measure_pile(np.c_[x, y, z][keep], np.full(keep.sum(), 0.001), central_radius=0.004)
    >>> round(m.pile_height, 3), round(m.angle_of_repose_deg)
    (0.038, 30)
    """
    positions = np.asarray(positions, float)
    radii = np.asarray(radii, float)
    if len(radii) == 0:
        raise InputError("particles", 0, "at least one particle on the floor")
    pile = find_connected_pile(positions, radii, floor_z, cap_radius)
    if not pile.any():
        raise InputError("particles", "none on the floor inside the cap", "a pile in the cap")
    x, y, z = positions[pile].T
    top = z + radii[pile] - floor_z
    d = 2.0 * float(radii.mean())
    central = d if central_radius is None else float(central_radius)

    cx, cy = np.floor(x / d).astype(np.int64), np.floor(y / d).astype(np.int64)
    cells: dict[tuple[int, int], float] = {}
    for key, t in zip(zip(cx.tolist(), cy.tolist(), strict=True), top.tolist(), strict=True):
        cells[key] = max(cells.get(key, -math.inf), t)
    central_tops = [
        t for (i, j), t in cells.items() if math.hypot((i + 0.5) * d, (j + 0.5) * d) <= central
    ]
    if not central_tops:  # the central region is smaller than one cell: nearest cell
        nearest = min(cells, key=lambda k: math.hypot((k[0] + 0.5) * d, (k[1] + 0.5) * d))
        central_tops = [cells[nearest]]
    height = float(np.median(central_tops))

    r = np.hypot(x, y)
    edges = np.arange(0.0, max(float(r.max()), cap_radius) + d, d)
    which = np.digitize(r, edges) - 1
    profile_r, profile_h = [], []
    for b in range(len(edges) - 1):
        sel = which == b
        if sel.any():
            profile_r.append(0.5 * (edges[b] + edges[b + 1]))
            profile_h.append(float(top[sel].max()))
    pr, ph = np.array(profile_r), np.array(profile_h)
    flank = (pr >= central) & (pr <= cap_radius)
    r2, slope, intercept = math.nan, math.nan, math.nan
    if flank.sum() >= 3 and np.ptp(ph[flank]) > 0:
        fit = stats.linregress(pr[flank], ph[flank])
        r2, slope, intercept = float(fit.rvalue**2), float(fit.slope), float(fit.intercept)
    cone = bool(np.isfinite(r2) and r2 >= cone_r2 and slope < 0)
    angle = float(np.degrees(np.arctan(-slope))) if cone else None
    return PileMeasure(
        pile_height=height,
        angle_of_repose_deg=angle,
        cone_formed=cone,
        profile_fit_r2=r2,
        pile_particles=int(pile.sum()),
        stray_particles=int((~pile).sum()),
        profile_radius=pr.tolist(),
        profile_height=ph.tolist(),
        fit_intercept=intercept,
        fit_slope=slope,
    )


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
    from soilbin.engine.factory import fill_box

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
    half = r_pipe - 0.01 * d_max
    box = fill_box(
        (-half, -half, 0.0), (half, half, fill_top), test.particle_diameter,
        soil.particle_density, 0, test.size_distribution, (test.size_min, test.size_max),
        seed=test.seed, method="random", solid_fraction=test.fill_solid_fraction,
    )  # fmt: skip
    inside = np.hypot(box.position[:, 0], box.position[:, 1]) + box.radius <= half
    return box.take(inside)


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
    threads : int, optional
        Engine threads.
    progress : bool, optional
        Progress bars (default: on a terminal).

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


def plot_pile(particles, test: ReposeTestConfig, pile: PileMeasure, path: str | Path) -> Path:
    """Side view of the pile: particles in a central slab (x–z), the cap, the surface profile
    and the fitted flank line; written to *path* (format from the suffix).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from soilbin.engine import Particles
    >>> p = Particles.from_spheres([[0, 0, 0.004], [0.008, 0, 0.004]], 0.004, 2000.0)
    >>> m = measure_pile(p.position, p.radius)
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "pile.png"
    >>> plot_pile(p, ReposeTestConfig(), m, out).exists()
    True
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    x, y, z = np.asarray(particles.position).T
    radius = np.asarray(particles.radius)
    slab = np.abs(y) <= 2.0 * float(radius.mean())
    r_cap = 0.5 * test.cap_inner_diameter
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    mm = 1e3
    circles = EllipseCollection(
        2 * radius[slab] * mm, 2 * radius[slab] * mm, 0.0, units="xy",
        offsets=np.c_[x[slab], z[slab]] * mm, offset_transform=ax.transData,
        facecolors="#b08850", edgecolors="#5a4020", linewidths=0.4,
    )  # fmt: skip
    ax.add_collection(circles)
    for side in (-1, 1):
        ax.plot([side * r_cap * mm] * 2, [0, test.cap_depth * mm], color="k", lw=2)
    ax.axhline(0.0, color="k", lw=1)
    pr = np.array(pile.profile_radius) * mm
    ph = np.array(pile.profile_height) * mm
    ax.plot(np.r_[-pr[::-1], pr], np.r_[ph[::-1], ph], "b.-", lw=1, label="surface profile")
    if pile.cone_formed:
        rr = np.linspace(0.0, r_cap, 20)
        line = (pile.fit_intercept + pile.fit_slope * rr) * mm
        ax.plot(rr * mm, line, "r--", label=f"angle of repose {pile.angle_of_repose_deg:.1f}°")
    ax.axhline(pile.pile_height * mm, color="g", ls=":",
               label=f"pile height {pile.pile_height * mm:.1f} mm")  # fmt: skip
    span = max(2.0 * r_cap, float(np.abs(x).max() + radius.max())) * mm
    ax.set_xlim(-span, span)
    ax.set_ylim(-2, max(pile.pile_height * 1.6, test.cap_depth * 2) * mm)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title("Lifting-cylinder pile, side view (|y| ≤ 1 diameter)", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def run_repose_scenario(
    scenario: ReposeScenario,
    out_dir: str | Path,
    source: str | Path | None = None,
    threads: int | None = None,
    progress: bool | None = None,
    overwrite: bool = False,
) -> tuple[Path, ReposeResult]:
    """Run a lifting-cylinder scenario into a run folder.

    The folder holds ``scenario.toml`` (a copy of *source* when given), ``metrics.json``,
    ``pile.json`` (the full measure and profile), ``particles.csv`` (the pile at rest) and
    ``figures/pile.png``; it appears only when complete.
    """
    import pandas as pd

    from soilbin.io.runfolder import run_test_in_folder

    def run(folder: Path) -> ReposeResult:
        final, result = run_lifting_cylinder(scenario.test, scenario.soil, threads, progress)
        table = pd.DataFrame(
            {"x": final.position[:, 0], "y": final.position[:, 1], "z": final.position[:, 2],
             "radius": final.radius}
        )  # fmt: skip
        table.to_csv(folder / "particles.csv", index=False)
        plot_pile(final, scenario.test, result.pile, folder / "figures" / "pile.png")
        return result

    return run_test_in_folder(scenario, run, "pile.json", out_dir, source, overwrite)
