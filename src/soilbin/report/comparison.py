"""The HTML report of a tool comparison: the comparison table, the bed, the analytic estimate
and every tool's figures side by side."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from soilbin.report.html import HtmlReport

FIGURES = (
    ("draft_force.png", "Draft force against tool displacement"),
    ("furrow_heat_map.png", "Particle-count heat map and furrow boundary"),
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
