"""All tillage metrics of one pass, from two snapshots and the tool-force record.

:func:`analyse_tillage` keeps every intermediate result (for figures and reports);
:func:`compute_tillage_metrics` returns the flat ``metrics.json`` dict with SI values.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from soilbin.analysis.density import compute_bulk_density, compute_bulk_density_reduction
from soilbin.analysis.disturbance import (
    DEFAULT_LAYER_EDGES,
    compute_disturbed_fraction_by_layer,
    compute_speed_threshold,
    find_dislodged_particles,
    find_disturbed_particles,
    match_positions,
)
from soilbin.analysis.draft import DraftResult, compute_draft_series, summarize_draft
from soilbin.analysis.failure_zone import DISPLACEMENT_RADII, FailureZone, find_failure_zone
from soilbin.analysis.frames import AnalysisZone, ParticleFrame, check_array
from soilbin.analysis.lattice import (
    CELL_SIZE_FACTOR,
    FurrowCrossSection,
    HeatMapPair,
    compute_heat_maps,
    measure_furrow_cross_section,
)
from soilbin.analysis.performance import (
    compute_performance_index,
    compute_specific_loosening_resistance,
)
from soilbin.analysis.surface import (
    SurfaceMetrics,
    extract_surface_profile,
    measure_surface_profile,
)
from soilbin.errors import InputError

METRIC_UNITS = {
    "draft_force": "N",
    "draft_force_sd": "N",
    "draft_trend_N_per_m": "N/m (least-squares slope of the draft over the collection window)",
    "steady_state_found": "1 (true: no significant trend over a long enough window)",
    "draft_window_start": "m (tool position)",
    "draft_window_end": "m (tool position)",
    "draft_window_detected": "1 (true: the window came from the steady-state detector)",
    "furrow_cross_section_area": "m^2",
    "furrow_width": "m",
    "lateral_soil_throw": "m",
    "ridge_height": "m",
    "furrow_threshold": "1 (gradient of particle counts per cell, in furrow_threshold_scale)",
    "furrow_threshold_scale": "- (skimage or matlab gradient units)",
    "furrow_threshold_method": "- (otsu, given or profile)",
    "furrow_area_sensitivity": "m^2 (area at 0.85 and 1.15 x the threshold)",
    "furrow_area_sensitivity_percent": "% (area change at 0.85 and 1.15 x the threshold)",
    "failure_zone_area": "m^2 (soil displaced by more than failure_displacement)",
    "failure_zone_width": "m (lateral extent of the failure zone)",
    "failure_zone_depth": "m (deepest point of the failure boundary)",
    "failure_displacement": "m (displacement threshold of the failure zone)",
    "dislodged_particles": "count",
    "disturbed_particles": "count",
    "disturbed_by": "- (end: speed when the tool stops; peak: largest speed in the pass)",
    "disturbed_speed_threshold": "m/s",
    "background_speed_max": "m/s (zone and layers, just before the tool)",
    "background_speed_median": "m/s (zone and layers, just before the tool)",
    "disturbed_fraction_by_layer": "1 (share of disturbed particles, top layer first)",
    "bulk_density_before": "kg/m^3",
    "bulk_density_after": "kg/m^3",
    "bulk_density_reduction_percent": "%",
    "density_box": "m (x_min, x_max, y_min, y_max, z_min, z_max)",
    "performance_index": "%/N (phi in %, S_lt and R_h in the same length unit, F_d in N)",
    "specific_loosening_resistance": "N/%",
}
"""Unit of every key of the metrics dict."""


@dataclass(frozen=True)
class TillageAnalysis:
    """Every result of one pass (SI units; see the individual functions)."""

    draft: DraftResult
    tool_x: np.ndarray
    draft_series: np.ndarray
    heat_maps: HeatMapPair
    cross_section: FurrowCrossSection
    surface_y: np.ndarray
    surface_z: np.ndarray
    surface_level: float
    surface: SurfaceMetrics
    dislodged_particles: int
    disturbed_particles: int
    speed_threshold: float
    layer_edges: tuple
    disturbed_fraction_by_layer: np.ndarray
    bulk_density_before: float
    bulk_density_after: float
    bulk_density_reduction_percent: float
    performance_index: float
    specific_loosening_resistance: float
    disturbed_by: str = "end"
    background_speed_max: float = np.nan
    background_speed_median: float = np.nan
    density_box: AnalysisZone | None = None
    failure_zone: FailureZone | None = None

    def metrics(self) -> dict:
        """The flat metrics dict (keys of :data:`METRIC_UNITS` plus ``units``)."""
        section = self.cross_section
        box = self.density_box
        failure = self.failure_zone
        values = {
            "draft_force": self.draft.draft_force,
            "draft_force_sd": self.draft.draft_force_sd,
            "draft_trend_N_per_m": self.draft.trend,
            "steady_state_found": self.draft.steady,
            "draft_window_start": self.draft.x_start,
            "draft_window_end": self.draft.x_end,
            "draft_window_detected": self.draft.detected,
            "furrow_cross_section_area": section.boundary.area,
            "furrow_threshold": section.boundary.threshold,
            "furrow_threshold_scale": section.boundary.scale,
            "furrow_threshold_method": section.method,
            "furrow_area_sensitivity": [float(a) for a in section.area_at],
            "furrow_area_sensitivity_percent": [float(c) for c in section.area_change_percent],
            "failure_zone_area": np.nan if failure is None else failure.area,
            "failure_zone_width": np.nan if failure is None else failure.width,
            "failure_zone_depth": np.nan if failure is None else failure.max_depth,
            "failure_displacement": np.nan if failure is None else failure.displacement,
            "furrow_width": self.surface.furrow_width,
            "lateral_soil_throw": self.surface.lateral_soil_throw,
            "ridge_height": self.surface.ridge_height,
            "dislodged_particles": self.dislodged_particles,
            "disturbed_particles": self.disturbed_particles,
            "disturbed_by": self.disturbed_by,
            "disturbed_speed_threshold": self.speed_threshold,
            "background_speed_max": self.background_speed_max,
            "background_speed_median": self.background_speed_median,
            "disturbed_fraction_by_layer": [float(f) for f in self.disturbed_fraction_by_layer],
            "bulk_density_before": self.bulk_density_before,
            "bulk_density_after": self.bulk_density_after,
            "bulk_density_reduction_percent": self.bulk_density_reduction_percent,
            "density_box": None
            if box is None
            else [box.x_min, box.x_max, box.y_min, box.y_max, box.z_min, box.z_max],
            "performance_index": self.performance_index,
            "specific_loosening_resistance": self.specific_loosening_resistance,
        }
        return {**values, "units": dict(METRIC_UNITS)}


def analyse_tillage(
    before: ParticleFrame | dict,
    after: ParticleFrame | dict,
    forces: dict,
    zone: AnalysisZone,
    *,
    end: ParticleFrame | dict | None = None,
    peak_speed=None,
    disturbed_by: str = "end",
    lattice_depth: float = 0.25,
    threshold: float | None = None,
    measured_profile: dict | None = None,
    gradient_scale: str = "skimage",
    failure_displacement_radii: float = DISPLACEMENT_RADII,
    draft_zone: tuple[float, float] | None = None,
    draft_window: float = 0.1,
    draft_min_length: float = 0.0,
    draft_fallback: tuple[float, float] | None = None,
    draft_end: float | None = None,
    travel_direction: int = 1,
    speed_threshold: float | None = None,
    layer_edges=DEFAULT_LAYER_EDGES,
    density_box: AnalysisZone | None = None,
    density_method: str = "volume",
) -> TillageAnalysis:
    """Analyse one tillage pass.

    Parameters
    ----------
    before : ParticleFrame or dict — the settled bed just before the tool enters (its velocities
        give the disturbance threshold; its positions the original depth of each particle).
    after : ParticleFrame or dict — the bed at rest after the tool has passed the zone (surface,
        lattice, density, dislodged particles).
    forces : dict — ``tool_x`` (T,) m and ``force`` (T, 3) N, the soil's force on the tool.
    zone : AnalysisZone — x–y stretch for every measurement; its z range is the depth covered
        by the disturbance layers (and the density box unless ``density_box`` is given).
    end : ParticleFrame or dict, optional — the bed when the tool stops ("immediately after the
        run"); its velocities decide the disturbed particles with ``disturbed_by="end"``
        (default: ``after``).
    peak_speed : (N,) array, m/s, optional — each particle of ``end``'s largest speed during the
        pass, for ``disturbed_by="peak"``.
    disturbed_by : {"end", "peak"} — the paper's rule (speed at the end above the background
        maximum) or the peak speed during the pass.
    lattice_depth : float, m — depth of the lattice for the furrow heat map (the bed depth).
    threshold, measured_profile, gradient_scale : the furrow boundary threshold, or a measured
        failure profile ``{"y": m, "depth": m}`` to choose it; see
        :func:`~soilbin.analysis.lattice.measure_furrow_cross_section`.
    failure_displacement_radii : float — displacement (in nominal radii) above which a
        particle counts as displaced by the tool; see
        :func:`~soilbin.analysis.failure_zone.find_failure_zone`.
    draft_zone : (x_start, x_end), optional, m — overrides the steady-state detector.
    draft_window, draft_min_length, draft_fallback, travel_direction : see
        :func:`~soilbin.analysis.draft.summarize_draft`.
    draft_end : float, optional, m — the steady-state detector looks no further than this tool
        position (its ``x_end``; default: the end of the record).
    speed_threshold : float, optional, m/s — default: the largest pre-tillage speed in the zone.
    layer_edges : depths of the disturbance layers, m.
    density_box : AnalysisZone, optional — where the bulk density is measured (default: zone).
    density_method : {"volume", "centre"}.

    Notes
    -----
    Surface metrics (:mod:`~soilbin.analysis.surface`) use the median over lattice-sized x
    cells of each cell's highest particle top, per lattice-wide y bin over the zone; the
    original surface level is the median of the same profile of ``before``, and deviations
    within one nominal radius of it count as level. Dislodged particles: centre more than its
    radius above z = 0. Disturbed particles: particles whose pre-tillage centre (matched by id,
    else by row) lies in the zone between the first and last layer edge, moving faster than the
    threshold (the paper's section 3.4.3). The performance index and the specific loosening
    resistance are NaN when the ridge height or the density reduction is not positive.
    """
    before = before if isinstance(before, ParticleFrame) else ParticleFrame.from_dict(before)
    after = after if isinstance(after, ParticleFrame) else ParticleFrame.from_dict(after)
    if end is None:
        end = after
    elif not isinstance(end, ParticleFrame):
        end = ParticleFrame.from_dict(end)
    if disturbed_by not in ("end", "peak"):
        raise InputError("analysis.disturbed_by", disturbed_by, "'end' or 'peak'")
    if disturbed_by == "peak" and peak_speed is None:
        raise InputError("peak_speed", None, "each particle's peak speed for disturbed_by='peak'")
    if "tool_x" not in forces or "force" not in forces:
        raise InputError("forces", sorted(forces), "a dict with 'tool_x' and 'force'")
    draft = summarize_draft(
        forces["tool_x"],
        forces["force"],
        zone=draft_zone,
        window=draft_window,
        travel_direction=travel_direction,
        min_length=draft_min_length,
        fallback=draft_fallback,
        x_end=draft_end,
    )
    radius = before.nominal_radius
    lattice_zone = replace(zone, z_min=-abs(lattice_depth), z_max=0.0)
    heat_maps = compute_heat_maps(before.positions, after.positions, lattice_zone, radius)
    profile = measured_profile or {}
    cross_section = measure_furrow_cross_section(
        heat_maps.after,
        threshold=threshold,
        profile_y=profile.get("y"),
        profile_depth=profile.get("depth"),
        scale=gradient_scale,
        background=heat_maps.before,
    )
    failure = find_failure_zone(_original_positions(before, after), after.positions,
                                lattice_zone, radius,
                                displacement_radii=failure_displacement_radii)  # fmt: skip
    bin_width = CELL_SIZE_FACTOR * radius
    profile_options = {
        "bin_width": bin_width,
        "y_range": (zone.y_min, zone.y_max),
        "x_range": (zone.x_min, zone.x_max),
    }
    _, z_before = extract_surface_profile(before.positions, before.radii, **profile_options)
    y_after, z_after = extract_surface_profile(after.positions, after.radii, **profile_options)
    level = float(np.nanmedian(z_before))
    surface = measure_surface_profile(y_after, z_after, level=level, tolerance=radius)

    in_xy = zone.contains(after.positions, vertical=False)
    dislodged = int(np.sum(find_dislodged_particles(after.positions, after.radii) & in_xy))

    edges = tuple(float(e) for e in layer_edges)
    background = zone.contains(before.positions, vertical=False)
    background &= (-before.positions[:, 2] >= edges[0]) & (-before.positions[:, 2] < edges[-1])
    background_speed = np.linalg.norm(before.velocities[background], axis=1)
    if len(background_speed) == 0:
        raise InputError("zone", zone, "a zone holding particles of the bed before tillage")
    if speed_threshold is None:
        speed_threshold = compute_speed_threshold(before.velocities[background])
    original = _original_positions(before, end)
    depth = -original[:, 2]
    tracked = zone.contains(original, vertical=False) & (depth >= edges[0]) & (depth < edges[-1])
    if disturbed_by == "peak":
        speeds = check_array("peak_speed", peak_speed, (end.count,))
        moving = speeds > speed_threshold
    else:
        moving = find_disturbed_particles(end.velocities, speed_threshold)
    disturbed = moving & tracked
    fractions = compute_disturbed_fraction_by_layer(depth, disturbed, edges)

    box = zone if density_box is None else density_box
    density_before = compute_bulk_density(
        before.positions, before.radii, before.masses, box, density_method
    )
    density_after = compute_bulk_density(
        after.positions, after.radii, after.masses, box, density_method
    )
    reduction = compute_bulk_density_reduction(density_before, density_after)
    index = np.nan
    if surface.ridge_height > 0 and draft.draft_force > 0:
        index = compute_performance_index(
            reduction, surface.lateral_soil_throw, draft.draft_force, surface.ridge_height
        )
    resistance = (
        compute_specific_loosening_resistance(draft.draft_force, reduction)
        if reduction > 0
        else np.nan
    )
    return TillageAnalysis(
        draft=draft,
        tool_x=np.asarray(forces["tool_x"], dtype=float),
        draft_series=compute_draft_series(forces["force"], travel_direction),
        heat_maps=heat_maps,
        cross_section=cross_section,
        surface_y=y_after,
        surface_z=z_after,
        surface_level=level,
        surface=surface,
        dislodged_particles=dislodged,
        disturbed_particles=int(disturbed.sum()),
        speed_threshold=float(speed_threshold),
        layer_edges=edges,
        disturbed_fraction_by_layer=fractions,
        bulk_density_before=density_before,
        bulk_density_after=density_after,
        bulk_density_reduction_percent=float(reduction),
        performance_index=float(index),
        specific_loosening_resistance=float(resistance),
        disturbed_by=disturbed_by,
        background_speed_max=float(background_speed.max()),
        background_speed_median=float(np.median(background_speed)),
        density_box=box,
        failure_zone=failure,
    )


def compute_tillage_metrics(before, after, forces: dict, zone: AnalysisZone, **options) -> dict:
    """The ``metrics.json`` dict of one pass: SI values and a ``units`` map.

    Takes the arguments of :func:`analyse_tillage`. Keys: draft_force, draft_force_sd,
    furrow_cross_section_area, furrow_width, lateral_soil_throw, ridge_height,
    dislodged_particles, disturbed_particles, disturbed_fraction_by_layer, bulk_density_before,
    bulk_density_after, bulk_density_reduction_percent, performance_index,
    specific_loosening_resistance, units.

    Examples
    --------
    >>> sorted(METRIC_UNITS)[:2]
    ['background_speed_max', 'background_speed_median']
    """
    return analyse_tillage(before, after, forces, zone, **options).metrics()


def _original_positions(before: ParticleFrame, after: ParticleFrame) -> np.ndarray:
    if before.ids is not None and after.ids is not None:
        return match_positions(before.ids, after.ids, before.positions)
    if before.count != after.count:
        raise InputError("ids", None, "given for both frames when particle counts differ")
    return before.positions
