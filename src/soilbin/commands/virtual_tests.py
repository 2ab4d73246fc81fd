"""``soilbin repose``, ``soilbin packing`` and ``soilbin calibrate``: the virtual calibration
tests on the engine and the whole calibration pipeline."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    """Add the ``repose``, ``packing`` and ``calibrate`` commands to *app*."""

    @app.command("repose")
    def repose(
        scenario: Path = typer.Argument(..., help="Scenario TOML: [soil] and [test] tables."),
        out: Path = typer.Option(..., "--out", help="Run folder to write (must not exist)."),
        threads: int | None = typer.Option(None, "--threads", help="Engine threads."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing folder."),
    ) -> None:
        """Lifting-cylinder test: pile height (and angle of repose where a cone forms)."""
        from soilbin import preflight
        from soilbin.experiments.repose import ReposeScenario, load_model_file, run_repose_scenario

        config = load_model_file(ReposeScenario, scenario)
        preflight.check_output(out, overwrite)
        preflight.announce(preflight.check_repose(config, threads))
        folder, result = run_repose_scenario(config, out, scenario, threads, overwrite=overwrite)
        pile = result.pile
        angle = "no cone (dome)" if pile.angle_of_repose_deg is None else (
            f"{pile.angle_of_repose_deg:.1f}°")  # fmt: skip
        typer.echo(f"pile height {1e3 * pile.pile_height:.1f} mm, angle of repose {angle}, "
                   f"{pile.pile_particles} particles in the pile; run folder {folder}")  # fmt: skip

    @app.command("packing")
    def packing(
        scenario: Path = typer.Argument(..., help="Scenario TOML: [soil] and [test] tables."),
        out: Path = typer.Option(..., "--out", help="Run folder to write (must not exist)."),
        threads: int | None = typer.Option(None, "--threads", help="Engine threads."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing folder."),
    ) -> None:
        """Packing-density test: bulk density, solid fraction, coordination, mean overlap."""
        from soilbin import preflight
        from soilbin.experiments.packing import PackingScenario, run_packing_scenario
        from soilbin.experiments.repose import load_model_file

        config = load_model_file(PackingScenario, scenario)
        preflight.check_output(out, overwrite)
        preflight.announce(preflight.check_packing(config, threads))
        folder, r = run_packing_scenario(config, out, scenario, threads, overwrite=overwrite)
        typer.echo(f"bulk density {r.bulk_density:.1f} kg/m³, solid fraction "
                   f"{r.solid_fraction:.3f}, coordination {r.coordination_number:.2f}, mean "
                   f"overlap/R {r.mean_overlap_ratio:.3f} ({r.protocol}); run folder "
                   f"{folder}")  # fmt: skip

    @app.command("calibrate")
    def calibrate(
        config: Path = typer.Argument(..., help="Calibration TOML."),
        out: Path = typer.Option(..., "--out", help="Output folder (resumed if it exists)."),
        workers: int | None = typer.Option(None, "--workers", help="Parallel processes."),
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
        calibration = load_calibration_config(config)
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
