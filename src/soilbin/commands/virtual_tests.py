"""``soilbin repose``, ``soilbin packing`` and ``soilbin calibrate``: the virtual calibration
tests on the engine and the whole calibration pipeline."""

from __future__ import annotations

from pathlib import Path

import typer

from soilbin.commands.options import Overwrite, Quiet, Settings, Threads


def _add_test_command(app: typer.Typer, name: str, parts, summary) -> None:
    """Add ``soilbin NAME SCENARIO --out DIR``, a virtual test into a run folder: *parts*
    returns the test's ``(model, check, run)`` (imported when the command runs); *summary*
    turns the run's ``(folder, result)`` into the line it prints, and its docstring is the
    command's help."""

    @app.command(name, help=summary.__doc__)
    def command(
        scenario: Path = typer.Argument(..., help="Scenario TOML: [soil] and [test] tables."),
        out: Path = typer.Option(..., "--out", help="Run folder to write (must not exist)."),
        threads: Threads = None,
        overwrite: Overwrite = False,
        settings: Settings = (),
        quiet: Quiet = False,
    ) -> None:
        from soilbin import preflight
        from soilbin.config import load_model_file

        model, check, run = parts()
        config = load_model_file(model, scenario, settings)
        preflight.check_output(out, overwrite)
        preflight.announce(check(config, threads))
        progress = False if quiet else None
        typer.echo(summary(*run(config, out, scenario, threads, progress, overwrite=overwrite)))


def _repose_parts():
    from soilbin.config import ReposeScenario
    from soilbin.experiments.virtual_test import run_virtual_test
    from soilbin.preflight import check_repose

    return ReposeScenario, check_repose, run_virtual_test


def _repose(folder: Path, result) -> str:
    """Lifting-cylinder test: pile height (and angle of repose where a cone forms)."""
    pile = result.pile
    angle = "no cone (dome)" if pile.angle_of_repose_deg is None else (
        f"{pile.angle_of_repose_deg:.1f}°")  # fmt: skip
    return (f"pile height {1e3 * pile.pile_height:.1f} mm, angle of repose {angle}, "
            f"{pile.pile_particles} particles in the pile; run folder {folder}")  # fmt: skip


def _packing_parts():
    from soilbin.config import PackingScenario
    from soilbin.experiments.virtual_test import run_virtual_test
    from soilbin.preflight import check_packing

    return PackingScenario, check_packing, run_virtual_test


def _packing(folder: Path, r) -> str:
    """Packing-density test: bulk density, solid fraction, coordination, mean overlap."""
    return (f"bulk density {r.bulk_density:.1f} kg/m³, solid fraction {r.solid_fraction:.3f}, "
            f"coordination {r.coordination_number:.2f}, mean overlap/R "
            f"{r.mean_overlap_ratio:.3f} ({r.protocol}); run folder {folder}")  # fmt: skip


def register(app: typer.Typer) -> None:
    """Add the ``repose``, ``packing`` and ``calibrate`` commands to *app*."""
    _add_test_command(app, "repose", _repose_parts, _repose)
    _add_test_command(app, "packing", _packing_parts, _packing)

    @app.command("calibrate")
    def calibrate(
        config: Path = typer.Argument(..., help="Calibration TOML."),
        out: Path = typer.Option(..., "--out", help="Output folder (resumed if it exists)."),
        workers: int | None = typer.Option(None, "--workers", help="Parallel processes."),
        settings: Settings = (),
    ) -> None:
        """Friction search on the pile height, CCD of packing tests, response surface,
        optimum and confirmation, repeated until both targets are met; resumable. Writes
        design.csv, calibration.json, soil.toml and report.html into OUT."""
        from soilbin import preflight
        from soilbin.calibration.calibrate import calibrate as run
        from soilbin.calibration.calibrate import load_calibration_config
        from soilbin.errors import InputError

        if workers is not None and workers < 1:
            raise InputError("--workers", workers, ">= 1")
        calibration = load_calibration_config(config, settings)
        preflight.check_output(out)
        preflight.announce(preflight.check_calibration(calibration, workers))
        document = run(calibration, out, workers)
        friction = document["friction"]
        if friction is not None:
            typer.echo(f"{friction['parameter']} = {friction['value']:.4g}: pile height "
                       f"{1e3 * friction['pile_height']:.1f} mm (target "
                       f"{1e3 * friction['target']:.1f} mm)")  # fmt: skip
        packing = document["packing"]
        factors = ", ".join(f"{k} = {v:.5g}" for k, v in packing["optimum"]["factors"].items())
        c = packing["confirmation"]
        typer.echo(f"optimum {factors}; confirmation {c['bulk_density']:.1f} kg/m³ against "
                   f"{c['target']:.1f} ({c['error_percent']:+.2f} %); {document['runs']} "
                   f"virtual tests run; report {Path(out) / 'report.html'}")  # fmt: skip
        for name, t in document["targets"].items():
            typer.echo(f"{name}: {t['value']:.5g} against {t['target']:.5g} ± "
                       f"{t['tolerance']:.3g}: target met {t['target_met']}")  # fmt: skip
        typer.echo(f"soil file (bed.soil_file = ...): {Path(out) / 'soil.toml'}")
