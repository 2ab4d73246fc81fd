"""Figures of tool geometry: the claw profile over its photo, and both shanks' side views.

Both write PNG files with matplotlib's object interface (no global pyplot state).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Arc
from matplotlib.patches import Polygon as PolygonPatch

from soilbin.geometry.shanks import (
    PAPER_SHARE,
    bioinspired_side_view,
    conventional_side_view,
    default_claw_arcs,
)


def _label(ax, point, text: str, colour: str, offset: tuple[float, float]) -> None:
    """A point's name next to it, with a leader line."""
    ax.annotate(
        text, point, xytext=offset, textcoords="offset points", fontsize=7, color="k",
        bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": colour, "alpha": 0.85},
        arrowprops={"arrowstyle": "-", "color": colour, "lw": 0.8},
    )  # fmt: skip


def plot_claw_profile(profile, photo: np.ndarray, path: str | Path) -> Path:
    """Draw the photo with the edge points, the fitted curves, the tip and the c-point over it.

    The fits, in the shank's frame, are drawn back on the photo through the claw's frame (tip,
    axis to the middle of the base section, forward towards the inner edge), however the claw
    lies.

    Parameters
    ----------
    profile : soilbin.geometry.profile.ClawProfile
        The extracted profile.
    photo : numpy.ndarray
        The photo it came from.
    path : str or pathlib.Path
        PNG to write.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    fig = Figure(figsize=(6.0, 6.0 * photo.shape[0] / max(photo.shape[1], 1) + 0.5))
    ax = fig.add_subplot()
    ax.imshow(photo, cmap="gray" if photo.ndim == 2 else None)
    px_per_m = profile.claw_length_m / profile.scale_m_per_px / profile.length_m  # shank m → px
    tip, axis, forward = (np.asarray(v) for v in (profile.tip_px, profile.axis_px,
                                                   profile.forward_px))  # fmt: skip
    z = np.linspace(0.0, profile.length_m, 200)
    for fit, points, colour, name in (
        (profile.inner, profile.inner_px, "tab:red", "inner (soil-engaging)"),
        (profile.outer, profile.outer_px, "tab:blue", "outer (dorsal)"),
    ):
        ax.plot(points[:, 0], points[:, 1], ".", ms=1.5, color=colour, label=f"{name} edge")
        x = np.polyval(fit.coefficients, z)
        curve = (
            tip + np.multiply.outer(z * px_per_m, axis) + np.multiply.outer(x * px_per_m, forward)
        )
        ax.plot(
            *curve.T,
            "-",
            lw=1.2,
            color="k" if colour == "tab:red" else "0.3",
            label=f"{name} fit, degree {fit.degree}, R² = {fit.r2:.4f}",
        )
    c_point = np.asarray(profile.c_point_px)
    how = "detected" if profile.c_point_detected else "given"
    middle = tip + axis * profile.length_m * px_per_m
    ax.plot(*np.column_stack([tip, middle]), ":", color="gold", lw=1.0, label="claw axis (z)")
    ax.plot(*np.column_stack([c_point, 2 * middle - c_point]), "--", color="gold", lw=1.0,
            label="base section")  # fmt: skip
    ax.plot(*c_point, "o", color="gold", mec="k", label=f"c-point ({how})")
    ax.plot(*tip, "^", color="lime", mec="k", label="tip")
    away = 24.0 * forward * np.array([1.0, -1.0])  # label offsets in points, y up
    _label(ax, c_point, f"c-point ({how})\n({c_point[0]:.0f}, {c_point[1]:.0f}) px", "gold",
           tuple(away))  # fmt: skip
    _label(ax, tip, "tip", "lime", tuple(-24.0 * axis * np.array([1.0, -1.0])))
    x1, y1, x2, y2 = profile.settings["ref_points_px"]
    ax.plot([x1, x2], [y1, y2], "+--", color="m", label="reference points")
    ax.set_title(
        f"Claw profile, S = {profile.scale_m_per_px * 1e3:.4f} mm/px; inner edge on the "
        f"{profile.inner_side} (tip down)",
        fontsize=9,
    )
    ax.legend(loc="best", fontsize=6)
    ax.set_axis_off()
    path = Path(path)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    return path


def _draw_tool(ax, shank, share, title: str) -> None:
    ax.add_patch(
        PolygonPatch(np.asarray(shank.exterior.coords) * 1e3, fc="0.8", ec="k", label="shank")
    )
    ax.add_patch(
        PolygonPatch(np.asarray(share.exterior.coords) * 1e3, fc="tab:orange", ec="k", alpha=0.8)
    )
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlabel("x, travel direction [mm]")
    ax.grid(True, lw=0.3)


def _annotate_share(ax, rake_angle_deg: float, share_length: float) -> None:
    alpha = np.radians(rake_angle_deg)
    ax.add_patch(Arc((0, 0), 60, 60, theta1=180 - rake_angle_deg, theta2=180, color="k"))
    ax.plot([-45, 0], [0, 0], "k:", lw=0.8)
    ax.text(-42, 4, "α", fontsize=10)
    end = np.array([-np.cos(alpha), np.sin(alpha)]) * share_length * 1e3
    offset = np.array([np.sin(alpha), np.cos(alpha)]) * -12
    ax.annotate("", end + offset, offset, arrowprops={"arrowstyle": "<->", "lw": 0.8})
    ax.text(*(0.5 * end + 2.2 * offset), "L3", fontsize=9, ha="center", va="center")


def plot_shank_side_profiles(
    path: str | Path,
    rake_angle_deg: float = 35.0,
    profile: str | Path | Mapping | None = None,
) -> Path:
    """Side views of the bioinspired and the conventional shank, with Figure 4's parameters.

    The drawing shows where soilbin puts each of the paper's Figure 4 parameters (see
    :mod:`soilbin.geometry.shanks`): α and L3 on the share, L2 on the shank chords, R1 and R2 on
    the built-in claw curve; the lateral widths L1 and L4 are listed below the plots.

    Parameters
    ----------
    path : str or pathlib.Path
        PNG to write.
    rake_angle_deg : float
        Rake angle of the shares [deg].
    profile : path, mapping or None
        Claw profile of the bioinspired shank; None: the built-in claw curve.

    Returns
    -------
    pathlib.Path
        The PNG, ``path``.

    Examples
    --------
    >>> import tempfile, os
    >>> plot_shank_side_profiles(os.path.join(tempfile.mkdtemp(), "shanks.png")).suffix
    '.png'
    """
    claw_band, claw_share = bioinspired_side_view(rake_angle_deg, profile)
    plate, share = conventional_side_view(rake_angle_deg)
    fig = Figure(figsize=(10.0, 6.5))
    ax_bio, ax_conv = fig.subplots(1, 2, sharey=True)
    _draw_tool(ax_bio, claw_band, claw_share, "(a) bioinspired shank")
    _draw_tool(ax_conv, plate, share, "(b) conventional straight chisel shank")
    for ax in (ax_bio, ax_conv):
        _annotate_share(ax, rake_angle_deg, PAPER_SHARE.length)
    ax_bio.set_ylabel("z, up from the share tip [mm]")

    x0, _, x1, z1 = (v * 1e3 for v in plate.bounds)
    ax_conv.annotate("", (x0, z1 + 8), (x1, z1 + 8), arrowprops={"arrowstyle": "<->", "lw": 0.8})
    ax_conv.text(0.5 * (x0 + x1), z1 + 12, "L2", ha="center", fontsize=9)
    if profile is None:
        top = np.asarray(claw_band.exterior.coords) * 1e3
        z_top = top[:, 1].max()
        front_top, back_top = top[top[:, 1] == z_top][:, 0].max(), top[:, 0].min()
        ax_bio.annotate(
            "", (back_top, z_top + 8), (front_top, z_top + 8),
            arrowprops={"arrowstyle": "<->", "lw": 0.8},
        )  # fmt: skip
        ax_bio.text(0.5 * (back_top + front_top), z_top + 12, "L2", ha="center", fontsize=9)
        nose = claw_band.bounds[1] * 1e3  # the claw tip, at the middle of the share's nose
        for (centre_x, centre_z, _), name in zip(default_claw_arcs(), ("R1", "R2"), strict=True):
            centre = np.array([centre_x * 1e3, centre_z * 1e3 + nose])
            ax_bio.plot([centre[0], 0.0], [centre[1], nose], "k--", lw=0.6)
            ax_bio.plot(*centre, "k+")
            ax_bio.text(*(0.5 * centre + [4.0, nose / 2]), name, fontsize=9)
    fig.text(
        0.5,
        -0.02,
        f"α = {rake_angle_deg:g}° share rake angle; L3 = 165 mm share length; "
        "L4 = 40 mm share width and L1 = 25 mm shank width (both lateral, y);\n"
        "L2 = 80 mm shank chord; R1 = 145 mm and R2 = 230 mm: front and back arc radii of "
        "the built-in claw curve",
        ha="center",
        fontsize=7,
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    return path
