"""Checks of whole jobs before their first time step, and what they will cost.

Each ``check_*`` function looks at a job the way the job would, without any DEM work, raises
:class:`~soilbin.errors.InputError` for the first problem found (the dotted scenario key, the
value, what is allowed) and otherwise returns an :class:`~soilbin.preflight.estimate.Estimate`
of its particles, time and memory. ``docs/input_checks.md`` lists the classes of bad input.

The tool's path is the pass's own arithmetic (:func:`soilbin.experiments.subsoiling.
simulate_pass`): it starts with its origin (the share tip) ``run.start_clearance`` before the
bed at ``tool.depth``, and stops once its rear has passed the analysis zone by two particle
diameters, or one diameter before the bin's end wall, whichever comes first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from soilbin.config import BedConfig, Scenario, SoilConfig, validate
from soilbin.errors import InputError
from soilbin.preflight.estimate import (
    BASIS,
    LOOSE_SETTLED_FRACTION,
    MEMORY_HEADROOM,
    SETTLE_MIN_TIME,
    SETTLED_SOLID_FRACTION,
    START_UP_BYTES,
    START_UP_S,
    Estimate,
    engine_rate,
    engine_threads,
    fill_count,
    in_parallel,
    in_sequence,
    machine_memory,
    mean_particle_volume,
    particle_bytes,
    settle_time,
)
from soilbin.preflight.files import (
    bed_file_meta,
    check_bed_matches,
    check_furrow_profile,
    tool_mesh,
)

MIN_PARTICLES_ACROSS = 5
"""Fewest nominal particle diameters across the bin's length, width and depth."""
MAX_TOOL_STEP = 0.1
"""Largest tool travel per time step, in smallest particle radii (larger: contacts tunnel)."""


def check_finite(data: dict, prefix: str = "") -> None:
    """Refuse an ``inf`` or ``nan`` anywhere in the nested tables *data* (TOML allows both, and
    a range such as ``> 0`` lets ``inf`` through).

    Examples
    --------
    >>> check_finite({"bed": {"length": float("inf")}})
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: bed.length = inf is not allowed: must be a finite number
    """
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            check_finite(value, f"{name}.")
        elif isinstance(value, list | tuple):
            flat = np.asarray(value, dtype=object).ravel().tolist()
            if any(isinstance(v, float) and not math.isfinite(v) for v in flat):
                raise InputError(name, list(value), "finite numbers (no inf or nan)")
        elif isinstance(value, float) and not math.isfinite(value):
            raise InputError(name, value, "a finite number")


def _check_memory(estimate: Estimate, limit: float | None, field: str, value, what: str) -> None:
    total = machine_memory() if limit is None else limit
    if estimate.peak_memory_bytes <= MEMORY_HEADROOM * total:
        return
    particles = max(estimate.particles_filled, estimate.particles_kept)
    raise InputError(field, value, f"small enough for {what} to fit in this machine's memory: "
                     f"{particles:.3g} particles need about "
                     f"{estimate.peak_memory_bytes / 2**30:.3g} GiB ({BASIS}), more than "
                     f"{MEMORY_HEADROOM:.0%} of its {total / 2**30:.3g} GiB")  # fmt: skip


def time_step(soil: SoilConfig, diameter: float, size_min: float, requested: float | None = None,
              field: str = "run.dt") -> float:  # fmt: skip
    """The engine's time step for the smallest particles of a fill (s): its default, or
    *requested* once checked against the stable limit.

    Examples
    --------
    >>> from soilbin.config import SoilConfig
    >>> round(time_step(SoilConfig(), 0.008, 0.95) * 1e5, 1)
    4.7
    >>> time_step(SoilConfig(), 0.008, 0.95, requested=1e-3)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: run.dt = 0.001 is not allowed: must be in (0, 0.000118] s ...
    """
    from soilbin.engine.timestep import choose_time_step
    from soilbin.materials import STEEL

    radius = np.array([0.5 * diameter * size_min])
    mass = soil.particle_density * 4.0 / 3.0 * np.pi * radius**3
    try:
        step = choose_time_step(radius, mass, np.zeros(1, np.int64), [STEEL],
                                soil.material_table(), requested=requested)  # fmt: skip
    except InputError as exc:
        raise InputError(field, requested, exc.allowed) from None
    return step.dt


def _bed_name(key: str) -> str:
    return f"bed.{key}"


def _packing_names(prefix: str):
    def name(key: str) -> str:
        key = {"length": "container_length", "width": "container_width"}.get(key, key)
        return f"{prefix}test.{key}"

    return name


@dataclass(frozen=True)
class _BedPlan:
    """What preparing a bed will hold and cost."""

    kept: int
    dt: float
    estimate: Estimate


def _plan_bed(bed: BedConfig, threads: int | None, name=_bed_name, fill: bool = True) -> _BedPlan:
    """What preparing *bed* holds and costs; *fill*: check that the fill can make the bed."""
    d = bed.particle_diameter
    for key in ("width", "depth", "length"):
        size = getattr(bed, key)
        if size < MIN_PARTICLES_ACROSS * d:
            raise InputError(
                name("particle_diameter"), d,
                f"at most {size / MIN_PARTICLES_ACROSS:.4g} m ({name(key)} / "
                f"{MIN_PARTICLES_ACROSS}): the bed must hold at least {MIN_PARTICLES_ACROSS} "
                f"particles across its {key} ({size:g} m is {size / d:.2g} particle diameters)",
            )  # fmt: skip
    sizes = (bed.size_min, bed.size_max)
    top = bed.fill_top
    lo = (0.0, -0.5 * bed.width, -bed.depth)
    hi = (bed.length, 0.5 * bed.width, -bed.depth + top)
    filled = fill_count(lo, hi, d, sizes, bed.fill_solid_fraction)
    volume = mean_particle_volume(d, sizes)
    # the bulk of the settled fill, at its loosest; its top particles stand about half a
    # particle above it, where the preparation measures the settled height
    loosest = LOOSE_SETTLED_FRACTION[bed.soil.rolling_model]
    settled = filled * volume / (bed.length * bed.width * loosest)
    needed = bed.depth
    if fill and settled < needed:
        field = bed.fill_field
        current = getattr(bed, field)
        raise InputError(
            name(field), current,
            f"at least about {current * needed / max(settled, 1e-12):.3g} so that the fill "
            f"settles above {name('depth')} ({bed.depth:g} m): the {filled} particles filled "
            f"settle to about {settled:.3g} m even at a loose solid fraction of "
            f"{loosest}",
        )  # fmt: skip
    settled_fraction = SETTLED_SOLID_FRACTION[bed.soil.rolling_model]
    kept = min(filled, int(bed.length * bed.width * bed.depth * settled_fraction / volume))
    dt = time_step(bed.soil, d, bed.size_min)
    settle = settle_time(top, bed.settle_max_time)
    settle_max = bed.settle_max_time
    if bed.protocol == "surcharge":  # pressing, then holding the load until settled
        settle += min(2 * SETTLE_MIN_TIME, 2 * bed.settle_max_time)
        settle_max += 2 * bed.settle_max_time
    steps = (filled * settle + kept * bed.relax_time) / dt
    steps_max = (filled * settle_max + kept * max(bed.relax_time, bed.relax_max_time)) / dt
    n_threads = engine_threads(threads)
    rate = engine_rate(n_threads, bed.soil.rolling_model)
    estimate = Estimate(
        particles_filled=filled, particles_kept=kept, particle_steps=steps,
        wall_time_s=START_UP_S + steps / rate, wall_time_max_s=START_UP_S + steps_max / rate,
        peak_memory_bytes=START_UP_BYTES + particle_bytes(bed.soil.rolling_model) * filled,
        threads=n_threads,
    )  # fmt: skip
    return _BedPlan(kept, dt, estimate)


def check_bed(bed: BedConfig, threads: int | None = None,
              memory_limit: float | None = None) -> Estimate:  # fmt: skip
    """Check a ``[bed]`` table before its preparation (``soilbin bed prepare``) and estimate
    the preparation.

    Parameters
    ----------
    bed : BedConfig
    threads : int, optional
        Engine threads (default: every core).
    memory_limit : float, optional
        Bytes the job may use (default: this machine's memory; ``math.inf`` skips the check).

    Returns
    -------
    Estimate

    Examples
    --------
    >>> from soilbin.config import BedConfig
    >>> check_bed(BedConfig(length=1.0, width=0.4, depth=0.15, particle_diameter=0.012,
    ...                     fill_height=0.54)).particles_filled
    66393
    >>> check_bed(BedConfig(width=0.02))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: bed.particle_diameter = 0.008 is not allowed: must be at most ...
    """
    check_finite(bed.model_dump(), "bed.")
    plan = _plan_bed(bed, threads)
    _check_memory(plan.estimate, memory_limit, "bed.particle_diameter", bed.particle_diameter,
                  "the bed")  # fmt: skip
    return plan.estimate


@dataclass(frozen=True)
class _ScenarioPlan:
    """The bed preparation (None with a prepared bed) and the pass, estimated apart."""

    preparation: Estimate | None
    tool_pass: Estimate


def _plan_scenario(scenario: Scenario, bed_file=None, threads: int | None = None) -> _ScenarioPlan:
    from soilbin.experiments.subsoiling import SETTLE_AFTER

    check_finite(scenario.model_dump())
    bed, tool, run = scenario.bed, scenario.tool, scenario.run
    if run.backend != "cpu":  # a GPU run where no GPU can run it stops here, in one line
        from soilbin.engine.backend import check_backend

        check_backend(run.backend)
    # a reused bed is already made: how its fill was chosen no longer matters
    plan = _plan_bed(bed, threads if threads is not None else run.threads, fill=bed_file is None)
    kept, dt = plan.kept, plan.dt
    if bed_file is not None:
        meta = bed_file_meta(bed_file)
        check_bed_matches(meta, bed, bed_file)
        kept = int(meta["report"].get("particles_kept", kept))
        dt = float(meta["engine"].get("dt", dt))
    mesh = tool_mesh(tool)
    _check_tool_in_bin(scenario, mesh)
    x0, x_stop = _check_analysis(scenario, mesh)
    if run.dt is not None:
        dt = time_step(bed.soil, bed.particle_diameter, bed.size_min, requested=run.dt)
    r_min = 0.5 * bed.particle_diameter * bed.size_min
    if tool.speed * dt > MAX_TOOL_STEP * r_min:
        raise InputError("tool.speed", tool.speed,
                         f"at most {MAX_TOOL_STEP * r_min / dt:.3g} m/s: the tool may move at "
                         f"most {MAX_TOOL_STEP:g} of the smallest particle radius "
                         f"({r_min:.3g} m) per time step (Δt = {dt:.3g} s)")  # fmt: skip
    duration = (0.9 * run.start_clearance + (x_stop - x0)) / tool.speed + SETTLE_AFTER
    steps = kept * duration / dt
    n_threads = plan.estimate.threads
    rate = engine_rate(n_threads, bed.soil.rolling_model)
    # the bed's state is held beside the engine's own copy during the pass
    tool_pass = Estimate(
        particles_filled=0, particles_kept=kept, particle_steps=steps,
        wall_time_s=START_UP_S + steps / rate, wall_time_max_s=START_UP_S + steps / rate,
        peak_memory_bytes=START_UP_BYTES + 2 * particle_bytes(bed.soil.rolling_model) * kept,
        threads=n_threads,
    )  # fmt: skip
    return _ScenarioPlan(None if bed_file is not None else plan.estimate, tool_pass)


def _check_tool_in_bin(scenario: Scenario, mesh) -> None:
    """The tool fits the bin's width, sits inside it, and works between surface and floor."""
    bed, tool = scenario.bed, scenario.tool
    d = bed.particle_diameter
    (_, y_lo, z_lo), (x_hi, y_hi, z_hi) = np.asarray(mesh.bounds, float)
    tool_field, tool_value = ("tool.mesh_file", tool.mesh_file) if tool.kind == "mesh" else (
        "tool.kind", tool.kind)  # fmt: skip
    width = y_hi - y_lo
    if width + 2 * d > bed.width:
        raise InputError("bed.width", bed.width,
                         f"more than the tool's width ({width:.4g} m) + a particle diameter on "
                         f"each side ({2 * d:g} m)")  # fmt: skip
    inner = 0.5 * bed.width - d
    if y_lo < -inner or y_hi > inner:
        raise InputError(tool_field, tool_value,
                         f"a tool inside the bin: its lateral extent ({y_lo:.4g} to "
                         f"{y_hi:.4g} m about its origin) must lie within ±{inner:.4g} m (a "
                         "particle diameter from the side walls): centre it on y = 0")  # fmt: skip
    if tool.depth < z_lo + d:
        raise InputError("tool.depth", tool.depth,
                         f"at least {z_lo + d:.4g} m: the tool's lowest point must be at least "
                         f"a particle diameter ({d:g} m) below the surface")  # fmt: skip
    deepest = bed.depth - d + z_lo
    if tool.depth > deepest:
        raise InputError("tool.depth", tool.depth,
                         f"at most {deepest:.4g} m: the tool's lowest point must stay a "
                         f"particle diameter ({d:g} m) above the bin floor (bed.depth = "
                         f"{bed.depth:g} m)")  # fmt: skip
    if tool.depth >= z_hi:
        raise InputError("tool.depth", tool.depth,
                         f"less than the tool's height ({z_hi:.4g} m), so that the tool "
                         "reaches above the surface")  # fmt: skip
    if x_hi > scenario.run.start_clearance + 1e-9:
        raise InputError("run.start_clearance", scenario.run.start_clearance,
                         f"at least {x_hi:.4g} m: the tool reaches {x_hi:.4g} m ahead of its "
                         "origin (the share tip) and would start inside the bed")  # fmt: skip


def _check_analysis(scenario: Scenario, mesh) -> tuple[float, float]:
    """The zone and the density box lie in the bed, the travel crosses the zone, the draft
    window lies on the travel; returns the tool's start and stop x (m)."""
    from soilbin.experiments.subsoiling import analysis_zone, density_box

    bed, a, run = scenario.bed, scenario.analysis, scenario.run
    length, d = bed.length, bed.particle_diameter
    zone = analysis_zone(scenario)
    if a.zone_start is None and a.zone_length > length:
        raise InputError(
            "analysis.zone_length",
            a.zone_length,
            f"at most bed.length ({length:g} m): the zone lies inside the bed",
        )
    if a.zone_start is not None and not 0.0 <= a.zone_start <= length - a.zone_length:
        raise InputError("analysis.zone_start", a.zone_start,
                         f"in [0, {length - a.zone_length:.4g}] m: the zone "
                         f"({a.zone_length:g} m long) lies inside the bed (x from 0 to "
                         f"{length:g} m)")  # fmt: skip
    box = density_box(scenario)
    inside = (box.x_min >= -1e-9 and box.x_max <= length + 1e-9
              and box.y_min >= -0.5 * bed.width - 1e-9 and box.y_max <= 0.5 * bed.width + 1e-9
              and box.z_min >= -bed.depth - 1e-9)  # fmt: skip
    if not inside:
        raise InputError("analysis.density_box", list(a.density_box),
                         f"a box inside the bed: x in [0, {length:g}], y in "
                         f"[{-0.5 * bed.width:g}, {0.5 * bed.width:g}], z in "
                         f"[{-bed.depth:g}, 0] m")  # fmt: skip
    tool_length = float(-mesh.bounds[0, 0])  # how far the tool reaches behind its tip
    end_wall = length - d
    if zone.x_max + tool_length > end_wall + 1e-9:
        _refuse_short_travel(scenario, zone.x_max, tool_length)
    x0 = -run.start_clearance
    x_stop = min(zone.x_max + tool_length + 2 * d, end_wall)
    start = zone.x_min if a.draft_start is None else a.draft_start
    end = zone.x_max if a.draft_end is None else a.draft_end
    travel = f"on the tool's travel, x from {x0:.4g} to {x_stop:.4g} m"
    if a.draft_start is not None and not x0 <= start < end:
        raise InputError("analysis.draft_start", start, f"in [{x0:.4g}, {end:.4g}) m: {travel}, "
                         "before the draft window's end")  # fmt: skip
    if a.draft_end is not None and not start < end <= x_stop:
        raise InputError("analysis.draft_end", end, f"in ({start:.4g}, {x_stop:.4g}] m: "
                         f"{travel}, after the draft window's start")  # fmt: skip
    if a.furrow_profile is not None:
        check_furrow_profile(a.furrow_profile)
    return x0, x_stop


def _refuse_short_travel(scenario: Scenario, zone_end: float, tool_length: float) -> None:
    bed, a = scenario.bed, scenario.analysis
    d = bed.particle_diameter
    why = (
        f"the tool ({tool_length:.4g} m from share tip to rear) must pass the zone's end and "
        f"stop a particle diameter before the bin's end wall (x = {bed.length - d:.4g} m)"
    )
    latest_end = bed.length - d - tool_length
    if a.zone_start is None:
        longest = 2 * latest_end - bed.length  # the zone is centred on the bed
        if longest > 0:
            raise InputError("analysis.zone_length", a.zone_length,
                             f"at most {longest:.4g} m: {why}; or a bed.length of at least "
                             f"{a.zone_length + 2 * (tool_length + d):.4g} m")  # fmt: skip
        needed = a.zone_length + 2 * (tool_length + d)
    else:
        if latest_end - a.zone_length >= 0:
            raise InputError(
                "analysis.zone_start",
                a.zone_start,
                f"at most {latest_end - a.zone_length:.4g} m: {why}",
            )
        needed = a.zone_start + a.zone_length + tool_length + d
    raise InputError("bed.length", bed.length, f"at least {needed:.4g} m: {why}")


def check_scenario(
    scenario: Scenario, bed_file=None, memory_limit: float | None = None
) -> Estimate:
    """Check a soil-bin run (``soilbin run``) and everything it names before any DEM work, and
    estimate it (the bed preparation, unless *bed_file* gives the bed, and the tool pass).

    Parameters
    ----------
    scenario : Scenario
    bed_file : path, optional
        A prepared bed to reuse (``--bed``): checked to be a current soilbin bed of this
        scenario's bin, particles and soil, read without its arrays.
    memory_limit : float, optional
        Bytes the run may use (default: this machine's memory; ``math.inf`` skips the check).

    Returns
    -------
    Estimate

    Examples
    --------
    >>> from soilbin.config import parse_scenario
    >>> e = check_scenario(parse_scenario({}))
    >>> e.particles_filled > e.particles_kept > 500_000
    True
    >>> check_scenario(parse_scenario({"tool": {"depth": 0.248}}))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: tool.depth = 0.248 is not allowed: must be at most 0.242 m: ...
    """
    plan = _plan_scenario(scenario, bed_file)
    if plan.preparation is None:
        estimate = plan.tool_pass
        field, value = "--bed", str(bed_file)
    else:
        estimate = in_sequence(plan.preparation, plan.tool_pass)
        field, value = "bed.particle_diameter", scenario.bed.particle_diameter
    _check_memory(estimate, memory_limit, field, value, "the run")
    return estimate


def check_comparison(scenario: Scenario, tools: dict[str, dict], bed_file=None,
                     memory_limit: float | None = None) -> Estimate:  # fmt: skip
    """Check a comparison of *tools* (name → ``[tool]`` overrides) on one bed (``soilbin
    demo``) and estimate it: one bed, then one pass per tool.

    Examples
    --------
    >>> from soilbin.config import parse_scenario
    >>> demo = parse_scenario({"bed": {"length": 1.0, "width": 0.4, "depth": 0.15,
    ...     "particle_diameter": 0.012, "protocol": "surcharge", "surcharge_fill_height": 0.42},
    ...     "tool": {"depth": 0.12}, "analysis": {"zone_length": 0.3}})
    >>> e = check_comparison(demo, {"a": {"kind": "bioinspired"}, "b": {"kind": "conventional"}})
    >>> e.particles_filled
    51287
    """
    plans = []
    for overrides in tools.values():
        data = scenario.model_dump()
        data["tool"] = {**data["tool"], **overrides}
        plans.append(_plan_scenario(validate(Scenario, data), bed_file))
    parts = [p.tool_pass for p in plans]
    if plans[0].preparation is not None:
        parts.insert(0, plans[0].preparation)
    estimate = in_sequence(*parts)
    _check_memory(estimate, memory_limit, "bed.particle_diameter",
                  scenario.bed.particle_diameter, "the comparison")  # fmt: skip
    return estimate


def check_repose(scenario, threads: int | None = None, memory_limit: float | None = None,
                 prefix: str = "") -> Estimate:  # fmt: skip
    """Check a lifting-cylinder scenario (``soilbin repose``) and estimate it.

    Parameters
    ----------
    scenario : soilbin.config.ReposeScenario
    threads : int, optional
        Engine threads (default: every core).
    memory_limit : float, optional
        Bytes the test may use (default: this machine's memory; ``math.inf`` skips the check).
    prefix : str
        Where the test's table sits in a larger file (``repose.`` in a calibration).

    Examples
    --------
    >>> from soilbin.config import ReposeScenario
    >>> check_repose(ReposeScenario(), threads=1).particles_filled > 1000
    True
    """
    check_finite(scenario.model_dump(), prefix)
    t, soil = scenario.test, scenario.soil
    test = f"{prefix}test."
    d = t.particle_diameter
    r_cap = 0.5 * t.cap_inner_diameter
    if t.central_radius is not None and t.central_radius >= r_cap:
        raise InputError(f"{test}central_radius", t.central_radius,
                         f"less than the cap's inner radius ({r_cap:g} m): the angle of repose "
                         "is fitted between the two")  # fmt: skip
    if t.rest_min_time > t.rest_max_time:
        raise InputError(
            f"{test}rest_min_time",
            t.rest_min_time,
            f"at most {test}rest_max_time ({t.rest_max_time:g} s)",
        )
    sizes = (t.size_min, t.size_max)
    r_pipe, d_max = 0.5 * t.pipe_inner_diameter, d * t.size_max
    if t.fill_mode == "loose":  # the arithmetic of soilbin.experiments.repose's pipe fill
        fill_top = t.fill_height * t.loose_solid_fraction / t.fill_solid_fraction / (math.pi / 4)
    else:
        fill_top = 1.15 * t.fill_height * 0.85 / t.fill_solid_fraction
    half = r_pipe - 0.01 * d_max
    filled = int(math.pi / 4 * fill_count((-half, -half, 0.0), (half, half, fill_top), d, sizes,
                                          t.fill_solid_fraction))  # fmt: skip
    volume = mean_particle_volume(d, sizes)
    kept = filled
    if t.fill_mode == "trimmed":
        kept = min(filled, int(math.pi * r_pipe**2 * t.fill_height
                               * SETTLED_SOLID_FRACTION[soil.rolling_model] / volume))  # fmt: skip
    dt = time_step(soil, d, t.size_min)
    lift = (t.fill_height + 1.5 * d_max) / t.lift_speed
    settle = settle_time(fill_top, t.settle_max_time)
    rest = 0.5 * (t.rest_min_time + t.rest_max_time)
    steps = (filled * settle + kept * (lift + rest)) / dt
    steps_max = (filled * t.settle_max_time + kept * (lift + t.rest_max_time)) / dt
    n_threads = engine_threads(threads)
    rate = engine_rate(n_threads, soil.rolling_model)
    estimate = Estimate(
        particles_filled=filled, particles_kept=kept, particle_steps=steps,
        wall_time_s=START_UP_S + steps / rate, wall_time_max_s=START_UP_S + steps_max / rate,
        peak_memory_bytes=START_UP_BYTES + particle_bytes(soil.rolling_model) * filled,
        threads=n_threads,
    )  # fmt: skip
    _check_memory(estimate, memory_limit, f"{test}particle_diameter", d, "the test")
    return estimate


def check_packing(scenario, threads: int | None = None, memory_limit: float | None = None,
                  prefix: str = "") -> Estimate:  # fmt: skip
    """Check a packing-density scenario (``soilbin packing``) and estimate it: the container's
    bed is prepared like the bin's, so the bed's checks apply under the ``[test]`` names.

    Parameters
    ----------
    scenario : soilbin.config.PackingScenario
    threads, memory_limit, prefix
        As for :func:`check_repose` (the prefix is ``packing.`` in a calibration).

    Examples
    --------
    >>> from soilbin.config import PackingScenario
    >>> check_packing(PackingScenario(), threads=1).particles_kept > 1000
    True
    """
    check_finite(scenario.model_dump(), prefix)
    bed = scenario.test.bed_config().model_copy(update={"soil": scenario.soil})
    name = _packing_names(prefix)
    estimate = _plan_bed(bed, threads, name).estimate
    _check_memory(estimate, memory_limit, name("particle_diameter"),
                  scenario.test.particle_diameter, "the test")  # fmt: skip
    return estimate


def _check_workers(estimate: Estimate, one: Estimate, limit: float | None, workers: int,
                   field: str) -> None:  # fmt: skip
    total = machine_memory() if limit is None else limit
    if estimate.peak_memory_bytes <= MEMORY_HEADROOM * total:
        return
    fit = max(1, int(MEMORY_HEADROOM * total // one.peak_memory_bytes))
    raise InputError(field, workers, f"at most {fit}: each process needs up to about "
                     f"{one.peak_memory_bytes / 2**30:.3g} GiB ({BASIS}), {workers} at once "
                     f"more than {MEMORY_HEADROOM:.0%} of this machine's "
                     f"{total / 2**30:.3g} GiB")  # fmt: skip


def check_calibration(config, workers: int | None = None,
                      memory_limit: float | None = None) -> Estimate:  # fmt: skip
    """Check a calibration (``soilbin calibrate``): every virtual test it may run — both ends of
    the friction search and every point of the packing design — and estimate it on *workers*
    processes of one thread.

    Parameters
    ----------
    config : soilbin.calibration.calibrate.CalibrationConfig
    workers : int, optional
        Processes (default: ``config.workers``, else every core).
    memory_limit : float, optional
        Bytes the calibration may use (default: this machine's memory).

    Examples
    --------
    >>> from soilbin.calibration.calibrate import CalibrationConfig
    >>> check_calibration(CalibrationConfig(), workers=2).processes
    2
    """
    from soilbin.calibration.doe import face_centred_ccd
    from soilbin.config import PackingScenario, ReposeScenario

    check_finite(config.model_dump())
    n_workers = int(workers or config.workers or engine_threads(None))
    field = "--workers" if workers or not config.workers else "workers"
    unlimited = math.inf
    friction: list[Estimate] = []
    if config.repose is not None:
        r = config.repose
        for end in ("low", "high"):
            data = {**config.soil.model_dump(), r.search: getattr(r, end)}
            try:
                soil = validate(SoilConfig, data, "soil")
            except InputError as exc:
                raise InputError(f"repose.{end}", getattr(r, end), exc.allowed) from None
            scenario = ReposeScenario(soil=soil, test=r.test)
            friction.append(check_repose(scenario, 1, unlimited, prefix="repose."))
    packing: list[Estimate] = []
    p = config.packing
    design = face_centred_ccd(dict(p.factors), center_points=p.center_points)
    for _, row in design.iterrows():
        data = {**config.soil.model_dump(), **{k: float(row[k]) for k in p.factors}}
        soil = validate(SoilConfig, data, "soil")
        scenario = PackingScenario(soil=soil, test=p.test)
        packing.append(check_packing(scenario, 1, unlimited, prefix="packing."))
    parts: list[Estimate] = []
    if friction:  # both ends at once, then one evaluation at a time
        ends = in_parallel(friction, n_workers)
        longest = max(friction, key=lambda e: e.wall_time_max_s)
        more = max(0, config.repose.max_evaluations - 2)
        parts += [ends, *[replace(longest, processes=1)] * more]
    design_part = in_parallel(packing, n_workers)
    confirmation = max(packing, key=lambda e: e.wall_time_max_s)
    if p.confirm_test is not None:  # the confirmation at the bin's size: every design corner
        confirmations = []
        for _, row in design.iterrows():
            data = {**config.soil.model_dump(), **{k: float(row[k]) for k in p.factors}}
            scenario = PackingScenario(soil=validate(SoilConfig, data, "soil"),
                                       test=p.confirm_test)  # fmt: skip
            confirmations.append(check_packing(scenario, 1, unlimited,
                                               prefix="packing.confirm_"))  # fmt: skip
        confirmation = max(confirmations, key=lambda e: e.wall_time_max_s)
        packing += confirmations
    rounds = config.max_iterations  # each round may confirm and check the pile again
    parts += [design_part, *[confirmation] * rounds]
    estimate = replace(in_sequence(*parts), peak_memory_bytes=max(e.peak_memory_bytes
                       for e in parts), processes=design_part.processes)  # fmt: skip
    one = max(friction + packing, key=lambda e: e.peak_memory_bytes)
    _check_memory(one, memory_limit, "packing.test.particle_diameter", p.test.particle_diameter,
                  "one virtual test")  # fmt: skip
    _check_workers(estimate, one, memory_limit, n_workers, field)
    return estimate


def check_study(study, workers: int | None = None, scheduler: str | None = None,
                runner: str | None = None, bed_preparer: str | None = None,
                memory_limit: float | None = None) -> Estimate | None:  # fmt: skip
    """Check every bed and every run of a study before its first run, and estimate it.

    Only soilbin's own bed preparer and runner are understood: a study of other functions
    (``runner``, ``bed_preparer``) has its beds or runs left to them, and with neither of
    soilbin's there is nothing to check or estimate (None). On a remote *scheduler* the
    workers' memory is not this machine's, and is not checked.

    Parameters
    ----------
    study : soilbin.studies.spec.Study
    workers : int, optional
        Processes of the local cluster (default: every core; one with ``"synchronous"``).
    scheduler : str, optional
        As :func:`soilbin.studies.runner.run_study` takes it.
    runner, bed_preparer : str, optional
        Overrides of the study's functions.
    memory_limit : float, optional
        Bytes the study may use (default: this machine's memory).

    Examples
    --------
    >>> from soilbin.studies.spec import expand_study
    >>> study = expand_study({"base": {"tool": {"depth": 0.2}},
    ...                       "axes": {"tool.depth": [0.1, 0.3]}})
    >>> check_study(study, workers=1)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: tool.depth = 0.3 is not allowed: ... (study run depth=0.3)
    """
    from soilbin.config import parse_scenario
    from soilbin.studies.spec import DEFAULT_BED_PREPARER, DEFAULT_RUNNER

    synchronous = scheduler == "synchronous"
    n_workers = 1 if synchronous else int(workers or engine_threads(None))
    threads = None if synchronous else 1  # local workers run one engine thread each
    if scheduler is not None and not synchronous:
        memory_limit = math.inf
    parts: list[tuple[str, float, Estimate]] = []  # run name, particle diameter, estimate
    if (bed_preparer or study.bed_preparer) == DEFAULT_BED_PREPARER:
        for bed in study.beds.values():
            name = next(r.name for r in study.runs if r.bed_id == bed.id)
            try:
                config = validate(BedConfig, bed.parameters, "bed")
                check_finite(config.model_dump(), "bed.")
                plan = _plan_bed(config, threads)
            except InputError as exc:
                raise _in_run(exc, name) from None
            parts.append((name, config.particle_diameter, plan.estimate))
    if (runner or study.runner) == DEFAULT_RUNNER:
        for run in study.runs:
            try:
                scenario = parse_scenario(run.scenario)
                plan = _plan_scenario(scenario, threads=threads)
            except InputError as exc:
                raise _in_run(exc, run.name) from None
            parts.append((run.name, scenario.bed.particle_diameter, plan.tool_pass))
    if not parts:
        return None
    name, diameter, one = max(parts, key=lambda p: p[2].peak_memory_bytes)
    try:
        _check_memory(one, memory_limit, "bed.particle_diameter", diameter, "one run")
    except InputError as exc:
        raise _in_run(exc, name) from None
    estimate = in_parallel([p[2] for p in parts], n_workers)
    _check_workers(estimate, one, memory_limit, n_workers, "--workers")
    return estimate


def _in_run(exc: InputError, name: str) -> InputError:
    return InputError(exc.field, exc.value, f"{exc.allowed} (study run {name})")
