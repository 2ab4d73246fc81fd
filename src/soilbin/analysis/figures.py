"""Plain matplotlib figures of one pass's (and one pile's) results; each writes a PNG to ``path``.

Uses ``matplotlib.figure.Figure`` directly (no pyplot state), so it is safe in workers.
Axes are labelled in mm and N, the units the field reads.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from soilbin.analysis.draft import DraftResult
from soilbin.analysis.failure_zone import FailureZone
from soilbin.analysis.lattice import FurrowBoundary, HeatMap
from soilbin.analysis.pile import PileMeasure
from soilbin.analysis.surface import SurfaceMetrics


def plot_draft_force(tool_x, draft_series, result: DraftResult, path) -> Path:
    """Draft against tool displacement with the collection zone and its mean shaded; the
    mean's label carries the trend over the zone, and says when the draft is not steady.

    Examples
    --------
    >>> import tempfile, os
    >>> x = np.linspace(0, 1, 50); r = DraftResult(1.0, 0.0, 0.5, 1.0, 25, True)
    >>> p = plot_draft_force(x, np.ones(50), r, os.path.join(tempfile.mkdtemp(), "d.png"))
    >>> p.exists()
    True
    """
    fig = Figure(figsize=(6, 3.5))
    ax = fig.subplots()
    x = np.asarray(tool_x) * 1e3
    ax.plot(x, draft_series, lw=0.8, label="draft")
    ax.axvspan(result.x_start * 1e3, result.x_end * 1e3, alpha=0.15, label="collection zone")
    ax.hlines(
        result.draft_force,
        result.x_start * 1e3,
        result.x_end * 1e3,
        colors="k",
        label=f"mean {result.draft_force:.0f} ± {result.draft_force_sd:.0f} N, trend "
        f"{result.trend:.0f} N/m" + ("" if result.steady else ": not steady"),
    )
    ax.set(xlabel="tool displacement (mm)", ylabel="draft force (N)")
    ax.legend(loc="lower right", fontsize=8)
    return _save(fig, path)


def plot_heat_map(heat_map: HeatMap, boundary: FurrowBoundary | None, path) -> Path:
    """Particle-count heat map with a colour bar and the extracted boundary drawn on it."""
    fig = Figure(figsize=(6, 3.5))
    ax = fig.subplots()
    extent = [
        heat_map.y_edges[0] * 1e3,
        heat_map.y_edges[-1] * 1e3,
        heat_map.z_edges[0] * 1e3,
        heat_map.z_edges[-1] * 1e3,
    ]
    image = ax.imshow(
        heat_map.counts, origin="lower", extent=extent, aspect="equal", cmap="viridis"
    )
    fig.colorbar(image, ax=ax, label="particles per cell")
    if boundary is not None:
        top = heat_map.z_edges[-1]
        ax.plot(
            boundary.y * 1e3,
            (top - boundary.depth) * 1e3,
            "r-",
            lw=1.5,
            label=f"boundary, area {boundary.area * 1e6:.0f} mm²",
        )
        ax.legend(loc="lower right", fontsize=8)
    ax.set(xlabel="lateral position y (mm)", ylabel="z (mm)")
    return _save(fig, path)


def plot_failure_zone(zone: FailureZone, path) -> Path:
    """Share of each cell's soil the tool displaced, with the failure boundary drawn on it.

    Examples
    --------
    >>> import tempfile, os
    >>> from soilbin.analysis.failure_zone import find_failure_zone
    >>> from soilbin.analysis.frames import AnalysisZone
    >>> x = np.random.default_rng(1).uniform([0, -0.05, -0.05], [0.1, 0.05, 0], (2000, 3))
    >>> moved = x + (np.abs(x[:, 1:2]) < 0.02) * [0, 0, 0.01]
    >>> found = find_failure_zone(x, moved, AnalysisZone(0, 0.1, -0.05, 0.05, -0.05, 0), 0.004)
    >>> plot_failure_zone(found, os.path.join(tempfile.mkdtemp(), "f.png")).suffix
    '.png'
    """
    fig = Figure(figsize=(6, 3.5))
    ax = fig.subplots()
    extent = [zone.y_edges[0] * 1e3, zone.y_edges[-1] * 1e3, zone.z_edges[0] * 1e3,
              zone.z_edges[-1] * 1e3]  # fmt: skip
    image = ax.imshow(zone.share, origin="lower", extent=extent, aspect="equal", cmap="magma",
                      vmin=0.0, vmax=1.0)  # fmt: skip
    fig.colorbar(image, ax=ax, label=f"share moved > {zone.displacement * 1e3:.1f} mm")
    top = zone.z_edges[-1]
    ax.plot(zone.y_centres * 1e3, (top - zone.depth) * 1e3, "c-", lw=1.5,
            label=f"failure boundary, area {zone.area * 1e6:.0f} mm²")  # fmt: skip
    ax.legend(loc="lower right", fontsize=8)
    ax.set(xlabel="lateral position y (mm)", ylabel="pre-tillage z (mm)")
    return _save(fig, path)


def plot_surface_profile(y, z, metrics: SurfaceMetrics, path, *, level: float = 0.0) -> Path:
    """Surface profile with the furrow width, lateral soil throw and ridge height drawn on it.

    Examples
    --------
    >>> import tempfile, os
    >>> from soilbin.analysis.surface import measure_surface_profile
    >>> y = np.array([-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3])
    >>> z = np.array([0.0, 0.0, 0.03, -0.09, 0.03, 0.0, 0.0])
    >>> p = plot_surface_profile(y, z, measure_surface_profile(y, z),
    ...                          os.path.join(tempfile.mkdtemp(), "s.png"))
    >>> p.exists()
    True
    """
    fig = Figure(figsize=(6, 4.3))
    ax = fig.subplots()
    draw_surface_measures(ax, y, z, metrics, level=level)
    # below the axes: inside, it covered a crest of the profile it explains
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2)
    return _save(fig, path)


def draw_surface_measures(
    ax, y, z, metrics: SurfaceMetrics, *, level: float = 0.0, label: str = "surface"
) -> None:
    """Draw a surface profile (mm, height above ``level``) and its Figure 7b measures on ``ax``.

    The furrow width is an arrow along the original surface between the ends of the disturbed
    surface, the lateral soil throw an arrow between the ridge crests, the ridge height an arrow
    from the original surface up to the higher crest (see :mod:`soilbin.analysis.surface`).
    """
    y_mm = np.asarray(y, dtype=float) * 1e3
    h_mm = (np.asarray(z, dtype=float) - level) * 1e3
    ax.plot(y_mm, h_mm, "k.-", lw=1, ms=3, label=label)
    ax.axhline(0.0, color="grey", ls="--", lw=0.8, label="original surface")
    top = max(float(np.nanmax(h_mm)), 1.0)
    if metrics.furrow_range is not None:
        ends = np.asarray(metrics.furrow_range) * 1e3
        width = f"furrow width {metrics.furrow_width * 1e3:.0f} mm"
        _arrow(ax, (ends[0], 0.0), (ends[1], 0.0), "tab:blue")
        ax.plot(ends, [0.0, 0.0], "|", color="tab:blue", ms=12, label=width)
    crests = [c for c in (metrics.left_crest, metrics.right_crest) if c is not None]
    if metrics.throw_range is not None:
        ends = np.asarray(metrics.throw_range) * 1e3
        _arrow(ax, (ends[0], 1.15 * top), (ends[1], 1.15 * top), "tab:orange")
        ax.vlines(ends, 0.0, 1.15 * top, colors="tab:orange", lw=0.6, ls=":")
        throw = f"lateral soil throw {metrics.lateral_soil_throw * 1e3:.0f} mm (crest to crest)"
        crest_y, crest_h = (np.array([c[i] for c in crests]) * 1e3 for i in (0, 1))
        ax.plot(crest_y, crest_h, "v", color="tab:orange", label=throw)
        highest = int(np.argmax(crest_h))
        _arrow(ax, (crest_y[highest], 0.0), (crest_y[highest], crest_h[highest]), "tab:red")
        ridge = f"ridge height {metrics.ridge_height * 1e3:.0f} mm"
        ax.plot([], [], color="tab:red", label=ridge)
    ax.set_ylim(top=1.3 * top)
    ax.set(xlabel="lateral position y (mm)", ylabel="height above original surface (mm)")


def _arrow(ax, start, end, color) -> None:
    ax.annotate("", xy=end, xytext=start, arrowprops={"arrowstyle": "<->", "color": color})


def plot_layer_distribution(fractions, layer_edges, path, *, labels=None) -> Path:
    """Bar chart of the share of disturbed particles per depth layer (top layer first).

    ``fractions`` is one sequence, or a dict ``{tool name: fractions}`` for side-by-side bars.
    """
    series = fractions if isinstance(fractions, dict) else {"": fractions}
    edges = np.asarray(layer_edges) * 1e3
    names = labels or [f"{a:.0f}–{b:.0f} mm" for a, b in itertools.pairwise(edges)]
    fig = Figure(figsize=(5, 3.2))
    ax = fig.subplots()
    width = 0.8 / len(series)
    for k, (name, values) in enumerate(series.items()):
        position = np.arange(len(names)) + (k - (len(series) - 1) / 2) * width
        ax.bar(position, 100 * np.asarray(values), width, label=name or None)
    ax.set_xticks(np.arange(len(names)), names)
    ax.set(xlabel="depth layer", ylabel="share of disturbed particles (%)")
    if len(series) > 1:
        ax.legend(fontsize=8)
    return _save(fig, path)


def plot_pile(
    position, radius, pile: PileMeasure, path, cap_radius: float, cap_depth: float
) -> Path:
    """Side view of a lifting-cylinder pile: the particles in a central slab (x–z), the cap
    (inner radius *cap_radius*, depth *cap_depth*, m), the surface profile and the fitted
    flank line; written to *path* (PNG).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from soilbin.analysis.pile import measure_pile
    >>> x, r = np.array([[0, 0, 0.004], [0.008, 0, 0.004]]), np.full(2, 0.004)
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "pile.png"
    >>> plot_pile(x, r, measure_pile(x, r), out, 0.05, 0.028).exists()
    True
    """
    from matplotlib.collections import EllipseCollection

    x, y, z = np.asarray(position).T
    radius = np.asarray(radius)
    slab = np.abs(y) <= 2.0 * float(radius.mean())
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.subplots()
    mm = 1e3
    ax.add_collection(
        EllipseCollection(
            2 * radius[slab] * mm,
            2 * radius[slab] * mm,
            0.0,
            units="xy",
            offsets=np.c_[x[slab], z[slab]] * mm,
            offset_transform=ax.transData,
            facecolors="#b08850",
            edgecolors="#5a4020",
            linewidths=0.4,
        )
    )
    for side in (-1, 1):
        ax.plot([side * cap_radius * mm] * 2, [0, cap_depth * mm], color="k", lw=2)
    ax.axhline(0.0, color="k", lw=1)
    pr = np.array(pile.profile_radius) * mm
    ph = np.array(pile.profile_height) * mm
    ax.plot(np.r_[-pr[::-1], pr], np.r_[ph[::-1], ph], "b.-", lw=1, label="surface profile")
    if pile.cone_formed:
        rr = np.linspace(0.0, cap_radius, 20)
        line = (pile.fit_intercept + pile.fit_slope * rr) * mm
        ax.plot(rr * mm, line, "r--", label=f"angle of repose {pile.angle_of_repose_deg:.1f}°")
    height = pile.pile_height * mm
    ax.axhline(height, color="g", ls=":", label=f"pile height {height:.1f} mm")
    span = max(2.0 * cap_radius, float(np.abs(x).max() + radius.max())) * mm
    ax.set_xlim(-span, span)
    ax.set_ylim(-2, max(pile.pile_height * 1.6, cap_depth * 2) * mm)
    ax.set_aspect("equal")
    ax.set(xlabel="x (mm)", ylabel="z (mm)")
    ax.set_title("Lifting-cylinder pile, side view (|y| ≤ 1 diameter)", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    return _save(fig, path)


def _save(fig: Figure, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
