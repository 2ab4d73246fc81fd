"""``soilbin report DIR``: one HTML report of a study — replicate statistics, comparisons with
the stated baseline, trend figures against each swept axis (the paper's Figures 14–18), the
setting that maximises the performance index, and, when field results are given, the
DEM-versus-field table (the paper's Table 4)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from soilbin.errors import InputError
from soilbin.field.validation import validation_table
from soilbin.report.html import HtmlReport
from soilbin.report.trend import find_best_setting, plot_trends
from soilbin.studies.aggregate import load_results, summarize_study
from soilbin.studies.spec import SEED_AXIS

TREND_METRICS = {
    "draft_force": "draft force (N)",
    "bulk_density_after": "bulk density after (kg/m³)",
    "ridge_height": "ridge height (m)",
    "lateral_soil_throw": "lateral soil throw (m)",
    "performance_index": "performance index (%/N)",
}
FIELD_KEYS = ("draft_force", "furrow_cross_section_area", "furrow_width", "lateral_soil_throw",
              "ridge_height")  # fmt: skip


def read_field_results(paths: Sequence[str | Path]) -> dict[str, float]:
    """Field means from the ``--json`` output of ``soilbin field draft`` / ``field profile``
    (or a plain ``{"metric": value}`` JSON), in SI units.

    Examples
    --------
    >>> import json, tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "draft.json"
    >>> _ = f.write_text(json.dumps({"unit": "N", "summary": {"mean": 927.0}}))
    >>> read_field_results([f])
    {'draft_force': 927.0}
    """
    out: dict[str, float] = {}
    for path in paths:
        path = Path(path)
        if not path.is_file():
            raise InputError("field", str(path), "an existing JSON file")
        data = json.loads(path.read_text())
        summary = data.get("summary")
        if isinstance(summary, dict) and "mean" in summary:  # field draft
            out["draft_force"] = float(summary["mean"])
        elif isinstance(summary, list):  # field profile
            out.update({row["metric"]: float(row["mean"]) for row in summary})
        else:
            out.update({k: float(v) for k, v in data.items() if isinstance(v, (int, float))})
    return out


def _wide(results: pd.DataFrame) -> pd.DataFrame:
    index = [c for c in results.columns if c not in ("metric", "value")]
    return results.pivot_table(index=index, columns="metric", values="value").reset_index()


def write_study_report(
    study_dir: str | Path,
    path: str | Path | None = None,
    field_files: Sequence[str | Path] = (),
    dem_setting: dict | None = None,
) -> Path:
    """Write ``study_dir/report.html`` (or *path*) for a study folder."""
    study_dir = Path(study_dir)
    results = load_results(study_dir)
    if results.empty:
        raise InputError("study", str(study_dir), "a study folder with finished runs")
    wide = _wide(results)
    axes = [
        c for c in wide.columns if c not in ("run_id", "name") and c not in set(results["metric"])
    ]
    setting_axes = [a for a in axes if a != SEED_AXIS]
    report = HtmlReport(f"soilbin study report: {study_dir.name}")
    report.add_paragraph(
        f"{wide['run_id'].nunique()} finished runs; axes: {', '.join(axes) or 'none'}. "
        "Values in SI units; confidence intervals are Student-t 95 % over replicate seeds."
    )
    summary = summarize_study(study_dir)
    report.add_heading("Statistics")
    baseline = summary.attrs.get("baseline") if hasattr(summary, "attrs") else None
    caption = "Mean, SD and 95 % CI over replicates"
    if baseline:
        caption += f"; relative differences and Welch's t-test against the baseline {baseline}"
    report.add_table(summary, caption + ".")
    for axis in setting_axes:
        values = pd.to_numeric(wide[axis], errors="coerce")
        metrics = [m for m in TREND_METRICS if m in wide.columns]
        if values.notna().all() and values.nunique() > 1 and metrics:
            data = wide.assign(**{axis: values})
            report.add_heading(f"Trends against {axis}")
            report.add_figure(plot_trends(data, axis, metrics, TREND_METRICS), f"Against {axis}.")
            if "performance_index" in data.columns and data["performance_index"].notna().any():
                best = find_best_setting(data.dropna(subset=["performance_index"]), axis,
                                         "performance_index")  # fmt: skip
                report.add_paragraph(
                    f"The {axis} that maximises the performance index: {best.setting} "
                    f"(runner-up {best.runner_up}, Welch p = {best.welch_p:.3g})."
                )
    if field_files:
        field = read_field_results(field_files)
        chosen = wide
        for key, value in (dem_setting or {}).items():
            chosen = chosen[chosen[key].astype(str) == str(value)]
        if chosen.empty:
            raise InputError("dem_setting", dem_setting, "a setting present in the study")
        dem = {k: float(chosen[k].mean()) for k in FIELD_KEYS if k in chosen.columns}
        report.add_heading("DEM versus field")
        report.add_table(
            validation_table(field, dem),
            "Relative error (%) = (field − DEM) / field · 100, the paper's Table 4 convention; "
            f"DEM: mean of {len(chosen)} runs"
            + (f" at {dem_setting}" if dem_setting else "")
            + ".",
        )
    return report.write(path or study_dir / "report.html")
