"""Claw photo → edges → polynomial profile → shank band, the paper's section 2.1.

The chain: scale S = D_a / D_p from two reference marks; grayscale; binarise (Otsu by default,
or a given threshold); morphological opening and closing (erosion and dilation); keep the
largest blob and fill its holes (``scipy.ndimage.binary_fill_holes``, MATLAB's
``imfill(…, 'holes')``); Canny edges of the mask (the claw's outer boundary); split the boundary
into the inner (soil-engaging) and the outer (dorsal) edge; keep the part below the c-point;
fit each edge with a polynomial x = p(z), raising the degree until R² reaches the target; place
the tip where the two fitted edges meet; scale so the claw below the c-point is ``length`` high.

The photo must show the claw tip down with its inner edge facing the image's right
(``facing="left"`` mirrors it). The profile's frame: z the height above the tip, x forward
(towards the inner edge), both in metres after scaling.

Canny: scikit-image's ``canny`` defaults are σ = 1 and hysteresis thresholds of 10 % and 20 %
of the image's dtype range; MATLAB's ``edge(I, 'canny')`` uses σ = √2 and picks its thresholds
from the gradient histogram (high: 70 % of pixels are non-edges, low = 0.4 × high). Both find
the same boundary of a clean filled mask, which is what is fed to the detector here; pass
``sigma=2 ** 0.5`` to mimic MATLAB's smoothing, and explicit thresholds (in units of the mask's
smoothed gradient, 0 … 1) to pin them.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import skimage.io
from numpy.polynomial import Polynomial
from scipy import ndimage
from skimage.color import rgb2gray
from skimage.feature import canny
from skimage.filters import threshold_otsu
from skimage.morphology import disk
from skimage.util import img_as_float

from soilbin.errors import InputError


@dataclass(frozen=True)
class EdgeFit:
    """A polynomial fit x = p(z) of one claw edge.

    Attributes
    ----------
    degree : int
        Polynomial degree.
    coefficients : list of float
        Highest power first, for x [m] as a function of z [m] (``numpy.polyval`` order).
    r2 : float
        Coefficient of determination of the fit.
    """

    degree: int
    coefficients: list[float]
    r2: float

    def to_dict(self) -> dict:
        """The fit as JSON-ready values."""
        return {"degree": self.degree, "coefficients": self.coefficients, "r2": self.r2}


@dataclass(frozen=True)
class ClawProfile:
    """A claw's scaled profile and how it was found.

    Attributes
    ----------
    scale_m_per_px : float
        Photo scale S = D_a / D_p [m/px].
    inner, outer : EdgeFit
        Inner (front, soil-engaging) and outer (back, dorsal) edges in the shank frame [m].
    length_m, width_m : float
        Shank band height above the tip and lateral width [m].
    claw_length_m : float
        Real height of the c-point above the tip [m].
    c_point_px, tip_px : tuple of float
        c-point (on the inner edge) and tip, (column, row) [px].
    c_point_detected : bool
        Whether the c-point was detected (True) or given.
    settings : dict
        Threshold, morphology and Canny settings used.
    inner_px, outer_px : numpy.ndarray
        Edge points used for the fits, shape (n, 2), (column, row) [px].
    """

    scale_m_per_px: float
    inner: EdgeFit
    outer: EdgeFit
    length_m: float
    width_m: float
    claw_length_m: float
    c_point_px: tuple[float, float]
    tip_px: tuple[float, float]
    c_point_detected: bool
    settings: dict
    inner_px: np.ndarray = field(repr=False)
    outer_px: np.ndarray = field(repr=False)

    def to_dict(self) -> dict:
        """The contents of ``profile.json``."""
        return {
            "scale_m_per_px": self.scale_m_per_px,
            "inner": self.inner.to_dict(),
            "outer": self.outer.to_dict(),
            "length_m": self.length_m,
            "width_m": self.width_m,
            "claw_length_m": self.claw_length_m,
            "c_point_px": list(self.c_point_px),
            "c_point_detected": self.c_point_detected,
            "tip_px": list(self.tip_px),
            "frame": "x forward (towards the inner edge), z up from the claw tip, metres",
            "settings": self.settings,
        }


def measure_scale(ref_points: tuple[float, float, float, float], ref_distance: float) -> float:
    """Scale factor S = D_a / D_p [m/px] from two marked points and their measured distance.

    Parameters
    ----------
    ref_points : (float, float, float, float)
        The marks (x1, y1, x2, y2) in pixels (x the column, y the row).
    ref_distance : float
        Their distance D_a measured on the claw [m].

    Returns
    -------
    float
        Metres per pixel.

    Examples
    --------
    >>> measure_scale((0.0, 0.0, 300.0, 400.0), 0.05)
    0.0001
    """
    if len(ref_points) != 4 or not np.all(np.isfinite(ref_points)):
        raise InputError("ref_points", ref_points, "four numbers X1,Y1,X2,Y2 in pixels")
    if not (np.isfinite(ref_distance) and ref_distance > 0):
        raise InputError("ref_distance", ref_distance, "a positive distance in metres")
    x1, y1, x2, y2 = (float(v) for v in ref_points)
    distance_px = float(np.hypot(x2 - x1, y2 - y1))
    if distance_px == 0:
        raise InputError("ref_points", ref_points, "two distinct points")
    return float(ref_distance) / distance_px


def segment_claw(
    gray: np.ndarray, threshold: float | None = None, morph_radius_px: int = 2
) -> tuple[np.ndarray, float]:
    """Binary mask of the claw: threshold, opening and closing, largest blob, holes filled.

    The claw is the side of the threshold that the image border is not on, so dark claws on a
    light background and light claws on a dark one both work.

    Parameters
    ----------
    gray : numpy.ndarray
        Grayscale image, values in [0, 1].
    threshold : float or None
        Gray level in (0, 1); None: Otsu's threshold.
    morph_radius_px : int
        Radius of the disk used for opening and closing [px]; 0 skips them.

    Returns
    -------
    (numpy.ndarray, float)
        The boolean mask and the threshold used.

    Examples
    --------
    >>> img = np.ones((40, 40)); img[10:30, 15:25] = 0.2
    >>> mask, t = segment_claw(img, morph_radius_px=0)
    >>> int(mask.sum())
    200
    """
    if threshold is None:
        threshold = float(threshold_otsu(gray))
    elif not 0 < threshold < 1:
        raise InputError("threshold", threshold, "a gray level in (0, 1)")
    if morph_radius_px < 0:
        raise InputError("morph_radius_px", morph_radius_px, "a radius ≥ 0 in pixels")
    border = np.concatenate([gray[0], gray[-1], gray[:, 0], gray[:, -1]])
    mask = gray < threshold if np.median(border) >= threshold else gray > threshold
    if morph_radius_px > 0:
        footprint = disk(morph_radius_px)
        mask = ndimage.binary_opening(mask, structure=footprint)
        mask = ndimage.binary_closing(mask, structure=footprint, border_value=0)
    labels, n = ndimage.label(mask)
    if n == 0:
        raise InputError("image", "no object found", "a claw that differs from the background")
    sizes = ndimage.sum_labels(mask, labels, index=np.arange(1, n + 1))
    mask = labels == 1 + int(np.argmax(sizes))
    return ndimage.binary_fill_holes(mask), threshold


def _edge_runs(row_cols: np.ndarray) -> tuple[float, float]:
    """Centres of the leftmost and rightmost runs of consecutive edge pixels in a row."""
    breaks = np.flatnonzero(np.diff(row_cols) > 1)
    first_end = breaks[0] + 1 if breaks.size else row_cols.size
    last_start = breaks[-1] + 1 if breaks.size else 0
    return float(row_cols[:first_end].mean()), float(row_cols[last_start:].mean())


def split_claw_edges(edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per image row, the left and right boundary of the claw from its edge pixels.

    Parameters
    ----------
    edges : numpy.ndarray
        Boolean edge image of the claw's outer boundary.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        Rows, left-edge columns and right-edge columns [px], each the centre of the outermost
        run of edge pixels in that row.

    Examples
    --------
    >>> e = np.zeros((3, 6), bool); e[:, 1] = e[:, 4] = True
    >>> split_claw_edges(e)[2].tolist()
    [4.0, 4.0, 4.0]
    """
    rows, lefts, rights = [], [], []
    for row in np.flatnonzero(edges.any(axis=1)):
        left, right = _edge_runs(np.flatnonzero(edges[row]))
        rows.append(row)
        lefts.append(left)
        rights.append(right)
    return np.array(rows, dtype=float), np.array(lefts), np.array(rights)


def _r2(x: np.ndarray, fitted: np.ndarray) -> float:
    ss_res = float(np.sum((x - fitted) ** 2))
    ss_tot = float(np.sum((x - x.mean()) ** 2))
    if ss_tot == 0:
        return 1.0 if ss_res <= 1e-30 else 0.0
    return 1.0 - ss_res / ss_tot


def fit_edge_polynomial(
    z: np.ndarray,
    x: np.ndarray,
    *,
    r2_min: float = 0.995,
    max_degree: int = 10,
    edge: str = "edge",
) -> tuple[Polynomial, float]:
    """Fit x = p(z), raising the degree from 1 until R² ≥ ``r2_min``.

    Parameters
    ----------
    z, x : numpy.ndarray
        Edge points (any consistent length unit).
    r2_min : float
        Target coefficient of determination, in (0, 1].
    max_degree : int
        Highest degree tried.
    edge : str
        Name of the edge, for the error message.

    Returns
    -------
    (numpy.polynomial.Polynomial, float)
        The fit (``Polynomial.fit``, scaled domain) and its R².

    Raises
    ------
    InputError
        If no degree up to ``max_degree`` reaches ``r2_min``.

    Examples
    --------
    >>> z = np.linspace(0, 1, 50)
    >>> p, r2 = fit_edge_polynomial(z, 1 - 2 * z + 3 * z**2)
    >>> p.degree(), r2 > 0.999
    (2, True)
    """
    if not 0 < r2_min <= 1:
        raise InputError("r2_min", r2_min, "in (0, 1]")
    if not (isinstance(max_degree, int) and max_degree >= 1):
        raise InputError("max_degree", max_degree, "an integer ≥ 1")
    best = (-np.inf, 0)
    for degree in range(1, max_degree + 1):
        if z.size <= degree + 1:
            break
        poly = Polynomial.fit(z, x, degree)
        r2 = _r2(x, poly(z))
        if r2 >= r2_min:
            return poly, r2
        best = max(best, (r2, degree))
    raise InputError(
        "max_degree",
        max_degree,
        f"high enough for R² ≥ {r2_min} on the {edge} edge ({z.size} points; best R² "
        f"{best[0]:.4f} at degree {best[1]}): raise it or lower r2_min",
    )


def _tip_height(inner: Polynomial, outer: Polynomial, z_low: float, span: float) -> float:
    """Height (same units as the fits) where the two edges meet, near the lowest edge row."""
    gap = inner - outer
    roots = gap.roots()
    real = roots[np.abs(roots.imag) < 1e-9].real
    near = real[(real > z_low - 0.1 * span) & (real < z_low + 0.1 * span)]
    if near.size:
        return float(near[np.argmin(np.abs(near - z_low))])
    return z_low


def _load_gray(image: str | Path | np.ndarray) -> np.ndarray:
    if isinstance(image, str | Path):
        try:
            with warnings.catch_warnings():  # imageio's plugin probing warns on unreadable files
                warnings.simplefilter("ignore", DeprecationWarning)
                image = skimage.io.imread(image)
        except Exception as exc:  # imageio raises several types for unreadable files
            raise InputError("image", str(image), f"a readable image file ({exc})") from exc
    image = np.asarray(image)
    if image.ndim == 3 and image.shape[2] in (3, 4):
        image = rgb2gray(image[..., :3])
    elif image.ndim != 2:
        raise InputError("image", f"shape {image.shape}", "a grayscale, RGB or RGBA image")
    return img_as_float(image)


def extract_claw_profile(
    image: str | Path | np.ndarray,
    ref_points: tuple[float, float, float, float],
    ref_distance: float,
    *,
    c_point: tuple[float, float] | None = None,
    length: float = 0.35,
    width: float = 0.025,
    threshold: float | None = None,
    morph_radius_px: int = 2,
    sigma: float = 1.0,
    low_threshold: float | None = None,
    high_threshold: float | None = None,
    facing: str = "right",
    r2_min: float = 0.995,
    max_degree: int = 10,
) -> ClawProfile:
    """A claw photo's inner and outer edges as polynomials, scaled to a shank of ``length``.

    Parameters
    ----------
    image : str, pathlib.Path or numpy.ndarray
        Photo (PNG, JPEG, ... or an array), claw tip down, inner edge facing ``facing``.
    ref_points : (float, float, float, float)
        Reference marks (x1, y1, x2, y2) [px].
    ref_distance : float
        Measured distance between the marks [m].
    c_point : (float, float) or None
        The c-point (column, row) [px]; only the claw below it is kept. None: detected as the
        row where the claw is widest (the claw's base), and reported.
    length, width : float
        Height of the scaled shank band above its tip and its lateral width [m].
    threshold : float or None
        Binarisation gray level in (0, 1); None: Otsu.
    morph_radius_px : int
        Disk radius of the opening and closing [px].
    sigma, low_threshold, high_threshold : float
        Canny settings (scikit-image meaning; see the module docstring for MATLAB's).
    facing : {"right", "left"}
        Side of the image the inner (soil-engaging) edge faces.
    r2_min : float
        R² each edge fit must reach.
    max_degree : int
        Highest polynomial degree tried.

    Returns
    -------
    ClawProfile
        Fits in the shank frame [m] and the edge points used [px].

    Examples
    --------
    >>> from soilbin.geometry.images import draw_synthetic_claw
    >>> claw = draw_synthetic_claw(scale_m_per_px=4e-4)
    >>> p = extract_claw_profile(claw.image, claw.ref_points_px, claw.ref_distance_m)
    >>> p.inner.degree, round(p.scale_m_per_px, 6)
    (2, 0.0004)
    """
    scale = measure_scale(ref_points, ref_distance)
    for name, value in (("length", length), ("width", width)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(name, value, "a positive number of metres")
    if facing not in ("right", "left"):
        raise InputError("facing", facing, "right or left")
    if not (np.isfinite(sigma) and sigma > 0):
        raise InputError("sigma", sigma, "a positive number of pixels")
    gray = _load_gray(image)
    mask, threshold_used = segment_claw(gray, threshold, morph_radius_px)
    edges = canny(
        mask.astype(float), sigma=sigma, low_threshold=low_threshold, high_threshold=high_threshold
    )
    rows, lefts, rights = split_claw_edges(edges)
    if rows.size < 5:
        raise InputError("image", f"{rows.size} edge rows", "a claw at least 5 pixels high")
    inner_cols, outer_cols = (rights, lefts) if facing == "right" else (lefts, rights)

    tip_row = rows.max()
    order = np.argsort(-rows)  # from the tip upwards
    if c_point is None:
        widths = np.abs(rights - lefts)[order]
        c_index = order[int(np.argmax(widths))]
        c_point = (float(inner_cols[c_index]), float(rows[c_index]))
        detected = True
    else:
        if len(c_point) != 2 or not np.all(np.isfinite(c_point)):
            raise InputError("c_point", c_point, "two numbers X,Y in pixels")
        c_point = (float(c_point[0]), float(c_point[1]))
        detected = False
    keep = rows >= c_point[1]
    if keep.sum() < 5 or c_point[1] >= tip_row:
        raise InputError("c_point", c_point, f"a point above the claw tip (row {tip_row:.0f})")

    sign = 1.0 if facing == "right" else -1.0
    z_px = tip_row - rows[keep]
    inner_x, outer_x = sign * inner_cols[keep], sign * outer_cols[keep]
    settings = {
        "threshold": threshold_used,
        "morph_radius_px": morph_radius_px,
        "canny_sigma": sigma,
        "canny_low_threshold": low_threshold,
        "canny_high_threshold": high_threshold,
        "facing": facing,
        "r2_min": r2_min,
        "max_degree": max_degree,
        "ref_points_px": [float(v) for v in ref_points],
        "ref_distance_m": float(ref_distance),
    }
    fit_args = {"r2_min": r2_min, "max_degree": max_degree}
    inner_px, _ = fit_edge_polynomial(z_px, inner_x, edge="inner", **fit_args)
    outer_px, _ = fit_edge_polynomial(z_px, outer_x, edge="outer", **fit_args)
    span = float(z_px.max())
    tip_z = _tip_height(inner_px, outer_px, 0.0, span)
    tip_x = float(inner_px(tip_z))
    claw_height_px = (tip_row - c_point[1]) - tip_z
    to_shank = length / claw_height_px  # shank metres per pixel

    def refit(x: np.ndarray, degree: int) -> EdgeFit:
        z_m, x_m = to_shank * (z_px - tip_z), to_shank * (x - tip_x)
        poly = Polynomial.fit(z_m, x_m, degree)
        coefficients = poly.convert().coef[::-1]
        return EdgeFit(degree, [float(c) for c in coefficients], _r2(x_m, poly(z_m)))

    tip_col = sign * tip_x
    return ClawProfile(
        scale_m_per_px=scale,
        inner=refit(inner_x, inner_px.degree()),
        outer=refit(outer_x, outer_px.degree()),
        length_m=float(length),
        width_m=float(width),
        claw_length_m=float(claw_height_px * scale),
        c_point_px=c_point,
        tip_px=(float(tip_col), float(tip_row - tip_z)),
        c_point_detected=detected,
        settings=settings,
        inner_px=np.column_stack([inner_cols[keep], rows[keep]]),
        outer_px=np.column_stack([outer_cols[keep], rows[keep]]),
    )


def extrude_claw_profile(profile: ClawProfile | dict):
    """The scaled claw band alone, extruded laterally to its width: a watertight mesh.

    Parameters
    ----------
    profile : ClawProfile or dict
        A profile (or the contents of ``profile.json``).

    Returns
    -------
    trimesh.Trimesh
        The band, claw tip at the origin, inner edge towards +x [m].

    Examples
    --------
    >>> band = extrude_claw_profile({"inner": {"coefficients": [0.0, 0.0]},
    ...     "outer": {"coefficients": [-0.2, -0.01]}, "length_m": 0.35, "width_m": 0.025})
    >>> bool(band.is_watertight)
    True
    """
    from soilbin.geometry.extrusion import extrude_side_profiles
    from soilbin.geometry.shanks import claw_band_side_view, load_profile

    data = load_profile(profile.to_dict() if isinstance(profile, ClawProfile) else profile)
    band = claw_band_side_view(data)
    return extrude_side_profiles([(band, float(data["width_m"]))])


def write_profile_outputs(
    profile: ClawProfile, image: str | Path | np.ndarray, out_dir: str | Path
) -> dict[str, Path]:
    """Write ``profile.json``, ``shank.stl`` (the extruded band) and ``profile.png``.

    Parameters
    ----------
    profile : ClawProfile
        From :func:`extract_claw_profile`.
    image : str, pathlib.Path or numpy.ndarray
        The photo the profile came from (drawn under the edges in ``profile.png``).
    out_dir : str or pathlib.Path
        Output folder, created if needed.

    Returns
    -------
    dict
        Paths by name: ``profile``, ``mesh``, ``figure``.
    """
    from soilbin.geometry.figures import plot_claw_profile

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "profile": out / "profile.json",
        "mesh": out / "shank.stl",
        "figure": out / "profile.png",
    }
    paths["profile"].write_text(json.dumps(profile.to_dict(), indent=2) + "\n")
    extrude_claw_profile(profile).export(paths["mesh"])
    photo = skimage.io.imread(image) if isinstance(image, str | Path) else np.asarray(image)
    plot_claw_profile(profile, photo, paths["figure"])
    return paths
