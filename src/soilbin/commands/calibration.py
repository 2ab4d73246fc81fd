"""``soilbin shear fit``, ``soilbin friction incline``, ``soilbin doe ccd``, ``soilbin rsm fit``
and ``soilbin rsm optimize``: the lab-test fits and response-surface tools of calibration."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import typer

from soilbin.commands.options import AsJson, print_json
from soilbin.errors import InputError


def _require_csv(path: Path) -> Path:
    if not path.is_file():
        raise InputError("file", str(path), "an existing CSV file")
    return path


def _read_table(path: Path) -> pd.DataFrame:
    return pd.read_csv(_require_csv(path))


def _factor_list(text: str) -> list[str]:
    names = [name.strip() for name in text.split(",") if name.strip()]
    if not names:
        raise InputError("--factors", text, "comma-separated factor column names")
    return names


def _fit_surface(data: Path, response: str, factors: str, reduce: float | None):
    from soilbin.calibration.rsm import fit_response_surface

    return fit_response_surface(_read_table(data), response, _factor_list(factors), reduce)


def _print_surface(surface) -> None:
    table = surface.anova.copy()
    table["df"] = table["df"].astype(int)
    with pd.option_context("display.width", 200, "display.max_colwidth", 60):
        typer.echo(f"ANOVA for {surface.response} (coded units, Type II sums of squares)")
        typer.echo(table.to_string(float_format=lambda v: f"{v:.6g}", na_rep=""))
    if surface.removed_terms:
        typer.echo(f"removed (p > {surface.reduce_alpha}): {', '.join(surface.removed_terms)}")
    typer.echo(
        f"R² = {surface.r2:.4f}  adj R² = {surface.adj_r2:.4f}  pred R² = {surface.pred_r2:.4f}"
        f"  adeq precision = {surface.adeq_precision:.2f}  CV = {surface.cv_percent:.3f} %"
        f"  std dev = {surface.std_dev:.4g}  mean = {surface.mean:.6g}"
    )
    coefficients = pd.DataFrame(
        {"coded": surface.coefficients_coded, "actual": surface.coefficients_actual}
    )
    typer.echo(coefficients.to_string(float_format=lambda v: f"{v:.6g}"))


def register(app: typer.Typer) -> None:
    """Add the ``shear``, ``friction``, ``doe`` and ``rsm`` command groups to *app*."""
    shear_app = typer.Typer(help="Direct shear test fits.", no_args_is_help=True)
    friction_app = typer.Typer(help="Friction coefficients from lab tests.", no_args_is_help=True)
    doe_app = typer.Typer(help="Designs of experiments.", no_args_is_help=True)
    rsm_app = typer.Typer(help="Quadratic response surfaces.", no_args_is_help=True)

    @shear_app.command("fit")
    def shear_fit(
        file: Path = typer.Argument(..., help="CSV with normal and shear stress columns (Pa)."),
        as_json: AsJson = False,
        figure: Path | None = typer.Option(None, "--figure", help="Write the envelope plot."),
    ) -> None:
        """Fit a Mohr–Coulomb envelope: intercept (cohesion/adhesion, Pa) and friction angle."""
        from soilbin.calibration.shear import (
            fit_mohr_coulomb,
            plot_failure_envelope,
            read_shear_tests,
        )

        sigma, tau = read_shear_tests(_require_csv(file))
        fit = fit_mohr_coulomb(sigma, tau)
        if figure is not None:
            plot_failure_envelope(fit, sigma, tau, figure)
        if as_json:
            return print_json(fit.to_dict())
        typer.echo(
            f"intercept (cohesion/adhesion) = {fit.intercept_Pa:.6g} ± {fit.intercept_se_Pa:.3g} Pa"
            f"  (as an adhesion energy density: {fit.intercept_Pa:.6g} J/m³)"
        )
        typer.echo(
            f"friction angle = {fit.friction_angle_deg:.4g} ± {fit.friction_angle_se_deg:.3g}°"
            f"  (tan φ = {fit.friction_coefficient:.4g} ± {fit.friction_coefficient_se:.3g})"
        )
        typer.echo(
            f"R² = {fit.r_squared:.5f}  ({fit.n_points} tests at {fit.n_normal_stresses} "
            "normal stresses)"
        )
        if figure is not None:
            typer.echo(f"figure: {figure}")

    @friction_app.command("incline")
    def friction_incline(
        angles: list[float] = typer.Argument(..., help="Sliding angles, degrees."),
        as_json: AsJson = False,
    ) -> None:
        """Static friction coefficient μ = tan θ of each inclined-plane test, mean ± SD."""
        from soilbin.calibration.friction import friction_from_incline

        result = friction_from_incline(angles)
        if as_json:
            return print_json(result.to_dict())
        for angle, mu in zip(result.angles_deg, result.coefficients, strict=True):
            typer.echo(f"θ = {angle:g}°  μ = {mu:.4f}")
        spread = "n/a (one test)" if result.std != result.std else f"{result.std:.4f}"
        typer.echo(f"μ = {result.mean:.4f} ± {spread} (mean ± SD, n = {len(angles)})")

    @doe_app.command("ccd")
    def doe_ccd(
        factor: list[str] = typer.Option(..., "--factor", help="NAME:LOW:HIGH, repeatable."),
        out: Path = typer.Option(..., "--out", help="CSV file to write."),
        center: int = typer.Option(5, "--center", help="Centre replicates."),
        face: str = typer.Option("ccf", "--face", help="Axial placement: ccf (α = 1) only."),
        seed: int | None = typer.Option(None, "--seed", help="Randomise the run order."),
        randomize: bool = typer.Option(False, "--randomize", help="Randomise the run order."),
    ) -> None:
        """Write a face-centred central composite design (coded and actual columns)."""
        from soilbin.calibration.doe import face_centred_ccd, parse_factor_spec

        if face != "ccf":
            raise InputError("--face", face, "ccf (face-centred, α = 1)")
        factors: dict[str, tuple[float, float]] = {}
        for spec in factor:
            name, bounds = parse_factor_spec(spec)
            if name in factors:
                raise InputError("--factor", name, "each factor name once")
            factors[name] = bounds
        design = face_centred_ccd(factors, center, randomize or seed is not None, seed)
        design.to_csv(out, index=False)
        k = len(factors)
        typer.echo(
            f"wrote {len(design)} runs ({2**k} corners, {2 * k} face points, {center} centre) "
            f"to {out}"
        )

    @rsm_app.command("fit")
    def rsm_fit(
        data: Path = typer.Argument(..., help="CSV with factor and response columns."),
        response: str = typer.Option(..., "--response", help="Response column."),
        factors: str = typer.Option(..., "--factors", help="Comma-separated factor columns."),
        reduce: float | None = typer.Option(None, "--reduce", help="Drop terms with p > ALPHA."),
        as_json: AsJson = False,
        contours: Path | None = typer.Option(None, "--contours", help="Write contour plots."),
    ) -> None:
        """Fit a quadratic response surface in coded units with ANOVA and lack of fit."""
        surface = _fit_surface(data, response, factors, reduce)
        if contours is not None:
            from soilbin.calibration.rsm_figures import plot_response_contours

            plot_response_contours(surface, contours)
        if as_json:
            return print_json(surface.to_dict())
        _print_surface(surface)

    @rsm_app.command("optimize")
    def rsm_optimize(
        data: Path = typer.Argument(..., help="CSV with factor and response columns."),
        response: str = typer.Option(..., "--response", help="Response column."),
        factors: str = typer.Option(..., "--factors", help="Comma-separated factor columns."),
        target: float = typer.Option(..., "--target", help="Response value to hit."),
        reduce: float | None = typer.Option(None, "--reduce", help="Drop terms with p > ALPHA."),
        as_json: AsJson = False,
    ) -> None:
        """Factor settings in the design space whose prediction hits the target."""
        from soilbin.calibration.rsm import optimize_to_target

        best = optimize_to_target(_fit_surface(data, response, factors, reduce), target)
        if as_json:
            return print_json(best)
        for name, value in best["factors"].items():
            typer.echo(f"{name} = {value:.6g}  (coded {best['coded'][name]:+.4f})")
        status = "" if best["target_met"] else "  (target outside the model's range: nearest)"
        typer.echo(f"predicted {response} = {best['predicted']:.6g}, target {target:g}{status}")
        typer.echo(f"tie-break: {best['rule']}")

    app.add_typer(shear_app, name="shear")
    app.add_typer(friction_app, name="friction")
    app.add_typer(doe_app, name="doe")
    app.add_typer(rsm_app, name="rsm")
