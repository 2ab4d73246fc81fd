"""``soilbin study``: run a study, show its status, summarise its replicates.

``soilbin study STUDY.toml --out DIR`` is short for ``soilbin study run STUDY.toml --out DIR``.
"""

from __future__ import annotations

from pathlib import Path

import typer
from typer.core import TyperGroup

from soilbin.commands.options import Quiet, Settings, StudyFolder, parse_axis_settings
from soilbin.errors import InputError


class _StudyGroup(TyperGroup):
    """A command group whose ``run`` command is implied when the first argument is a file."""

    def parse_args(self, ctx, args):  # type: ignore[override]
        if args and not args[0].startswith("-") and args[0] not in self.commands:
            args = ["run", *args]
        return super().parse_args(ctx, args)


study_app = typer.Typer(
    cls=_StudyGroup,
    help="Run studies (sweeps and replicates) and summarise their results.",
    no_args_is_help=True,
)


@study_app.command("run")
def run_command(
    study_file: Path = typer.Argument(..., help="The study TOML file."),
    out: Path = typer.Option(..., "--out", help="The study folder (created; reused to resume)."),
    workers: int | None = typer.Option(
        None, "--workers", help="Worker processes of the local Dask cluster (default: CPUs)."
    ),
    scheduler: str | None = typer.Option(
        None,
        "--scheduler",
        help="Address of an existing Dask scheduler, or 'synchronous' to run in this process.",
    ),
    runner: str | None = typer.Option(
        None, "--runner", help="Run function 'package.module:function' (overrides the file)."
    ),
    bed_preparer: str | None = typer.Option(
        None, "--bed-preparer", help="Bed function 'package.module:function' (overrides the file)."
    ),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show progress."),
    quiet: Quiet = False,
    settings: Settings = (),
    threads: int = typer.Option(
        1, "--threads", help="Engine threads per worker (e.g. --workers 1 --threads 2)."
    ),
) -> None:
    """Run every run of STUDY_FILE not yet done into --out; exits 1 if any run failed."""
    from soilbin import preflight
    from soilbin.studies.runner import run_study
    from soilbin.studies.spec import load_study

    study = load_study(study_file, settings)
    preflight.check_output(out)
    preflight.announce(preflight.check_study(study, workers, scheduler, runner, bed_preparer))
    try:
        outcome = run_study(
            study,
            out,
            run_function=runner,
            prepare_bed_function=bed_preparer,
            workers=workers,
            scheduler=scheduler,
            progress=progress and not quiet,
            threads=threads,
        )
    except KeyboardInterrupt:
        typer.echo("interrupted: run the same command again to finish the study", err=True)
        raise typer.Exit(130) from None
    typer.echo(
        f"{study.name}: {outcome.total} runs; {outcome.skipped} already done, "
        f"{outcome.recovered} recovered, {outcome.done} done now, {outcome.failed} failed"
    )
    if not outcome.ok:
        typer.echo(f"failed runs are listed by: soilbin study status {out}", err=True)
        raise typer.Exit(1)


@study_app.command("status")
def status_command(study_dir: StudyFolder) -> None:
    """Count the runs of a study folder by status and show each failure's last error line."""
    from soilbin.studies.store import STORE_NAME, ResultsStore

    if not (study_dir / STORE_NAME).exists():
        raise InputError("study_dir", str(study_dir), f"a study folder holding {STORE_NAME}")
    with ResultsStore(study_dir) as store:
        counts = store.status_counts()
        runs = store.runs_frame()
        name = store.study_facts()["name"]
    typer.echo(f"{name}: " + ", ".join(f"{n} {status}" for status, n in counts.items()))
    for _, run in runs[runs["status"] == "failed"].iterrows():
        last_line = (run["error"] or "").strip().splitlines()[-1:] or [""]
        typer.echo(f"failed {run['id']} {run['name']}: {last_line[0]}")


@study_app.command("summary")
def summary_command(
    study_dir: StudyFolder,
    baseline: list[str] = typer.Option(
        [], "--baseline", help="Baseline setting AXIS=VALUE (repeat); default: the study file's."
    ),
    csv: Path | None = typer.Option(None, "--csv", help="Also write the table to this CSV file."),
) -> None:
    """Print mean, SD and 95 % CI over replicates, and differences against the baseline."""
    from soilbin.studies.aggregate import describe_baseline, summarize_study

    setting = parse_axis_settings(baseline, "--baseline") or None
    table = summarize_study(study_dir, baseline=setting)
    if "baseline" in table.columns and len(table):
        typer.echo(f"baseline: {table['baseline'].iloc[0]}")
    elif setting:
        typer.echo(f"baseline: {describe_baseline(setting)}")
    typer.echo(table.to_string(index=False))
    if csv is not None:
        table.to_csv(csv, index=False)


def register(app: typer.Typer) -> None:
    """Add the ``study`` command group to *app*."""
    app.add_typer(study_app, name="study")
