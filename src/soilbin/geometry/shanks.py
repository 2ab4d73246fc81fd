"""Parametric subsoiler shanks: the paper's conventional straight chisel and the claw-curved one.

The paper's Figure 4 names the parameters L1 = 25 mm, L2 = 80 mm, L3 = 165 mm, L4 = 40 mm,
α = 35°, R1 = 145 mm, R2 = 230 mm, but the drawing is not in the text. soilbin maps them as
follows (side view in the x–z plane, x the travel direction, z up, y lateral, tip at the origin;
:func:`soilbin.geometry.figures.plot_shank_side_profiles` draws the same mapping):

========  ==================  ===========================================================
symbol    keyword             meaning here
========  ==================  ===========================================================
α         ``rake_angle_deg``  angle of the share's top (soil-engaging) face to the horizontal
L3        ``Share.length``    length of the share along its top face, from the nose back
L4        ``Share.width``     lateral (y) width of the share
L1        ``shank_width``     lateral (y) width of the shank plate (both tools)
L2        ``shank_chord``     fore–aft (x) chord of the conventional shank; for the claw
                              shank, the chord of its straight upper part (``top_chord``)
R1        ``front_radius``    built-in claw curve: radius of the front (inner, soil-engaging)
                              edge's arc
R2        ``back_radius``     built-in claw curve: radius of the back (outer, dorsal) edge's arc
========  ==================  ===========================================================

The share's three dimensions travel together as a :class:`Share` (keyword ``share``, the
paper's by default). Not in the figure, and so with stated defaults: the share's plate
thickness ``Share.thickness`` (10 mm, measured normal to its faces), the height of the tool's
top above the tip ``shank_length`` (0.35 m, the paper's claw shank length) and, for the
built-in claw curve, the angle of its front edge to the horizontal at the tip
``tip_angle_deg`` (35°, so that at the paper's rake angle the claw's front edge continues the
share's face).

**Share** (both tools): a plate of thickness t whose side view is the parallelogram tip
(0, 0) – nose (0, h) – top back (−L3 cos α, h + L3 sin α) – bottom back (−L3 cos α, L3 sin α),
with h = t / cos α: the top and bottom faces are inclined at α, the nose is a short vertical
face, and the tip is the lowest and most forward point of the tool.

**Conventional shank**: a straight vertical plate of chord L2 whose front edge rises from the
share's back face (x = −L3 cos α) to z = ``shank_length``; its foot is cut along the plane of the
share's bottom face, so the front of the tool is the share's face followed by the vertical
shank front.

**Bioinspired shank**: the band between a front edge x_f(z) and a back edge x_b(z), 0 ≤ z ≤
``shank_length`` above the claw tip, both meeting at that tip; the claw tip sits at the middle
of the share's nose, (0, h/2), so the share is laid over the claw's nose and the two always
overlap (a tip shared with the share's tip would pinch the solid to a point at some rake
angles). The tool's top is therefore h/2 above ``shank_length``. The edges come from a
``profile.json`` written by ``soilbin profile`` (``inner`` → front, ``outer`` → back, each
x = p(z) in metres) or, by default, from a built-in claw curve: each edge is a circular arc
through the tip that turns up into a vertical line. The front arc has radius R1 and leaves the
tip at ``tip_angle_deg``; the back arc has radius R2 and leaves the tip at the flatter angle
that makes the straight upper part L2 = ``top_chord`` deep.

Both tools come out as one watertight mesh with outward normals, a few hundred to about two
thousand triangles, the soil-engaging faces facing +x; translate by (0, 0, −depth) to run it at a
depth.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
import shapely.affinity
import trimesh
from shapely.geometry import Polygon, box

from soilbin.errors import InputError
from soilbin.geometry.extrusion import extrude_side_profiles

EDGE_SAMPLES = 80
"""Points along each curved edge of the claw shank's side view."""


def _require_positive(field: str, value: float) -> float:
    if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
        raise InputError(field, value, "a positive number of metres")
    return float(value)


def _require_angle(field: str, value: float) -> float:
    if not (isinstance(value, int | float) and 0 < value < 90):
        raise InputError(field, value, "an angle in (0, 90) degrees")
    return float(value)


@dataclass(frozen=True)
class Share:
    """The cutting share's dimensions, SI units (the paper's Figure 4 L3 and L4 by default).

    Parameters
    ----------
    length : float
        Length L3 along the share's top face, from the nose back [m]; the paper's 0.165 m.
    width : float
        Lateral (y) width L4 [m]; the paper's 0.040 m.
    thickness : float
        Plate thickness normal to the faces [m]; 0.010 m (not in the paper).

    Raises
    ------
    soilbin.errors.InputError
        A dimension that is not a positive number, named ``share.length``, ``share.width`` or
        ``share.thickness``.

    Examples
    --------
    >>> Share()
    Share(length=0.165, width=0.04, thickness=0.01)
    >>> round(float(build_share(share=Share(width=0.05)).volume), 8)  # L3 · L4 · t [m³]
    8.25e-05
    >>> Share(thickness=0.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: share.thickness = 0.0 is not allowed: must be a positive number ...
    """

    length: float = 0.165
    width: float = 0.040
    thickness: float = 0.010

    def __post_init__(self) -> None:
        for name in ("length", "width", "thickness"):
            value = _require_positive(f"share.{name}", getattr(self, name))
            object.__setattr__(self, name, value)


PAPER_SHARE = Share()
"""The paper's share: L3 = 165 mm, L4 = 40 mm, 10 mm thick; every builder's default."""

PAPER_SHANK_WIDTH = 0.025
"""The paper's shank width L1 [m]; the builders' default without a profile."""


def _require_share(share: Share) -> Share:
    if not isinstance(share, Share):
        raise InputError("share", share, "a soilbin.geometry.Share")
    return share


def share_side_view(rake_angle_deg: float = 35.0, *, share: Share = PAPER_SHARE) -> Polygon:
    """Side view (x–z, metres) of the cutting share, tip at the origin.

    Parameters
    ----------
    rake_angle_deg : float
        Angle α of the share's faces to the horizontal [deg], in (0, 90).
    share : Share
        Its length L3 and plate thickness [m] (the width plays no part in the side view).

    Returns
    -------
    shapely.geometry.Polygon
        Parallelogram tip – nose – top back – bottom back.

    Examples
    --------
    >>> round(share_side_view(35.0).area, 6)  # L3 × t
    0.00165
    """
    alpha = np.radians(_require_angle("rake_angle_deg", rake_angle_deg))
    share = _require_share(share)
    nose = share.thickness / np.cos(alpha)
    back_x, back_z = -share.length * np.cos(alpha), share.length * np.sin(alpha)
    return Polygon([(0.0, 0.0), (back_x, back_z), (back_x, back_z + nose), (0.0, nose)])


def build_share(rake_angle_deg: float = 35.0, *, share: Share = PAPER_SHARE) -> trimesh.Trimesh:
    """The cutting share alone as a watertight mesh (see the module docstring for the shape).

    Parameters
    ----------
    rake_angle_deg : float
        Rake angle α [deg], in (0, 90).
    share : Share
        L3, L4 and the plate thickness [m].

    Returns
    -------
    trimesh.Trimesh
        Volume L3 · L4 · thickness [m³].

    Examples
    --------
    >>> round(float(build_share().volume), 7)
    6.6e-05
    """
    side = share_side_view(rake_angle_deg, share=share)
    return extrude_side_profiles([(side, share.width)])


def conventional_side_view(
    rake_angle_deg: float = 35.0,
    *,
    shank_length: float = 0.35,
    shank_chord: float = 0.080,
    share: Share = PAPER_SHARE,
) -> tuple[Polygon, Polygon]:
    """Side views (x–z, metres) of the conventional shank plate and its share.

    Parameters
    ----------
    rake_angle_deg : float
        Rake angle α [deg], in (0, 90).
    shank_length : float
        Height of the shank's top above the tip [m].
    shank_chord : float
        Fore–aft chord L2 of the straight shank [m].
    share : Share
        The share; its length L3 and thickness shape the side view [m].

    Returns
    -------
    (shapely.geometry.Polygon, shapely.geometry.Polygon)
        The shank plate and the share.

    Examples
    --------
    >>> shank, share = conventional_side_view()
    >>> round(shank.bounds[2], 4)  # the shank's front edge, −L3 cos α
    -0.1352
    """
    side = share_side_view(rake_angle_deg, share=share)
    height = _require_positive("shank_length", shank_length)
    chord = _require_positive("shank_chord", shank_chord)
    alpha = np.radians(rake_angle_deg)
    front_x, foot_z = side.bounds[0], share.length * np.sin(alpha)
    if height <= side.bounds[3]:
        raise InputError(
            "shank_length", shank_length, f"above the share's top ({side.bounds[3]:.4f} m)"
        )
    plate = box(front_x - chord, foot_z, front_x, height)
    reach = 10.0 * (height + chord + share.length)
    ceiling = reach * (1.0 + np.tan(alpha))
    above_share_bottom = Polygon(
        [
            (reach, -reach * np.tan(alpha)),
            (reach, ceiling),
            (-reach, ceiling),
            (-reach, reach * np.tan(alpha)),
        ]
    )
    plate = plate.intersection(above_share_bottom)
    return _largest_polygon(plate), side


def _largest_polygon(geometry) -> Polygon:
    parts = [p for p in shapely.get_parts(shapely.make_valid(geometry)) if p.area > 0]
    polygons = [p for p in parts if p.geom_type == "Polygon"]
    if not polygons:
        raise InputError("shank profile", geometry.geom_type, "a side view with positive area")
    return max(polygons, key=lambda p: p.area)


def build_conventional_shank(
    rake_angle_deg: float = 35.0, *, shank_width: float = PAPER_SHANK_WIDTH, **side_view
) -> trimesh.Trimesh:
    """The conventional straight chisel shank with its share, as one watertight mesh.

    Parameters
    ----------
    rake_angle_deg : float
        Rake angle α of the share [deg], in (0, 90); the paper's 35° by default.
    shank_width : float
        Lateral width L1 of the shank plate [m].
    **side_view
        ``shank_length``, ``shank_chord`` and ``share``, as in :func:`conventional_side_view`
        (the share's width extrudes the share).

    Returns
    -------
    trimesh.Trimesh
        Tip at the origin, the tool at z ≥ 0, the soil-engaging faces towards +x [m].

    Examples
    --------
    >>> mesh = build_conventional_shank(35.0)
    >>> bool(mesh.is_watertight), [round(float(v), 3) for v in mesh.bounds[1]]
    (True, [0.0, 0.02, 0.35])
    """
    width = _require_positive("shank_width", shank_width)
    plate, side = conventional_side_view(rake_angle_deg, **side_view)
    share = side_view.get("share", PAPER_SHARE)
    return extrude_side_profiles([(plate, width), (side, share.width)])


def default_claw_arcs(
    *,
    front_radius: float = 0.145,
    back_radius: float = 0.230,
    top_chord: float = 0.080,
    tip_angle_deg: float = 35.0,
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Centres and radii of the built-in claw curve's front and back arcs, claw tip at (0, 0).

    Each edge is a circular arc through the tip, concave towards +x, that turns vertical and
    continues straight up. The front arc has radius R1 and leaves the tip at ``tip_angle_deg``
    to the horizontal; the back arc has radius R2 and leaves the tip at the flatter angle that
    puts the two vertical parts ``top_chord`` (L2) apart.

    Parameters
    ----------
    front_radius, back_radius : float
        R1 and R2 [m].
    top_chord : float
        Fore–aft distance between the straight upper parts of the edges [m].
    tip_angle_deg : float
        Angle of the front edge to the horizontal at the tip [deg], in (0, 90).

    Returns
    -------
    ((float, float, float), (float, float, float))
        (centre x, centre z, radius) of the front and the back arc [m].

    Examples
    --------
    >>> (fx, fz, r1), (bx, bz, r2) = default_claw_arcs()
    >>> round((bx - r2) - (fx - r1), 3)  # the vertical parts are L2 apart
    -0.08
    """
    r1 = _require_positive("front_radius", front_radius)
    r2 = _require_positive("back_radius", back_radius)
    chord = _require_positive("top_chord", top_chord)
    psi1 = np.radians(90.0 - _require_angle("tip_angle_deg", tip_angle_deg))
    setback = chord + r1 * (1.0 - np.cos(psi1))  # the back edge's vertical part behind the tip
    cos_psi2 = 1.0 - setback / r2
    if not 0.0 <= cos_psi2 < np.cos(psi1):
        raise InputError(
            "back_radius",
            back_radius,
            f"between {setback:.4f} m and {setback / (1 - np.cos(psi1)):.4f} m for these "
            "front_radius, top_chord and tip_angle_deg (the back edge must leave the tip "
            "below the front edge and never turn downwards)",
        )
    psi2 = np.arccos(cos_psi2)
    return (
        (float(r1 * np.cos(psi1)), float(r1 * np.sin(psi1)), r1),
        (float(r2 * np.cos(psi2)), float(r2 * np.sin(psi2)), r2),
    )


def default_claw_edges(
    *,
    front_radius: float = 0.145,
    back_radius: float = 0.230,
    top_chord: float = 0.080,
    tip_angle_deg: float = 35.0,
) -> tuple[Callable[[np.ndarray], np.ndarray], Callable[[np.ndarray], np.ndarray]]:
    """The built-in claw curve: front and back edges x(z) [m] meeting at the tip (0, 0).

    Parameters
    ----------
    front_radius, back_radius, top_chord, tip_angle_deg
        As for :func:`default_claw_arcs`.

    Returns
    -------
    (callable, callable)
        ``front(z)`` and ``back(z)``, horizontal positions [m] at heights z ≥ 0 [m].

    Examples
    --------
    >>> front, back = default_claw_edges()
    >>> round(float(front(1.0) - back(1.0)), 3)  # far up, the edges are L2 apart
    0.08
    """
    arcs = default_claw_arcs(
        front_radius=front_radius,
        back_radius=back_radius,
        top_chord=top_chord,
        tip_angle_deg=tip_angle_deg,
    )

    def arc_edge(centre_x: float, centre_z: float, radius: float):
        def edge(z):
            dz = np.minimum(np.asarray(z, dtype=float), centre_z) - centre_z
            return centre_x - np.sqrt(np.maximum(radius**2 - dz**2, 0.0))

        return edge

    front_arc, back_arc = arcs
    return arc_edge(*front_arc), arc_edge(*back_arc)


def load_profile(profile: str | Path | Mapping) -> dict:
    """Read a ``profile.json`` (path or already-loaded mapping) and check its fields.

    Parameters
    ----------
    profile : str, pathlib.Path or mapping
        Written by ``soilbin profile``: ``inner`` and ``outer`` each with ``coefficients``
        (x = p(z), highest power first, metres), plus ``length_m`` and ``width_m``.

    Returns
    -------
    dict
        The profile.

    Examples
    --------
    >>> p = load_profile({"inner": {"coefficients": [0.0, 0.0]},
    ...                   "outer": {"coefficients": [-0.3, 0.0]},
    ...                   "length_m": 0.35, "width_m": 0.025})
    >>> p["length_m"]
    0.35
    """
    if isinstance(profile, str | Path):
        path = Path(profile)
        try:
            data = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError("profile", str(path), f"a readable profile.json ({exc})") from exc
    elif isinstance(profile, Mapping):
        data = dict(profile)
    else:
        raise InputError("profile", type(profile).__name__, "a path, a mapping or None")
    for edge in ("inner", "outer"):
        coefficients = (
            data.get(edge, {}).get("coefficients") if isinstance(data.get(edge), Mapping) else None
        )
        if not coefficients or not np.all(np.isfinite(np.asarray(coefficients, dtype=float))):
            raise InputError(f"profile.{edge}.coefficients", coefficients, "a list of numbers")
    for key in ("length_m", "width_m"):
        _require_positive(f"profile.{key}", data.get(key))
    return data


def _band_polygon(front, back, length: float) -> Polygon:
    """Side view of the band between two edges x(z), 0 ≤ z ≤ length, denser near the tip."""
    z = length * (1.0 - np.cos(0.5 * np.pi * np.linspace(0.0, 1.0, EDGE_SAMPLES)))
    x_front, x_back = np.asarray(front(z), dtype=float), np.asarray(back(z), dtype=float)
    crossed = x_front <= x_back
    if np.mean(crossed) > 0.2:
        raise InputError(
            "profile",
            f"front edge behind the back edge at {np.mean(crossed):.0%} of the heights",
            "a front (inner) edge ahead of the back (outer) edge",
        )
    x_back = np.minimum(x_back, x_front)  # fitted edges may cross just above the tip
    ring = list(zip(x_front, z, strict=True)) + list(zip(x_back[::-1], z[::-1], strict=True))
    return _largest_polygon(Polygon(ring))


def claw_band_side_view(
    profile: str | Path | Mapping, shank_length: float | None = None
) -> Polygon:
    """Side view (x–z, metres) of a profile's claw band, claw tip at the origin.

    Parameters
    ----------
    profile : path or mapping
        A ``profile.json`` (see :func:`load_profile`).
    shank_length : float or None
        Height of the band [m]; None: the profile's ``length_m``. The curve is scaled
        uniformly to it.

    Returns
    -------
    shapely.geometry.Polygon
        The band between the inner (front) and outer (back) edges.

    Examples
    --------
    >>> band = claw_band_side_view({"inner": {"coefficients": [0.0, 0.0]},
    ...     "outer": {"coefficients": [-0.2, -0.01]}, "length_m": 0.35, "width_m": 0.025})
    >>> round(band.area, 5)  # a triangle of base 0.35 m and height 0.07 m, widened by 0.01 m
    0.01575
    """
    data = load_profile(profile)
    length = float(data["length_m"])
    height = length if shank_length is None else _require_positive("shank_length", shank_length)
    factor = height / length
    front = _scaled_edge(data["inner"]["coefficients"], factor)
    back = _scaled_edge(data["outer"]["coefficients"], factor)
    return _band_polygon(front, back, height)


def _scaled_edge(coefficients, factor: float) -> Callable[[np.ndarray], np.ndarray]:
    """The edge x = p(z) of a profile (polynomial *coefficients*, highest power first, m)
    scaled uniformly by *factor*, as x(z) [m]."""
    poly = np.asarray(coefficients, dtype=float)

    def edge(z):
        return factor * np.polyval(poly, np.asarray(z) / factor)

    return edge


def bioinspired_side_view(
    rake_angle_deg: float = 35.0,
    profile: str | Path | Mapping | None = None,
    *,
    shank_length: float | None = None,
    top_chord: float = 0.080,
    front_radius: float = 0.145,
    back_radius: float = 0.230,
    tip_angle_deg: float = 35.0,
    share: Share = PAPER_SHARE,
) -> tuple[Polygon, Polygon]:
    """Side views (x–z, metres) of the claw-curved shank band and its share.

    Parameters
    ----------
    rake_angle_deg : float
        Rake angle α of the share [deg], in (0, 90).
    profile : path, mapping or None
        A ``profile.json``; None uses the built-in claw curve (:func:`default_claw_edges`).
    shank_length : float or None
        Height of the band's top above the claw tip [m]; None takes the profile's ``length_m``
        (0.35 m for the built-in curve). A profile is scaled uniformly to this height.
    top_chord, front_radius, back_radius, tip_angle_deg : float
        Built-in claw curve only: L2, R1, R2 [m] and the front edge's tip angle [deg].
    share : Share
        The share; its length L3 and thickness shape the side view [m].

    Returns
    -------
    (shapely.geometry.Polygon, shapely.geometry.Polygon)
        The shank band and the share.

    Examples
    --------
    >>> band, share = bioinspired_side_view()
    >>> round(band.bounds[3] - band.bounds[1], 3)
    0.35
    """
    side = share_side_view(rake_angle_deg, share=share)
    if profile is None:
        front, back = default_claw_edges(
            front_radius=front_radius,
            back_radius=back_radius,
            top_chord=top_chord,
            tip_angle_deg=tip_angle_deg,
        )
        height = 0.35 if shank_length is None else _require_positive("shank_length", shank_length)
        band = _band_polygon(front, back, height)
    else:
        band = claw_band_side_view(profile, shank_length)
    nose_middle_z = 0.5 * _nose_height(side)
    return shapely.affinity.translate(band, yoff=nose_middle_z), side


def _nose_height(share: Polygon) -> float:
    """Height of the share's vertical nose face at x = 0."""
    return max(z for x, z in share.exterior.coords if x == 0.0)


def build_bioinspired_shank(
    rake_angle_deg: float = 35.0,
    profile: str | Path | Mapping | None = None,
    *,
    shank_width: float | None = None,
    **side_view,
) -> trimesh.Trimesh:
    """The claw-curved (bioinspired) shank with its share, as one watertight mesh.

    Parameters
    ----------
    rake_angle_deg : float
        Rake angle α of the share [deg], in (0, 90); the paper's 35° by default.
    profile : path, mapping or None
        A ``profile.json`` from ``soilbin profile`` (or its loaded dict); None uses the built-in
        claw curve.
    shank_width : float or None
        Lateral width L1 of the shank [m]; None: the profile's ``width_m`` (0.025 m).
    **side_view
        ``shank_length``, ``top_chord``, ``front_radius``, ``back_radius``, ``tip_angle_deg``
        and ``share``, as in :func:`bioinspired_side_view` (the share's width extrudes the
        share).

    Returns
    -------
    trimesh.Trimesh
        Tip at the origin, the tool at z ≥ 0, the soil-engaging faces towards +x [m].

    Examples
    --------
    >>> mesh = build_bioinspired_shank(35.0)
    >>> bool(mesh.is_watertight), len(mesh.faces) < 3000
    (True, True)
    """
    if shank_width is None:
        shank_width = (
            PAPER_SHANK_WIDTH if profile is None else float(load_profile(profile)["width_m"])
        )
    width = _require_positive("shank_width", shank_width)
    band, side = bioinspired_side_view(rake_angle_deg, profile, **side_view)
    share = side_view.get("share", PAPER_SHARE)
    return extrude_side_profiles([(band, width), (side, share.width)])


def measure_rake_angle(mesh: trimesh.Trimesh) -> float:
    """Rake angle [deg] of a tool mesh: the tilt of its largest forward-and-up facing plane.

    Faces whose normals point forward (+x) and up (+z) with no lateral part are grouped by
    normal; the group with the largest total area is taken as the share's top face, and the
    angle of that face to the horizontal is returned.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        A tool in project axes (x travel, z up).

    Returns
    -------
    float
        Angle to the horizontal [deg].

    Examples
    --------
    >>> round(measure_rake_angle(build_share(30.0)), 6)
    30.0
    """
    normals, areas = mesh.face_normals, mesh.area_faces
    facing = (normals[:, 0] > 1e-9) & (normals[:, 2] > 1e-9) & (np.abs(normals[:, 1]) < 1e-9)
    if not np.any(facing):
        raise InputError("mesh", "no forward-and-up facing faces", "a tool with a share face")
    keys = np.round(normals[facing], 4)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    totals = np.bincount(inverse, weights=areas[facing])
    largest = inverse == np.argmax(totals)
    nx, _, nz = (normals[facing][largest] * areas[facing][largest, None]).sum(axis=0)
    return float(np.degrees(np.arctan2(nx, nz)))
