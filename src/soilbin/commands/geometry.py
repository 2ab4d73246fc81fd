"""``soilbin profile``, ``soilbin shank ...`` and ``soilbin mesh import``: tool geometry."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated

import typer

from soilbin.commands.options import print_json
from soilbin.errors import InputError

# the options the shank commands share
MeshOut = Annotated[Path, typer.Option(help="Mesh file to write (.stl, .obj, .ply).")]
Rake = Annotated[float, typer.Option(help="Share rake angle α [deg].")]
ClawProfile = Annotated[
    Path, typer.Option(help="profile.json; the built-in claw curve if omitted.")
]


def _numbers(text: str, count: int, field: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        raise InputError(field, text, f"{count} comma-separated numbers")
    return values


def register(app: typer.Typer) -> None:
    """Add the ``profile``, ``shank`` and ``mesh`` commands to *app*."""

    @app.command()
    def profile(
        image: Path = typer.Argument(
            ..., help="Claw photo (PNG, JPEG, ...) on a plain table, any orientation."
        ),
        ref_points: str = typer.Option(
            ..., help="Reference marks X1,Y1,X2,Y2 [px]; marks on the claw also pick it out."
        ),
        ref_distance: float = typer.Option(..., help="Measured distance between the marks [m]."),
        out: Path = typer.Option(..., help="Output folder."),
        c_point: str = typer.Option(
            None, help="c-point X,Y [px] on the inner edge; detected (widest section) if omitted."
        ),
        length: float = typer.Option(0.35, help="Shank length the profile is scaled to [m]."),
        width: float = typer.Option(0.025, help="Lateral width of the shank [m]."),
        threshold: float = typer.Option(
            None, help="Gray level of the lighting-flattened photo; Otsu if omitted."
        ),
        morph_radius: int = typer.Option(2, help="Opening/closing disk radius [px]."),
        sigma: float = typer.Option(1.0, help="Canny σ [px] (MATLAB's default is 1.4142)."),
        low_threshold: float = typer.Option(None, help="Canny low threshold."),
        high_threshold: float = typer.Option(None, help="Canny high threshold."),
        tip: str = typer.Option(
            "auto", help="Which end is the tip: auto (the narrower) or up, down, left, right."
        ),
        inner: str = typer.Option(
            "auto", help="Inner edge: auto (the concave one) or left, right seen tip down."
        ),
        facing: str = typer.Option(None, hidden=True, help="Deprecated: use --inner."),
        r2_min: float = typer.Option(0.995, help="R² each edge fit must reach."),
        max_degree: int = typer.Option(10, help="Highest polynomial degree tried."),
    ) -> None:
        """Claw photo → profile.json, shank.stl and profile.png (the paper's section 2.1)."""
        from soilbin.geometry.profile import extract_claw_profile, write_profile_outputs

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DeprecationWarning)
            result = extract_claw_profile(
                image,
                _numbers(ref_points, 4, "ref_points"),
                ref_distance,
                c_point=None if c_point is None else _numbers(c_point, 2, "c_point"),
                length=length,
                width=width,
                threshold=threshold,
                morph_radius_px=morph_radius,
                sigma=sigma,
                low_threshold=low_threshold,
                high_threshold=high_threshold,
                tip=tip,
                inner=inner,
                facing=facing,
                r2_min=r2_min,
                max_degree=max_degree,
            )
        for warning in caught:
            typer.echo(f"warning: {warning.message}", err=True)
        paths = write_profile_outputs(result, image, out)
        how = "detected" if result.c_point_detected else "given"
        tip_col, tip_row = result.tip_px
        c_col, c_row = result.c_point_px
        typer.echo(
            f"scale: {result.scale_m_per_px:.6g} m/px; tip ({tip_col:.1f}, {tip_row:.1f}) px; "
            f"c-point ({how}) ({c_col:.1f}, {c_row:.1f}) px; inner edge on the "
            f"{result.inner_side} (tip down); claw {result.claw_length_m * 1e3:.1f} mm"
        )
        for name, fit in (("inner", result.inner), ("outer", result.outer)):
            typer.echo(f"{name}: degree {fit.degree}, R² = {fit.r2:.5f}")
        typer.echo("wrote " + ", ".join(str(p) for p in paths.values()))

    shank_app = typer.Typer(help="Parametric subsoiler shanks (STL, metres, tip at the origin).")
    app.add_typer(shank_app, name="shank")

    @shank_app.command("conventional")
    def shank_conventional(out: MeshOut, rake: Rake = 35.0) -> None:
        """The conventional straight chisel shank with its share."""
        from soilbin.geometry import build_conventional_shank, describe_tool_mesh, save_tool_mesh

        mesh = build_conventional_shank(rake)
        _report(save_tool_mesh(mesh, out), describe_tool_mesh(mesh))

    @shank_app.command("bioinspired")
    def shank_bioinspired(out: MeshOut, rake: Rake = 35.0, profile: ClawProfile = None) -> None:
        """The claw-curved (bioinspired) shank with its share."""
        from soilbin.geometry import build_bioinspired_shank, describe_tool_mesh, save_tool_mesh

        mesh = build_bioinspired_shank(rake, profile)
        _report(save_tool_mesh(mesh, out), describe_tool_mesh(mesh))

    @shank_app.command("figure")
    def shank_figure(
        out: Path = typer.Option(..., help="PNG to write."),
        rake: Rake = 35.0,
        profile: ClawProfile = None,
    ) -> None:
        """Side profiles of both shanks, with the paper's Figure 4 parameters marked."""
        from soilbin.geometry.figures import plot_shank_side_profiles

        typer.echo(f"wrote {plot_shank_side_profiles(out, rake, profile)}")

    mesh_app = typer.Typer(help="Tool meshes: import any STL, OBJ or PLY in metres.")
    app.add_typer(mesh_app, name="mesh")

    @mesh_app.command("import")
    def mesh_import(
        file: Path = typer.Argument(..., help="STL, OBJ or PLY tool mesh."),
        out: Path = typer.Option(..., help="Mesh file to write, in metres."),
        units: str = typer.Option("m", help="Unit of the file: m, cm, mm, in, ft."),
    ) -> None:
        """Read a tool mesh, convert it to metres, check it and write it."""
        from soilbin.geometry import describe_tool_mesh, load_tool_mesh, save_tool_mesh

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            mesh = load_tool_mesh(file, units=units)
        for warning in caught:
            typer.echo(f"warning: {warning.message}", err=True)
        _report(save_tool_mesh(mesh, out), describe_tool_mesh(mesh))


def _report(path: Path, summary: dict) -> None:
    typer.echo(f"wrote {path}")
    print_json(summary)
