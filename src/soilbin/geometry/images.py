"""Synthetic claw photographs drawn from a known profile, to test the image-to-profile chain.

No claw photo ships with the paper, so tests and demonstrations draw one: a curved claw, tip
down, soil-engaging (inner) edge facing the image's right, whose two edges are known
polynomials x(z), at a known scale, on a background with a lighting gradient and noise, with
two bright reference marks on the claw (which the hole filling removes again). Above the c-point
a short claw root narrows, so the claw is widest at the c-point.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import skimage.io
from scipy import ndimage
from skimage.draw import disk, polygon

from soilbin.errors import InputError

FRONT_SHAPE = (0.45, -0.9, 0.0)
"""Inner (front) edge of the synthetic claw, x / L = Σ a_k (z / L)^k, highest power first."""
BACK_SHAPE = (0.6, -1.5, 0.0)
"""Outer (back) edge of the synthetic claw, same form."""


@dataclass(frozen=True)
class SyntheticClaw:
    """A drawn claw image and the truth it was drawn from.

    Attributes
    ----------
    image : numpy.ndarray
        RGB image, shape (rows, columns, 3), uint8.
    scale_m_per_px : float
        Size of one pixel [m].
    ref_points_px : tuple of float
        The two reference marks (x1, y1, x2, y2) [px], x the column, y the row.
    ref_distance_m : float
        Their distance [m].
    tip_px, c_point_px : tuple of float
        Claw tip and c-point (column, row) [px]; the c-point is on the inner edge.
    claw_length_m : float
        Height of the c-point above the tip [m].
    inner_coefficients, outer_coefficients : tuple of float
        The edges x(z) [m], z the height above the tip, x forward, highest power first.
    """

    image: np.ndarray
    scale_m_per_px: float
    ref_points_px: tuple[float, float, float, float]
    ref_distance_m: float
    tip_px: tuple[float, float]
    c_point_px: tuple[float, float]
    claw_length_m: float
    inner_coefficients: tuple[float, ...]
    outer_coefficients: tuple[float, ...]


def _edge_coefficients(shape: tuple[float, ...], length: float) -> tuple[float, ...]:
    degree = len(shape) - 1
    return tuple(a * length ** (1 - (degree - i)) for i, a in enumerate(shape))


def draw_synthetic_claw(
    path: str | Path | None = None,
    *,
    claw_length: float = 0.06,
    scale_m_per_px: float = 1e-4,
    root_fraction: float = 0.2,
    noise: float = 0.03,
    lighting_gradient: float = 0.3,
    margin_px: int = 40,
    seed: int = 0,
) -> SyntheticClaw:
    """Draw a claw photo from the known profile and optionally save it (PNG, JPEG, ...).

    Parameters
    ----------
    path : str, pathlib.Path or None
        Where to save the image; the suffix picks the format. None: do not save.
    claw_length : float
        Height of the c-point above the tip [m].
    scale_m_per_px : float
        Pixel size [m].
    root_fraction : float
        Height of the narrowing root above the c-point, as a fraction of ``claw_length``.
    noise : float
        Standard deviation of the Gaussian pixel noise, as a fraction of full scale.
    lighting_gradient : float
        Fractional drop of the illumination from the image's top-left to bottom-right corner.
    margin_px : int
        Background border around the claw [px].
    seed : int
        Seed of the noise.

    Returns
    -------
    SyntheticClaw
        The image and its truth.

    Examples
    --------
    >>> claw = draw_synthetic_claw(scale_m_per_px=4e-4)
    >>> claw.image.dtype.name, round(claw.ref_distance_m, 4)
    ('uint8', 0.0283)
    """
    for field, value in (("claw_length", claw_length), ("scale_m_per_px", scale_m_per_px)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(field, value, "a positive number of metres")
    if not 0 <= root_fraction <= 1:
        raise InputError("root_fraction", root_fraction, "in [0, 1]")
    if not (0 <= noise < 0.5 and 0 <= lighting_gradient < 1):
        raise InputError(
            "noise, lighting_gradient", (noise, lighting_gradient), "in [0, 0.5), [0, 1)"
        )
    front = np.poly1d(_edge_coefficients(FRONT_SHAPE, claw_length))
    back = np.poly1d(_edge_coefficients(BACK_SHAPE, claw_length))

    px = 1.0 / scale_m_per_px
    z = np.linspace(0.0, claw_length, 400)
    x_front_top, x_back_top = front(claw_length), back(claw_length)
    root_top = claw_length * (1.0 + root_fraction)
    root_back_top = x_back_top + 0.5 * (x_front_top - x_back_top)
    outline_x = np.concatenate([front(z), [x_front_top, root_back_top], back(z[::-1])])
    outline_z = np.concatenate([z, [root_top, root_top], z[::-1]])

    x_min = min(outline_x.min(), 0.0)
    tip_col = margin_px + (0.0 - x_min) * px
    tip_row = margin_px + root_top * px
    n_rows = int(np.ceil(tip_row + margin_px))
    n_cols = int(np.ceil(tip_col + max(outline_x.max(), 0.0) * px + margin_px))

    def to_px(x, zz):
        return tip_col + np.asarray(x) * px, tip_row - np.asarray(zz) * px

    cols, rows = to_px(outline_x, outline_z)
    claw = np.zeros((n_rows, n_cols))
    rr, cc = polygon(rows, cols, shape=claw.shape)
    claw[rr, cc] = 1.0
    marks = []
    for u in (0.35, 0.75):
        zz = u * claw_length
        mark = to_px(0.5 * (front(zz) + back(zz)), zz)
        marks.append(mark)
        rr, cc = disk((mark[1], mark[0]), 4.0, shape=claw.shape)
        claw[rr, cc] = 2.0  # reference mark: a bright dot on the claw
    claw_mask = ndimage.gaussian_filter((claw == 1.0).astype(float), 0.8)
    mark_mask = ndimage.gaussian_filter((claw == 2.0).astype(float), 0.8)

    background = np.array([0.80, 0.78, 0.70])
    claw_colour = np.array([0.30, 0.22, 0.15])
    mark_colour = np.array([0.95, 0.95, 0.90])
    rgb = (
        background * (1.0 - claw_mask - mark_mask)[..., None]
        + claw_colour * claw_mask[..., None]
        + mark_colour * mark_mask[..., None]
    )
    row_grid, col_grid = np.mgrid[0:n_rows, 0:n_cols]
    lighting = 1.0 - lighting_gradient * 0.5 * (row_grid / n_rows + col_grid / n_cols)
    rng = np.random.default_rng(seed)
    rgb = rgb * lighting[..., None] + rng.normal(0.0, noise, rgb.shape)
    image = (np.clip(rgb, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)

    ref = (marks[0][0], marks[0][1], marks[1][0], marks[1][1])
    c_point = to_px(x_front_top, claw_length)
    result = SyntheticClaw(
        image=image,
        scale_m_per_px=float(scale_m_per_px),
        ref_points_px=tuple(float(v) for v in ref),
        ref_distance_m=float(np.hypot(ref[2] - ref[0], ref[3] - ref[1]) * scale_m_per_px),
        tip_px=(float(tip_col), float(tip_row)),
        c_point_px=(float(c_point[0]), float(c_point[1])),
        claw_length_m=float(claw_length),
        inner_coefficients=tuple(float(c) for c in front.coeffs),
        outer_coefficients=tuple(float(c) for c in back.coeffs),
    )
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        skimage.io.imsave(path, image, check_contrast=False)
    return result
