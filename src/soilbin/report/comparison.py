"""The HTML report of a tool comparison: the comparison table, the bed, the analytic estimate
and every tool's figures side by side."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from soilbin.report.html import HtmlReport

FIGURES = (
    ("draft_force.png", "Draft force against tool displacement"),
    ("furrow_heat_map.png", "Particle-count heat map and furrow boundary"),
    ("failure_zone.png", "Failure zone: the soil each tool displaced"),
    ("surface_profile.png", "Surface profile"),
    ("layer_distribution.png", "Disturbed particles by depth layer"),
)


def write_comparison_report(comparison, scenario, path: str | Path, title: str) -> Path:
    """Write the self-contained ``report.html`` of *comparison* (figures embedded)."""
    report = HtmlReport(title)
    bed = scenario.bed
    tool = scenario.tool
    report.add_paragraph(
        f"Bed {bed.length * 1e3:.0f} × {bed.width * 1e3:.0f} × {bed.depth * 1e3:.0f} mm of "
        f"{bed.particle_diameter * 1e3:.0f} mm particles ({bed.protocol} protocol, seed "
        f"{bed.seed}); tools at {tool.depth * 1e3:.0f} mm depth, {tool.speed} m/s, rake "
        f"{tool.rake_angle_deg}°. Every tool ran on the same prepared bed."
    )
    report.add_heading("Comparison")
    report.add_table(
        comparison.table(),
        f"Metrics of each tool; relative differences against the {comparison.baseline} shank, "
        f"(tool − {comparison.baseline}) / {comparison.baseline} · 100.",
        float_format="{:.4g}",
    )
    packing = comparison.bed_report["packing"]
    report.add_heading("Bed")
    report.add_table(
        pd.DataFrame(
            [
                {"quantity": "particles", "value": comparison.bed_report["particles_kept"]},
                {"quantity": "bulk density (kg/m³)", "value": packing["bulk_density"]},
                {"quantity": "solid fraction", "value": packing["solid_fraction"]},
                {"quantity": "coordination number", "value": packing["coordination_number"]},
                {"quantity": "mean overlap / radius", "value": packing["mean_overlap_ratio"]},
                {
                    "quantity": "settling time (s)",
                    "value": comparison.bed_report["settle"]["time_s"],
                },
                {
                    "quantity": "preparation wall time (s)",
                    "value": comparison.bed_report["wall_time_s"],
                },
            ]
        ),
        "The shared bed, measured in its central control volume. Settling criterion: "
        + comparison.bed_report["settle"]["criterion"],
    )
    report.add_heading("How each tool was measured")
    report.add_table(
        measurement_record(comparison.metrics),
        "The draft's collection window and whether it is steady (no trend larger than the "
        "fluctuation over at least analysis.draft_min_length); the disturbance rule and its "
        "threshold; the furrow threshold and the area at ±15 % of it; and how far the soil was "
        "crushed (overlap δ/R beyond 0.5 leaves the range where sphere overlaps mean soil).",
        float_format="{:.4g}",
    )
    unsteady = [n for n, m in comparison.metrics.items() if m.get("steady_state_found") is False]
    if unsteady:
        report.add_paragraph(
            "No steady draft for " + ", ".join(unsteady) + ": over the collection window the "
            "draft still climbs, so the draft reported for it is a mean over a trend, not a "
            "steady-state draft."
        )
    report.add_heading("Analytic estimate")
    rows = [
        {"tool": name, "DEM draft (N)": m.get("draft_force"),
         "Godwin & O'Dogherty draft (N)": m.get("analytic_draft_force"),
         "regime": m.get("analytic_failure_regime")}
        for name, m in comparison.metrics.items()
    ]  # fmt: skip
    report.add_table(pd.DataFrame(rows), "Closed-form narrow-tine estimate beside the DEM draft.")
    report.add_heading("Figures")
    names = list(comparison.metrics)
    for filename, caption in FIGURES:
        report.add_side_by_side(
            [comparison.run_dirs[n] / "figures" / filename for n in names],
            [f"{n}: {caption}" for n in names],
        )
    return report.write(path)


#: Rows of the measurement record: metric key, label, display factor.
RECORD = (
    ("steady_state_found", "steady draft found", None),
    ("draft_trend_N_per_m", "draft trend over the window (N/m)", 1.0),
    ("draft_window_start", "draft window start (m)", 1.0),
    ("draft_window_end", "draft window end (m)", 1.0),
    ("disturbed_by", "disturbed particles by", None),
    ("disturbed_speed_threshold", "disturbance threshold (mm/s)", 1e3),
    ("background_speed_max", "background speed, max (mm/s)", 1e3),
    ("background_speed_median", "background speed, median (mm/s)", 1e3),
    ("furrow_threshold_method", "furrow threshold from", None),
    ("furrow_threshold", "furrow threshold", 1.0),
    ("furrow_area_sensitivity_percent", "furrow area at −15 % / +15 % (%)", None),
    ("overlap_ratio_max", "largest overlap δ/R", 1.0),
    ("overlap_ratio_p99", "99th percentile overlap δ/R", 1.0),
    ("overlap_ratio_max_where", "largest overlap where", None),
    ("coordination_max", "largest coordination number", 1.0),
)


def measurement_record(metrics: dict[str, dict]) -> pd.DataFrame:
    """One row per measurement setting or model-range figure, one column per tool.

    Examples
    --------
    >>> measurement_record({"a": {"steady_state_found": True, "overlap_ratio_max": 0.3}}).iloc[0, 1]
    True
    """
    rows = []
    for key, label, factor in RECORD:
        row = {"quantity": label}
        for tool, values in metrics.items():
            value = values.get(key)
            number = isinstance(value, int | float) and not isinstance(value, bool)
            if factor is not None and number:
                value = value * factor
            if isinstance(value, list):
                value = " / ".join(f"{v:.3g}" if isinstance(v, float) else str(v) for v in value)
            row[tool] = value
        rows.append(row)
    return pd.DataFrame(rows)
