"""``soilbin run``, ``soilbin bed`` and ``soilbin demo``: the soil-bin jobs."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import typer

from soilbin.commands.options import (
    Overwrite,
    Quiet,
    Settings,
    StudyFolder,
    parse_axis_settings,
)


def _print_metrics(metrics: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="metrics (SI)")
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    units = metrics.get("units", {})
    for key, value in metrics.items():
        if key == "units":
            continue
        shown = f"{value:.5g}" if isinstance(value, float) else str(value)
        table.add_row(key, shown, units.get(key, ""))
    Console().print(table)


def _print_table(frame, title: str) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title)
    for column in frame.columns:
        table.add_column(
            str(column), justify="left" if column in ("parameter", "unit") else "right"
        )
    for _, row in frame.iterrows():
        table.add_row(*[f"{v:.4g}" if isinstance(v, float) else str(v) for v in row])
    Console().print(table)


def _dump(scenario) -> str:
    from soilbin.config import dump_scenario

    return dump_scenario(scenario)


def _explain_failure(exc: Exception, scenario: Path, out: Path, bed, settings) -> None:
    """One line saying the run is kept and the command that continues it (with the setting to
    change, where the error names one)."""
    from soilbin.errors import CapacityError, InputError
    from soilbin.io.runfolder import partial_dir

    kept = partial_dir(out)
    if isinstance(exc, InputError) or not kept.is_dir():
        return
    extra = list(settings)
    if isinstance(exc, CapacityError) and exc.setting:
        extra = [s for s in extra if not s.startswith(exc.setting + "=")]
        extra.append(f"{exc.setting}={max(2 * (exc.needed or 1), 8)}")
    if isinstance(exc, FloatingPointError):
        extra.append("run.dt=<half the step in metrics or scenario>")
    command = f"soilbin run {scenario} --out {out}"
    if bed is not None:
        command += f" --bed {bed}"
    command += "".join(f" --set {s}" for s in extra)
    typer.echo(f"error: {exc} — the run is kept in {kept}; continue it with: {command}", err=True)
    raise SystemExit(2) from None


def register(app: typer.Typer) -> None:
    """Add ``run``, ``bed`` and ``demo``."""

    @app.command("run")
    def run_command(
        scenario: Path = typer.Argument(..., help="scenario TOML file"),
        out: Path = typer.Option(..., "--out", help="run folder to create"),
        bed: Path | None = typer.Option(None, "--bed", help="a prepared bed (bed.h5) to reuse"),
        save_bed: Path | None = typer.Option(None, "--save-bed", help="also save the bed here"),
        settings: Settings = (),
        overwrite: Overwrite = False,
        quiet: Quiet = False,
    ) -> None:
        """Prepare a bed (or reuse one) and run one tool pass; writes a run folder.

        An interrupted or failed run keeps its folder (.NAME.partial) and checkpoint: the same
        command continues it."""
        from soilbin import preflight
        from soilbin.config import load_scenario
        from soilbin.experiments.bed import load_bed
        from soilbin.experiments.subsoiling import run_subsoiling

        parsed = load_scenario(scenario, settings)
        preflight.check_output(out, overwrite)
        if save_bed is not None:
            preflight.check_output(save_bed, kind="file", field="--save-bed", parents=False)
        preflight.announce(preflight.check_scenario(parsed, bed_file=bed))
        progress = False if quiet else None
        reuse = load_bed(bed) if bed is not None else None
        try:
            metrics = run_subsoiling(parsed, reuse, out, progress=progress, overwrite=overwrite,
                                     save_bed_to=save_bed)  # fmt: skip
        except Exception as exc:
            _explain_failure(exc, scenario, out, bed, settings)
            raise
        _print_metrics(metrics)
        typer.echo(f"run folder: {out}")

    bed_app = typer.Typer(help="Soil-bed preparation.", no_args_is_help=True)
    app.add_typer(bed_app, name="bed")

    @bed_app.command("prepare")
    def bed_prepare(
        scenario: Path = typer.Argument(..., help="scenario TOML file (its [bed] table)"),
        out: Path = typer.Option(..., "--out", help="bed file to write (bed.h5)"),
        settings: Settings = (),
        quiet: Quiet = False,
    ) -> None:
        """Fill, settle, trim and relax a bed and save it for reuse.

        The preparation checkpoints into .NAME.preparation/ beside the bed file; the same
        command continues an interrupted one."""
        import json
        import shutil

        from soilbin import preflight
        from soilbin.config import load_scenario
        from soilbin.experiments.bed import prepare_bed
        from soilbin.experiments.bed import save_bed as write_bed

        parsed = load_scenario(scenario, settings)
        preflight.check_output(out, kind="file")
        preflight.announce(preflight.check_bed(parsed.bed, threads=parsed.run.threads))
        work = out.parent / f".{out.name}.preparation"
        work.mkdir(parents=True, exist_ok=True)
        bed = prepare_bed(parsed.bed, threads=parsed.run.threads,
                          progress=False if quiet else None, work_dir=work,
                          engine=parsed.run.engine_settings())  # fmt: skip
        write_bed(out, bed)
        shutil.rmtree(work, ignore_errors=True)
        typer.echo(json.dumps(bed.report["packing"], indent=2))
        typer.echo(f"bed: {out} ({bed.report['particles_kept']} particles)")

    @app.command("analyse")
    def analyse_command(
        run_dir: Path = typer.Argument(..., help="a finished run folder (soilbin run --out DIR)"),
        settings: Settings = (),
    ) -> None:
        """Measure a finished run again (metrics.json, forces.csv's draft, figures) from its
        folder alone, e.g. with another threshold; no DEM is run."""
        from soilbin.config import load_scenario
        from soilbin.errors import InputError
        from soilbin.experiments.subsoiling import FRAMES_FILE, measure_run

        if not (run_dir / FRAMES_FILE).is_file():
            raise InputError("run folder", str(run_dir), f"a finished run holding {FRAMES_FILE}")
        for item in settings:
            if not item.startswith("analysis."):
                raise InputError("--set", item, "analysis.KEY=VALUE (only the measurement "
                                 "changes without a new run)")  # fmt: skip
        scenario = load_scenario(run_dir / "scenario.toml", settings)
        metrics = measure_run(run_dir, scenario, source=Path.cwd())
        (run_dir / "scenario.toml").write_text(_dump(scenario))
        _print_metrics(metrics)
        typer.echo(f"run folder: {run_dir}")

    @app.command("report")
    def report_command(
        study_dir: StudyFolder,
        field: list[Path] = typer.Option(
            [], "--field", help="field JSON (soilbin field ... --json)"
        ),
        setting: list[str] = typer.Option(
            [], "--setting", help="DEM setting AXIS=VALUE to validate"
        ),
        out: Path | None = typer.Option(None, "--out", help="default: DIR/report.html"),
    ) -> None:
        """One HTML report of a study: statistics, trends, and DEM versus field."""
        from soilbin.report.study import write_study_report

        chosen = parse_axis_settings(setting, "--setting")
        typer.echo(f"report: {write_study_report(study_dir, out, field, chosen or None)}")

    @app.command("demo")
    def demo(
        out: Path = typer.Option(Path("demo"), "--out", help="output folder"),
        quiet: Quiet = False,
    ) -> None:
        """The main job: bioinspired versus conventional shank on one bed, with report.html."""
        import time
        import tomllib

        from soilbin import preflight
        from soilbin.config import parse_scenario
        from soilbin.experiments.comparison import compare_tools
        from soilbin.report.comparison import write_comparison_report

        text = resources.files("soilbin").joinpath("data/demo.toml").read_text()
        scenario = parse_scenario(tomllib.loads(text))
        tools = {"bioinspired": {"kind": "bioinspired"}, "conventional": {"kind": "conventional"}}
        preflight.check_output(out)
        preflight.announce(preflight.check_comparison(scenario, tools))
        start = time.perf_counter()
        comparison = compare_tools(
            scenario,
            tools,
            out,
            baseline="conventional",
            progress=False if quiet else None,
        )
        _print_table(comparison.table(), "bioinspired vs conventional shank (demo size)")
        report = write_comparison_report(
            comparison, scenario, Path(out) / "report.html",
            "soilbin demo: bioinspired versus conventional subsoiler shank",
        )  # fmt: skip
        typer.echo(f"report: {report}  ({time.perf_counter() - start:.0f} s)")
