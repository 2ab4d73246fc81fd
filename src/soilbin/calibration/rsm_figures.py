"""Contour plots of a fitted response surface, one panel per pair of factors."""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from soilbin.calibration.rsm import ResponseSurface
from soilbin.errors import InputError


def plot_response_contours(
    surface: ResponseSurface,
    path: str | Path,
    hold: Mapping[str, float] | None = None,
    target: float | None = None,
    resolution: int = 60,
) -> Path:
    """Draw filled contours of the predicted response over each pair of factors.

    Parameters
    ----------
    surface : ResponseSurface
        The fitted model.
    path : str or Path
        Image file to write (format from the suffix, e.g. ``.png``).
    hold : mapping, optional
        Actual values at which the factors not on a panel's axes are held; the design centre
        for any factor not given.
    target : float, optional
        Draw the level line of this response value in bold on every panel.
    resolution : int
        Grid points along each axis.

    Returns
    -------
    Path
        The written file.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from soilbin.calibration.doe import face_centred_ccd
    >>> from soilbin.calibration.rsm import fit_response_surface
    >>> design = face_centred_ccd({"a": (0.0, 1.0), "b": (0.0, 1.0)}, center_points=3)
    >>> design["y"] = design["a"] * design["b"] + ([0] * 8 + [-0.01, 0.0, 0.01])
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "contours.png"
    >>> plot_response_contours(fit_response_surface(design, "y", ["a", "b"]), out).exists()
    True
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    factors = list(surface.factors)
    hold = dict(hold or {})
    unknown = [name for name in hold if name not in factors]
    if unknown:
        raise InputError("hold", unknown, f"factor names among {factors}")
    if len(factors) < 2:
        raise InputError("factors", factors, "at least two factors for a contour plot")
    base = (surface.low + surface.high) / 2.0
    for i, name in enumerate(factors):
        base[i] = float(hold.get(name, base[i]))

    pairs = list(itertools.combinations(range(len(factors)), 2))
    ncols = min(3, len(pairs))
    nrows = -(-len(pairs) // ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(4.6 * ncols, 3.9 * nrows), dpi=110, squeeze=False
    )
    for ax, (i, j) in zip(axes.flat, pairs, strict=False):
        xi = np.linspace(surface.low[i], surface.high[i], resolution)
        xj = np.linspace(surface.low[j], surface.high[j], resolution)
        grid_i, grid_j = np.meshgrid(xi, xj)
        points = np.tile(base, (grid_i.size, 1))
        points[:, i], points[:, j] = grid_i.ravel(), grid_j.ravel()
        values = surface.predict_coded(surface.encode(points)).reshape(grid_i.shape)
        filled = ax.contourf(grid_i, grid_j, values, levels=14, cmap="viridis")
        lines = ax.contour(grid_i, grid_j, values, levels=7, colors="k", linewidths=0.5)
        ax.clabel(lines, fontsize=7, fmt="%.4g")
        if target is not None and values.min() <= target <= values.max():
            ax.contour(grid_i, grid_j, values, levels=[target], colors="r", linewidths=2.0)
        fig.colorbar(filled, ax=ax, label=surface.response)
        others = [f"{factors[m]} = {base[m]:.4g}" for m in range(len(factors)) if m not in (i, j)]
        ax.set_title(", ".join(others) or surface.response, fontsize=8)
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.set_xlabel(factors[i])
        ax.set_ylabel(factors[j])
    for ax in list(axes.flat)[len(pairs) :]:
        ax.set_visible(False)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out)
    plt.close(fig)
    return out
