"""``soilbin field draft`` and ``soilbin field profile``: field load-cell and profiler files."""

from __future__ import annotations

from pathlib import Path

import typer

from soilbin.commands.options import AsJson, print_json
from soilbin.errors import InputError
from soilbin.field.files import parse_number_list
from soilbin.field.loadcells import analyze_draft_file
from soilbin.field.profiler import PROFILE_UNITS, analyze_profile_file
from soilbin.field.speed import compute_operating_speed

field_app = typer.Typer(
    help="Field data: load-cell draft and pin-profiler furrow scans.", no_args_is_help=True
)

_MM = {"m": ("mm", 1e3), "m2": ("mm2", 1e6)}


def _pm(summary: dict, scale: float = 1.0, digits: int = 1) -> str:
    mean, sd = summary["mean"] * scale, summary["sd"] * scale
    sd_text = "n/a" if sd != sd else f"{sd:.{digits}f}"
    return f"{mean:.{digits}f} ± {sd_text} (n = {summary['n']})"


_DRAFT_HELP = (
    "Net horizontal draft (sum of F_i cos θ_i), steady-state mean ± SD, CV, replicates. "
    "Without --start/--end each pass is trimmed automatically: the window runs from the first "
    "to the last sample whose running median lies within --tolerance-sd robust SDs of the "
    "median of the pass's middle half."
)


@field_app.command("draft", help=_DRAFT_HELP)
def draft(
    file: Path = typer.Argument(
        ..., help="Load-cell CSV: time (s), channels (N), optional replicate."
    ),
    angles: str = typer.Option(
        None,
        "--angles",
        help="Mounting angles from the travel direction, degrees: '0,20,45'. "
        "Default: the file's '# angles_deg =' line.",
    ),
    start: float = typer.Option(None, "--start", help="Steady-state window start (s)."),
    end: float = typer.Option(None, "--end", help="Steady-state window end (s)."),
    tolerance_sd: float = typer.Option(
        2.0,
        "--tolerance-sd",
        help="Automatic window: band around the central median, in "
        "robust SDs (see soilbin.field.loadcells).",
    ),
    series_out: Path = typer.Option(None, "--series-out", help="Write the draft series CSV."),
    as_json: AsJson = False,
) -> None:
    """Net horizontal draft of a load-cell file (help text: ``_DRAFT_HELP``)."""
    if (start is None) != (end is None):
        raise InputError("window", (start, end), "both --start and --end, or neither")
    window = (start, end) if start is not None else None
    angles_deg = parse_number_list(angles, "angles") if angles is not None else None
    result = analyze_draft_file(file, angles_deg, window, tolerance_sd)
    if series_out is not None:
        result.series.to_csv(series_out, index=False)
    summary = result.summary.to_dict()
    if as_json:
        payload = {
            "file": str(file),
            "angles_deg": list(result.angles_deg),
            "window_rule": result.window_rule,
            "unit": "N",
            "passes": result.passes.to_dict(orient="records"),
            "summary": summary,
        }
        return print_json(payload)
    typer.echo(f"file: {file}")
    typer.echo(f"mounting angles (deg): {', '.join(f'{a:g}' for a in result.angles_deg)}")
    typer.echo(f"steady-state window: {result.window_rule}")
    typer.echo(result.passes.to_string(index=False, float_format=lambda v: f"{v:.1f}"))
    if summary["n"] > 1:
        typer.echo(
            f"draft force over passes (N): {_pm(summary)}, CV {summary['cv_percent']:.1f} %,"
            f" 95 % CI [{summary['ci_low']:.1f}, {summary['ci_high']:.1f}]"
        )
    else:
        row = result.passes.iloc[0]
        typer.echo(
            f"draft force (N): {row['draft_mean']:.1f} ± {row['draft_sd']:.1f}, "
            f"CV {row['draft_cv_percent']:.1f} %"
        )


@field_app.command("profile")
def profile(
    file: Path = typer.Argument(
        ..., help="Profiler CSV: location, pin or y, surface_z, boundary_z."
    ),
    distance: float = typer.Option(None, "--distance", help="Timed travel distance (m)."),
    time: list[float] = typer.Option(None, "--time", help="Time over --distance (s); repeatable."),
    tolerance: float = typer.Option(
        0.0,
        "--tolerance",
        help="Surface deviation (m) from the original level that still counts as level.",
    ),
    as_json: AsJson = False,
) -> None:
    """Furrow area, width, depth, lateral soil throw and ridge height per location, mean ± SD.

    Heights in the file are in m relative to the undisturbed surface (up positive); the metric
    definitions are in soilbin.field.profiler. Text output prints mm, JSON stays in SI.
    """
    if (distance is None) != (not time):
        raise InputError("speed", (distance, time), "both --distance and --time, or neither")
    result = analyze_profile_file(file, tolerance)
    speed = compute_operating_speed(distance, time).to_dict() if distance is not None else None
    if as_json:
        payload = {
            "file": str(file),
            "units": {**PROFILE_UNITS, "operating_speed": "m/s"},
            "locations": result.locations.to_dict(orient="records"),
            "summary": result.summary.to_dict(orient="records"),
            "operating_speed": speed,
        }
        return print_json(payload)
    typer.echo(f"file: {file}")
    shown = result.locations.copy()
    for metric, unit in PROFILE_UNITS.items():
        label, scale = _MM[unit]
        shown[f"{metric} ({label})"] = shown.pop(metric) * scale
    typer.echo(shown.to_string(index=False, float_format=lambda v: f"{v:.1f}"))
    for row in result.summary.to_dict(orient="records"):
        label, scale = _MM[row["unit"]]
        typer.echo(f"{row['metric']} ({label}): {_pm(row, scale)}")
    if speed is not None:
        typer.echo(f"operating speed (m/s): {_pm(speed, digits=3)}")


def register(app: typer.Typer) -> None:
    """Add the ``field`` command group to *app*."""
    app.add_typer(field_app, name="field")
