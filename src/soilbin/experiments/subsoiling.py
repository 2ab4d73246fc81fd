"""The subsoiling pass: a tool pulled through a prepared bed at a depth, speed and rake angle,
recorded and measured the way the paper measures it (§2.4–2.6).

The pass continues the prepared bed's engine state with the tool added. The tool (share tip at
its origin, travel +x) starts ``run.start_clearance`` before the bed at depth ``tool.depth``,
moves at ``tool.speed`` and stops once its rear has passed the analysis zone. Three frames are
kept: *before*, just before the tool touches the bed (its velocities are the bed's background
motion, whose largest speed in the zone is the paper's disturbance threshold); *end*, when the
tool stops (the paper's "immediately after the run": particles faster than the threshold then
are disturbed, ``analysis.disturbed_by = "end"``); and *after*, ``SETTLE_AFTER`` s later, at
rest, for the surface, the lattice and the density. Each particle's peak speed between before
and end is tracked too (``disturbed_by = "peak"``).
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from soilbin.analysis.frames import AnalysisZone, ParticleFrame
from soilbin.analysis.metrics import TillageAnalysis, analyse_tillage
from soilbin.analytic.godwin_odogherty import godwin_odogherty_draft
from soilbin.analytic.wedge import SoilStrength
from soilbin.config import SHANK_DIMENSIONS, Scenario, ToolConfig, dump_scenario
from soilbin.engine.backend import make_simulation
from soilbin.engine.diagnostics import OVERLAP_RATIO_WARNING
from soilbin.engine.freezing import Freezing
from soilbin.engine.walls import Motion, TriangleMesh, box_walls
from soilbin.errors import InputError
from soilbin.experiments.bed import (
    BED_FILE,
    PREPARATION_FILE,
    Bed,
    load_bed,
    prepare_bed,
    save_bed,
)
from soilbin.io.checkpoint import load_checkpoint, save_checkpoint
from soilbin.io.runfolder import run_folder, write_metrics, write_time_series_csv
from soilbin.io.snapshots import SnapshotWriter
from soilbin.materials import STEEL
from soilbin.progress import task_progress

SETTLE_AFTER = 0.15  # s of rest after the tool stops, before the after-state
TOOL = "tool"
MODEL_RANGE_INTERVAL = 0.01  # s between samples of the overlaps and coordination numbers
#: Tool depths short of the bin's end wall where the draft stops being collected: nearer, the
#: wall raises it (benchmarks/RESULTS.md, "Demo": in a 2.4 m bin both shanks' drafts stay
#: flat to their stops 5.5–6 depths short of the wall; in the 1.9 m bin the conventional's
#: rose over its last 0.3 m, to a stop 1.3 depths short of it).
END_WALL_DEPTHS = 5.0
log = logging.getLogger("soilbin")


def build_tool(tool: ToolConfig) -> trimesh.Trimesh:
    """The tool mesh in metres, share tip at the origin, travel +x, z up; a built shank has
    the scenario's dimensions (``[tool.share]``, ``shank_*``), and a dimension the builder
    refuses is an :class:`InputError` naming its ``tool.`` key.

    Examples
    --------
    >>> from soilbin.config import ToolConfig
    >>> mesh = build_tool(ToolConfig(kind="conventional"))
    >>> bool(mesh.is_watertight), round(float(mesh.bounds[0, 2]), 6)
    (True, 0.0)
    >>> build_tool(ToolConfig(kind="conventional", shank_length=0.05))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: tool.shank_length = 0.05 is not allowed: must be above the ...
    """
    from soilbin import geometry

    try:
        if tool.kind == "conventional":
            mesh = geometry.build_conventional_shank(
                rake_angle_deg=tool.rake_angle_deg, **tool.shank_keywords()
            )
        elif tool.kind == "bioinspired":
            mesh = geometry.build_bioinspired_shank(
                rake_angle_deg=tool.rake_angle_deg, profile=tool.profile, **tool.shank_keywords()
            )
        else:
            mesh = geometry.load_tool_mesh(tool.mesh_file, units=tool.mesh_units)
    except InputError as exc:
        if exc.field.split(".")[0] not in SHANK_DIMENSIONS:
            raise
        raise InputError(f"tool.{exc.field}", exc.value, exc.allowed) from None
    if tool.scale != 1.0:
        mesh = mesh.copy()
        mesh.apply_scale(tool.scale)
    return mesh


def analysis_zone(scenario: Scenario) -> AnalysisZone:
    """The analysis zone (the paper's Figure 8): ``zone_length`` along travel (default: centred
    on the bed), the bed's width, and the disturbance layers' depth (``layers`` ×
    ``layer_depth``, 225 mm by default) cut at the floor. It does not follow the tool depth,
    so every run of a depth sweep is measured in the same box."""
    bed, a = scenario.bed, scenario.analysis
    start = a.zone_start if a.zone_start is not None else 0.5 * (bed.length - a.zone_length)
    return AnalysisZone(
        x_min=start,
        x_max=start + a.zone_length,
        y_min=-0.5 * bed.width,
        y_max=0.5 * bed.width,
        z_min=-min(a.layers * a.layer_depth, bed.depth),
        z_max=0.0,
    )


def draft_detection_end(scenario: Scenario) -> float:
    """How far along the bin (m) the steady-state detector reads the draft: to the tool's stop,
    but no nearer the end wall than ``END_WALL_DEPTHS`` tool depths, and at least to the
    analysis zone's end.

    Examples
    --------
    >>> from soilbin.config import parse_scenario
    >>> s = {"tool": {"depth": 0.12}, "analysis": {"zone_start": 0.9, "zone_length": 0.6}}
    >>> draft_detection_end(parse_scenario({**s, "bed": {"length": 1.9}}))  # the zone's end
    1.5
    >>> round(draft_detection_end(parse_scenario({**s, "bed": {"length": 2.4}})), 6)
    1.8
    """
    zone = analysis_zone(scenario)
    return max(zone.x_max, scenario.bed.length - END_WALL_DEPTHS * scenario.tool.depth)


def layer_edges(scenario: Scenario) -> tuple[float, ...]:
    """Depths of the disturbance layers below the surface, m: ``layers`` layers of
    ``layer_depth`` (the paper's 0–75, 75–150, 150–225 mm).

    Examples
    --------
    >>> from soilbin.config import parse_scenario
    >>> layer_edges(parse_scenario({}))
    (0.0, 0.075, 0.15, 0.225)
    """
    a = scenario.analysis
    return tuple(round(k * a.layer_depth, 12) for k in range(a.layers + 1))


def density_box(scenario: Scenario) -> AnalysisZone:
    """Where the bulk density is measured: ``analysis.density_box`` if given, else the analysis
    zone (the same box for every tool depth and rake angle of a study)."""
    box = scenario.analysis.density_box
    if box is None:
        return analysis_zone(scenario)
    try:
        return AnalysisZone(*box)
    except InputError as exc:
        raise InputError("analysis.density_box", list(box), exc.allowed) from None


#: Units of the model-range record (``metrics.json``): how far the soil was crushed.
MODEL_RANGE_UNITS = {
    "overlap_ratio_max": "1 (largest δ/min(R_i, R_j) during the pass)",
    "overlap_ratio_p99": "1 (largest 99th percentile over the samples)",
    "overlap_ratio_max_where": "- (near the tool, at the floor, at a wall, in the bed)",
    "coordination_max": "contacts per particle (largest during the pass)",
    "coordination_p99": "contacts per particle (largest 99th percentile)",
}


@dataclass
class PassRecord:
    """What a pass recorded (times in s from the start of the pass).

    ``before`` is the bed just before the tool touches it (its velocities are the background
    motion), ``end`` the bed when the tool stops (the paper's "immediately after the run"),
    ``after`` the bed ``SETTLE_AFTER`` s later (at rest, for the surface and the lattice);
    ``peak_speed`` is each particle's largest speed between ``before`` and ``end`` (m/s, in the
    order of ``end``). ``time``, ``tool_x``, ``force`` and ``contacts`` are the tool's record
    while it moves.
    """

    before: ParticleFrame
    end: ParticleFrame
    after: ParticleFrame
    peak_speed: np.ndarray
    before_time: float
    end_time: float
    after_time: float
    time: np.ndarray
    tool_x: np.ndarray
    force: np.ndarray
    contacts: np.ndarray
    particle_steps_per_second: float
    wall_time_s: float
    tool_motion: Motion
    model_range: dict


def _frame(state) -> ParticleFrame:
    """The particles of a simulation's state view, in id order."""
    order = np.argsort(state.ids)
    return ParticleFrame.from_arrays(state.position[order], state.velocity[order],
                                     state.radius[order], state.mass[order],
                                     state.ids[order])  # fmt: skip


_FRAME_KEYS = ("positions", "velocities", "radii", "masses", "ids")


def _frame_arrays(name: str, frame: ParticleFrame) -> dict:
    return {f"{name}_{k}": getattr(frame, k) for k in _FRAME_KEYS}


def _frame_from(arrays: dict, name: str) -> ParticleFrame:
    return ParticleFrame.from_arrays(*(arrays[f"{name}_{k}"] for k in _FRAME_KEYS))


def simulate_pass(
    scenario: Scenario,
    bed: Bed,
    work_dir: Path | None = None,
    progress: bool | None = None,
    label: str = "tool pass",
) -> PassRecord:
    """Drive the scenario's tool through *bed*; snapshots, ParaView files and checkpoints go to
    *work_dir* when given, and a checkpoint found there is resumed.

    The pass continues the bed's engine state (its particles, velocities and contact
    histories, its time) with the tool added; only the time step may differ, when ``run.dt``
    asks for another. With ``run.freeze`` (off by default), once the background frame is taken the
    soil farther than ``run.freeze_wake_distance`` from the tool is frozen until the tool or
    moving soil comes (:mod:`soilbin.engine.freezing`)."""
    soil, tool, bed_cfg, run = scenario.bed.soil, scenario.tool, scenario.bed, scenario.run
    zone = analysis_zone(scenario)
    mesh = build_tool(tool)
    tool_length = float(-mesh.bounds[0, 0])  # how far the tool reaches behind its tip
    x0 = -run.start_clearance
    x_stop = min(
        zone.x_max + tool_length + 2 * bed_cfg.particle_diameter,
        bed_cfg.length - bed_cfg.particle_diameter,
    )
    travel_time = (x_stop - x0) / tool.speed
    t0 = float(bed.engine["time"])
    mesh = mesh.copy()
    mesh.apply_translation((x0, 0.0, -tool.depth))
    motion = Motion(velocity=(tool.speed, 0.0, 0.0), start_time=t0,
                    stop_time=t0 + travel_time, center=(x0, 0.0, -tool.depth))  # fmt: skip
    walls = box_walls(
        (0.0, -0.5 * bed_cfg.width, -bed_cfg.depth),
        (bed_cfg.length, 0.5 * bed_cfg.width, 1.0),
        STEEL,
    )
    geometries = [*walls, TriangleMesh.from_trimesh(TOOL, STEEL, mesh, motion)]
    domain = (
        (-1.0, -bed_cfg.width, -bed_cfg.depth - 0.1),
        (bed_cfg.length + 1.0, bed_cfg.width, 2.0),
    )
    sim = make_simulation(
        bed.particles,
        soil.material_table(),
        geometries,
        options=soil.contact_options(),
        dt=run.dt,
        domain=domain,
        **run.engine_settings(),
    )
    dt = sim.dt
    checkpoint = work_dir / "checkpoint.h5" if work_dir else None
    resuming = checkpoint is not None and checkpoint.is_file()
    if not resuming:
        sim.load_state(bed.state, bed.engine)
        sim.dt = dt  # the bed's step unless run.dt asks for another
    peak = np.zeros(int(bed.state["ids"].max()) + 1)
    tracking = [False]

    def track_peak(s):
        if not tracking[0]:
            return
        v = s.state.velocity
        speed = np.sqrt(np.einsum("ij,ij->i", v, v))
        ids = s.state.ids
        peak[ids] = np.maximum(peak[ids], speed)

    sim.add_recorder(track_peak, 5 * sim.dt)
    model_range = {"overlap_ratio_max": 0.0, "overlap_ratio_p99": 0.0,
                   "overlap_ratio_max_where": "in the bed", "coordination_max": 0,
                   "coordination_p99": 0.0, "warned": False}  # fmt: skip
    tool_geometry = geometries[-1]
    sim.add_recorder(lambda s: _track_model_range(s, model_range, tool_geometry, bed_cfg),
                     MODEL_RANGE_INTERVAL)  # fmt: skip
    snapshots = None
    if work_dir is not None:
        snapshots = SnapshotWriter(work_dir / "snapshots.h5", append=resuming)
        sim.add_recorder(lambda s: _write_snapshot(snapshots, s, t0), run.snapshot_interval)
    frames: dict = {}
    if resuming:
        arrays, meta = load_checkpoint(checkpoint)
        sim.load_state(arrays, meta["sim"])
        peak[:] = arrays["peak_speed"]
        sim.forces.time = list(arrays["force_time"])
        sim.forces.values = list(arrays["force_values"])
        sim.forces.positions = list(arrays["force_positions"])
        for name in ("before", "end"):
            if f"{name}_ids" in arrays:
                frames[name] = _frame_from(arrays, name)
        frames.update({k: v for k, v in meta["frame_times"].items()})
        model_range.update(meta.get("model_range", {}))
        if run.freeze and not sim.state.active.all():
            sim.freezing = _freezing(run)  # the frozen particles came with the state
        tracking[0] = "end" not in frames
        snapshots.discard_after(sim.time - t0)
    else:
        # the background: the bed's own motion while the tool approaches, just before contact
        sim.run(0.9 * run.start_clearance / tool.speed, progress=False)
        frames["before"] = _frame(sim.state)
        frames["before_time"] = sim.time - t0
        tracking[0] = True
        if run.freeze:
            sim.freeze(_freezing(run))
        if snapshots is not None:
            _write_snapshot(snapshots, sim, t0)
    travel_end = t0 + travel_time
    total = t0 + travel_time + SETTLE_AFTER
    t_wall = time.perf_counter()
    steps0 = sim.steps
    while sim.time < total - 0.5 * sim.dt:
        until = travel_end if "end" not in frames else total
        chunk = min(run.checkpoint_interval, until - sim.time)
        if chunk > 0.5 * sim.dt:  # in checkpoint segments; the progress counts the pass
            sim.run(chunk, progress=progress, label=label, span=(sim.time - t0, total - t0))
        if "end" not in frames and sim.time >= travel_end - 0.5 * sim.dt:
            frames["end"] = _frame(sim.state)
            frames["end_time"] = sim.time - t0
            tracking[0] = False
        if checkpoint is not None and sim.time < total - 0.5 * sim.dt:
            arrays = sim.state_arrays()
            series = sim.forces
            arrays.update(
                peak_speed=peak,
                force_time=np.array(series.time),
                force_values=np.array(series.values),
                force_positions=np.array(series.positions),
            )
            for name in ("before", "end"):
                if name in frames:
                    arrays.update(_frame_arrays(name, frames[name]))
            times = {k: v for k, v in frames.items() if k.endswith("_time")}
            save_checkpoint(checkpoint, arrays, {"sim": sim.state_meta(), "frame_times": times,
                                                 "model_range": model_range})  # fmt: skip
    wall = time.perf_counter() - t_wall
    rate = (sim.steps - steps0) * sim.n / max(wall, 1e-9)
    after = _frame(sim.state)
    end = frames["end"]
    if snapshots is not None:
        if snapshots.last_time is None or snapshots.last_time < sim.time - t0 - 0.5 * sim.dt:
            _write_snapshot(snapshots, sim, t0)
        snapshots.close()
    series = sim.forces.as_arrays()
    moving = (series["time"] > t0) & (series["time"] <= travel_end + 0.5 * sim.dt)
    return PassRecord(
        before=frames["before"],
        end=end,
        after=after,
        peak_speed=peak[end.ids],
        before_time=float(frames["before_time"]),
        end_time=float(frames["end_time"]),
        after_time=sim.time - t0,
        time=series["time"][moving] - t0,
        tool_x=series[f"{TOOL}.position"][moving, 0],
        force=series[TOOL][moving, :3],
        contacts=series[TOOL][moving, 6],
        particle_steps_per_second=rate,
        wall_time_s=wall,
        tool_motion=motion,
        model_range={k: v for k, v in model_range.items() if k != "warned"},
    )


def _freezing(run) -> Freezing:
    """The far-field freezing of a pass: the tool is watched."""
    return Freezing(
        (TOOL,),
        run.freeze_wake_distance,
        run.freeze_wake_speed,
        sleep_speed=run.freeze_sleep_speed,
        sleep_time=run.freeze_sleep_time,
    )


def _track_model_range(sim, record: dict, tool, bed_cfg) -> None:
    """Sample how deep particles overlap and how many they touch; warn once past
    :data:`~soilbin.engine.diagnostics.OVERLAP_RATIO_WARNING`, naming where."""
    ratio, coordination = sim.contact_statistics()
    if len(ratio) == 0:
        return
    worst = int(np.argmax(ratio))
    if ratio[worst] > record["overlap_ratio_max"]:
        record["overlap_ratio_max"] = float(ratio[worst])
        point = sim.state.position[worst]
        record["overlap_ratio_max_where"] = _where(point, sim, tool, bed_cfg)
    record["overlap_ratio_p99"] = max(record["overlap_ratio_p99"],
                                      float(np.percentile(ratio, 99)))  # fmt: skip
    record["coordination_max"] = max(record["coordination_max"], int(coordination.max()))
    record["coordination_p99"] = max(record["coordination_p99"],
                                     float(np.percentile(coordination, 99)))  # fmt: skip
    if ratio[worst] > OVERLAP_RATIO_WARNING and not record["warned"]:
        record["warned"] = True
        log.warning(
            "soil crushed beyond the model's range: an overlap reaches δ/R = %.2f %s at "
            "t = %.3f s (beyond %.1f a sphere-overlap model stops meaning soil; see "
            "overlap_ratio_max in metrics.json)", ratio[worst], record["overlap_ratio_max_where"],
            sim.time, OVERLAP_RATIO_WARNING,
        )  # fmt: skip


def _where(point, sim, tool, bed_cfg) -> str:
    """Near the tool, at the floor, at a wall or in the bed: where *point* (m) lies."""
    d = bed_cfg.particle_diameter
    corners = tool.transform(tool.vertices, sim.time)
    lo, hi = corners.min(axis=0) - 3 * d, corners.max(axis=0) + 3 * d
    if np.all((point >= lo) & (point <= hi)):
        return "near the tool"
    if point[2] < -bed_cfg.depth + 2 * d:
        return "at the floor"
    x, y = point[0], point[1]
    if min(x, bed_cfg.length - x, 0.5 * bed_cfg.width - abs(y)) < 2 * d:
        return "at a wall"
    return "in the bed"


def _write_snapshot(writer, sim, t0: float) -> None:
    """A snapshot of the particles at the pass's time ``sim.time − t0`` (s)."""
    p = sim.state
    order = np.argsort(p.ids)
    writer.write(sim.time - t0, p.position[order], p.velocity[order],
                 p.angular_velocity[order], p.radius[order], p.ids[order],
                 p.material[order])  # fmt: skip


def write_paraview(folder: Path, snapshots_file: Path, mesh: trimesh.Trimesh, motion: Motion):
    """ParaView time series of the particles and the tool from a run's ``snapshots.h5`` (times
    from the start of the pass, which is the tool motion's start)."""
    from soilbin.io.paraview import ParaViewWriter
    from soilbin.io.snapshots import read_snapshots

    with ParaViewWriter(folder) as vtk:
        for snap in read_snapshots(snapshots_file):
            vtk.write_particles(snap.time, snap.positions, snap.radii,
                                velocities=snap.velocities, ids=snap.ids,
                                materials=snap.materials)  # fmt: skip
            shift = motion.displacement(snap.time + motion.start_time)
            vtk.write_mesh(TOOL, snap.time, mesh.vertices + shift, mesh.faces)


def soil_strength(scenario: Scenario, bulk_density: float) -> SoilStrength:
    """Soil strength for the closed-form draft estimate from the DEM soil's parameters.

    Cohesion c = the cohesion energy density (the paper's reading of the Mohr–Coulomb intercept
    as J/m³), adhesion likewise, φ = atan(μ_s), δ = atan(μ_steel), γ from the bed's density.
    """
    soil = scenario.bed.soil
    return SoilStrength(
        bulk_density=bulk_density,
        cohesion=soil.cohesion_energy_density,
        friction_angle_deg=float(np.degrees(np.arctan(soil.static_friction))),
        soil_metal_friction_deg=float(np.degrees(np.arctan(soil.tool_static_friction))),
        adhesion=soil.adhesion_energy_density,
    )


FRAMES_FILE = "frames.h5"


def save_pass_frames(path: Path, record: PassRecord) -> Path:
    """Write what every metric needs besides the force record (the three frames, the peak
    speeds, their times, the model-range record) to *path*, so a run can be measured again."""
    arrays = {**_frame_arrays("before", record.before), **_frame_arrays("end", record.end),
              **_frame_arrays("after", record.after), "peak_speed": record.peak_speed}  # fmt: skip
    meta = {"before_time": record.before_time, "end_time": record.end_time,
            "after_time": record.after_time, "model_range": record.model_range,
            "particle_steps_per_second": record.particle_steps_per_second,
            "wall_time_s": record.wall_time_s}  # fmt: skip
    return save_checkpoint(path, arrays, meta)


def measured_profile(path: str | Path) -> dict:
    """The failure boundary of a pin-profiler file as ``{"y": m, "depth": m}`` (the mean over
    its locations), for choosing the furrow threshold (``analysis.furrow_profile``)."""
    from soilbin.field.files import read_field_csv
    from soilbin.field.profiler import pin_positions

    loaded = read_field_csv(path)
    table = loaded.table
    if "boundary_z" not in table.columns:
        raise InputError("analysis.furrow_profile", str(path), "a profiler file with boundary_z")
    if "y" not in table.columns:
        width = float(loaded.metadata.get("profiler_width", 1.0))
        count = int(loaded.metadata.get("pin_count", 120))
        table = table.assign(y=pin_positions(count, width)[table["pin"].astype(int) - 1])
    mean = table.groupby("y", sort=True)["boundary_z"].mean()
    return {"y": mean.index.to_numpy(float), "depth": np.clip(-mean.to_numpy(float), 0, None)}


def measure_pass(
    scenario: Scenario,
    before: ParticleFrame,
    end: ParticleFrame,
    after: ParticleFrame,
    peak_speed: np.ndarray,
    tool_x: np.ndarray,
    force: np.ndarray,
    source: Path | None = None,
) -> TillageAnalysis:
    """All metrics of a pass (:func:`soilbin.analysis.metrics.analyse_tillage`) by the
    scenario's ``[analysis]`` rules.

    Draft: the steady-state detector over the travel up to the tool's stop, but no nearer the
    end wall than it lets the draft be (:func:`draft_detection_end`), unless
    ``analysis.draft_start`` / ``draft_end`` are given; where the detector finds no steady
    start the tool's travel across the analysis zone is the collection zone
    (``draft_window_detected`` false), and a draft with a trend is flagged
    (``steady_state_found`` false). *source* is the folder relative paths of
    ``analysis.furrow_profile`` are read from (default: the working directory).
    """
    a = scenario.analysis
    zone = analysis_zone(scenario)
    draft_zone = None
    if a.draft_start is not None or a.draft_end is not None:
        draft_zone = (
            zone.x_min if a.draft_start is None else a.draft_start,
            zone.x_max if a.draft_end is None else a.draft_end,
        )
    profile = None
    if a.furrow_profile is not None:
        file = Path(a.furrow_profile)
        if not file.is_absolute() and source is not None and (source / file).is_file():
            file = source / file
        profile = measured_profile(file)
    window = a.draft_window or max(0.05, 10 * scenario.bed.particle_diameter)
    return analyse_tillage(
        before, after, {"tool_x": tool_x, "force": force}, zone, end=end, peak_speed=peak_speed,
        disturbed_by=a.disturbed_by, lattice_depth=scenario.bed.depth,
        threshold=a.gradient_threshold, measured_profile=profile, draft_zone=draft_zone,
        failure_displacement_radii=a.failure_displacement_radii, draft_window=window,
        draft_min_length=a.draft_min_length,
        draft_fallback=(zone.x_min, zone.x_max), draft_end=draft_detection_end(scenario),
        speed_threshold=a.speed_threshold,
        layer_edges=layer_edges(scenario), density_box=density_box(scenario),
    )  # fmt: skip


def measure_run(folder: Path, scenario: Scenario, source: Path | None = None) -> dict:
    """Measure the pass saved in run *folder* by *scenario*'s rules: write ``metrics.json``,
    ``forces.csv``'s draft column and the figures; return the metrics (SI, with ``units``).

    Needs the folder's ``frames.h5`` and ``forces.csv`` only, so changing a threshold never
    needs a new DEM run (``soilbin analyse``)."""
    from soilbin.analysis import figures
    from soilbin.geometry.shanks import PAPER_SHANK_WIDTH
    from soilbin.io.runfolder import read_time_series_csv

    frames, meta = load_checkpoint(folder / FRAMES_FILE)
    series = read_time_series_csv(folder / "forces.csv")
    force = np.c_[series["force_x_N"], series["force_y_N"], series["force_z_N"]]
    result = measure_pass(scenario, _frame_from(frames, "before"), _frame_from(frames, "end"),
                          _frame_from(frames, "after"), frames["peak_speed"],
                          np.asarray(series["tool_x_m"]), force, source)  # fmt: skip
    metrics = result.metrics()
    units = metrics.pop("units")
    tine_width = scenario.tool.shank_width or PAPER_SHANK_WIDTH
    estimate = godwin_odogherty_draft(
        scenario.tool.depth,
        tine_width * scenario.tool.scale,
        scenario.tool.rake_angle_deg,
        soil_strength(scenario, result.bulk_density_before),
        speed=scenario.tool.speed,
    )
    model_range = meta.get("model_range", {})
    metrics.update(
        analytic_draft_force=estimate.draft_force,
        analytic_failure_regime=estimate.regime,
        particles=len(frames["after_ids"]),
        particle_steps_per_second=meta.get("particle_steps_per_second"),
        wall_time_s=meta.get("wall_time_s"),
        before_state_time=meta["before_time"],
        end_state_time=meta["end_time"],
        after_state_time=meta["after_time"],
        **{k: v for k, v in model_range.items() if k in MODEL_RANGE_UNITS},
    )
    units.update(
        analytic_draft_force="N (Godwin & O'Dogherty 2007 narrow tine)",
        analytic_failure_regime="-",
        particles="count",
        particle_steps_per_second="1/s",
        wall_time_s="s",
        before_state_time="s from the start of the pass (background velocities)",
        end_state_time="s from the start of the pass (tool stopped: disturbed_by = end)",
        after_state_time="s from the start of the pass (at rest: surface, lattice, density)",
        **{k: u for k, u in MODEL_RANGE_UNITS.items() if k in model_range},
    )
    write_metrics(folder, metrics, units)
    write_time_series_csv(folder / "forces.csv", {**series, "draft_N": result.draft_series})
    fig_dir = folder / "figures"
    fig_dir.mkdir(exist_ok=True)
    figures.plot_draft_force(
        result.tool_x, result.draft_series, result.draft, fig_dir / "draft_force.png"
    )
    figures.plot_heat_map(
        result.heat_maps.after,
        result.cross_section.boundary,
        fig_dir / "furrow_heat_map.png",
    )
    figures.plot_failure_zone(result.failure_zone, fig_dir / "failure_zone.png")
    figures.plot_surface_profile(
        result.surface_y,
        result.surface_z,
        result.surface,
        fig_dir / "surface_profile.png",
        level=result.surface_level,
    )
    figures.plot_layer_distribution(
        result.disturbed_fraction_by_layer,
        result.layer_edges,
        fig_dir / "layer_distribution.png",
    )
    if not result.draft.steady:
        log.warning(
            "%s: no steady draft — over %.3f–%.3f m the draft climbs %.0f N/m (SD %.0f N); "
            "the reported %.0f N is flagged steady_state_found = false",
            scenario.name, result.draft.x_start, result.draft.x_end, result.draft.trend,
            result.draft.draft_force_sd, result.draft.draft_force,
        )  # fmt: skip
    return {**metrics, "units": units}


def run_subsoiling(
    scenario: Scenario,
    bed: Bed | None,
    out_dir: str | Path,
    progress: bool | None = None,
    overwrite: bool = False,
    label: str = "tool pass",
    save_bed_to: str | Path | None = None,
) -> dict:
    """Run one pass into the run folder *out_dir* and return its metrics (SI).

    With *bed* None the scenario's bed is prepared first, in the run's folder (checkpointed,
    so an interruption there resumes too), and written to *save_bed_to* when given. The folder
    is written as ``.<name>.partial`` and renamed when complete; an interrupted run keeps it
    with its checkpoint, and the same call resumes it (engine and output settings may change on
    the way, the bed and the tool may not). It holds ``scenario.toml``, ``metrics.json``,
    ``forces.csv``, ``frames.h5`` (what re-measuring needs), ``snapshots.h5``, ``figures/`` and
    (when ``run.paraview``) ``vtk/``.
    """
    out_dir = Path(out_dir)
    with run_folder(out_dir, overwrite=overwrite, keep_partial_on_error=True) as work:
        _check_continuation(work, scenario, overwrite)
        (work / "scenario.toml").write_text(dump_scenario(scenario))
        if bed is None:
            bed = _prepared_bed(work, scenario, progress)
            if save_bed_to is not None:
                save_bed(save_bed_to, bed)
        record = simulate_pass(scenario, bed, work, progress=progress, label=label)
        save_pass_frames(work / FRAMES_FILE, record)
        write_time_series_csv(
            work / "forces.csv",
            {
                "time_s": record.time,
                "tool_x_m": record.tool_x,
                "force_x_N": record.force[:, 0],
                "force_y_N": record.force[:, 1],
                "force_z_N": record.force[:, 2],
                "contacts": record.contacts,
            },
        )
        metrics = measure_run(work, scenario)
        if scenario.run.paraview:
            mesh = build_tool(scenario.tool)
            mesh.apply_translation((-scenario.run.start_clearance, 0.0, -scenario.tool.depth))
            write_paraview(work / "vtk", work / "snapshots.h5", mesh, record.tool_motion)
        for leftover in ("checkpoint.h5", BED_FILE, PREPARATION_FILE):
            (work / leftover).unlink(missing_ok=True)
    return metrics


def _prepared_bed(work: Path, scenario: Scenario, progress) -> Bed:
    """The scenario's bed, prepared in *work* (or read back from an earlier attempt there)."""
    if (work / BED_FILE).is_file():
        return load_bed(work / BED_FILE)
    bed = prepare_bed(scenario.bed, threads=scenario.run.threads, progress=progress,
                      work_dir=work, engine=scenario.run.engine_settings())  # fmt: skip
    save_bed(work / BED_FILE, bed)
    (work / PREPARATION_FILE).unlink(missing_ok=True)
    return bed


def _check_continuation(work: Path, scenario: Scenario, overwrite: bool) -> None:
    """Refuse to continue an interrupted run with another bed or tool (or, with *overwrite*,
    start it afresh)."""
    from soilbin.config import load_scenario

    previous_file = work / "scenario.toml"
    if not previous_file.is_file():
        return
    previous = load_scenario(previous_file)
    for table in ("bed", "tool"):
        old, new = getattr(previous, table).model_dump(), getattr(scenario, table).model_dump()
        if old == new:
            continue
        if overwrite:
            for item in work.iterdir():
                if item.name != ".lock":
                    shutil.rmtree(item) if item.is_dir() else item.unlink()
            return
        changed = next(k for k in new if old.get(k) != new.get(k))
        raise InputError(
            f"{table}.{changed}", new[changed],
            f"{old[changed]!r} as in the interrupted run kept in {work} (only run and analysis "
            "settings may change when a run continues; --overwrite starts it afresh)",
        )  # fmt: skip


def run_scenario(scenario: dict, bed_dir: Path, run_dir: Path) -> dict:
    """Study interface: run *scenario* (a dict) on the bed in *bed_dir* into *run_dir*."""
    from soilbin.config import parse_scenario

    parsed = parse_scenario(scenario)
    bed = load_bed(Path(bed_dir) / BED_FILE)
    run_dir = Path(run_dir)
    target = run_dir / "run"
    if target.exists():
        shutil.rmtree(target)
    metrics = run_subsoiling(parsed, bed, target, progress=task_progress())
    (run_dir / "metrics_summary.json").write_text(json.dumps(metrics, indent=2, default=float))
    return {k: v for k, v in metrics.items() if k != "units"}
