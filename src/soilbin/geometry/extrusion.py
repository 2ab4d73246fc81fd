"""Side-view polygons extruded laterally into one watertight triangle mesh.

A tool made of plates of different widths (a 25 mm shank carrying a 40 mm share) is, seen from
the side, a set of polygons in the x–z plane, each extruded symmetrically about y = 0 to its own
width. :func:`extrude_side_profiles` builds the surface of the union of those prisms directly:
the polygons are noded together, cut into the faces of their planar arrangement, and every layer
between two consecutive half-widths gets side walls along the outline of the faces it contains
and caps where the set of faces changes. The result is a single closed 2-manifold with outward
normals, without a boolean engine (trimesh's booleans and ``extrude_polygon`` need optional
packages; the triangulation here is GEOS's constrained Delaunay through shapely).

Units are those of the input coordinates (metres everywhere in soilbin).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import shapely
import trimesh
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from soilbin.errors import InputError

GRID_SIZE = 1e-9
"""Coordinates are snapped to this grid [m] so that shared vertices are exactly equal."""


def _ring_edges(polygon: Polygon) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Directed edges of all rings of *polygon*, with the polygon's interior on the left."""
    oriented = orient(polygon, sign=1.0)
    edges = []
    for ring in [oriented.exterior, *oriented.interiors]:
        coords = [tuple(c) for c in ring.coords]
        edges.extend(itertools.pairwise(coords))
    return edges


def extrude_side_profiles(prisms: Sequence[tuple[Polygon, float]]) -> trimesh.Trimesh:
    """Union of side-view polygons, each extruded symmetrically about y = 0 to its width.

    Parameters
    ----------
    prisms : sequence of (shapely.geometry.Polygon, float)
        Side-view polygons in the (x, z) plane [m] and the full lateral width [m] of each.
        Polygons may overlap or touch; their union must be one connected piece.

    Returns
    -------
    trimesh.Trimesh
        Watertight mesh with outward normals; vertex coordinates (x, y, z) [m].

    Examples
    --------
    >>> from shapely.geometry import box
    >>> mesh = extrude_side_profiles([(box(0.0, 0.0, 0.2, 0.1), 0.05)])
    >>> bool(mesh.is_watertight), round(float(mesh.volume), 6)
    (True, 0.001)
    """
    if not prisms:
        raise InputError("prisms", [], "at least one (polygon, width) pair")
    for polygon, width in prisms:
        if not (np.isfinite(width) and width > 0):
            raise InputError("width", width, "a positive number of metres")
        if polygon.is_empty or not polygon.is_valid or polygon.area <= 0:
            raise InputError("polygon", polygon.wkt[:60], "a valid polygon with positive area")
    if not shapely.unary_union([p for p, _ in prisms]).geom_type == "Polygon":
        raise InputError("prisms", len(prisms), "polygons whose union is one connected piece")

    prisms = [(shapely.set_precision(p, GRID_SIZE), w) for p, w in prisms]
    noded = shapely.unary_union([p.boundary for p, _ in prisms], grid_size=GRID_SIZE)
    faces_2d = [f for f in shapely.get_parts(shapely.polygonize([noded])) if f.area > 0]
    half_widths = sorted({0.5 * w for _, w in prisms})
    membership = []  # for each arrangement face, the largest half-width of a prism covering it
    for face in faces_2d:
        probe = face.representative_point()
        covering = [0.5 * w for p, w in prisms if p.covers(probe)]
        membership.append(max(covering) if covering else 0.0)

    levels = [-h for h in reversed(half_widths)] + half_widths
    nodes: dict[tuple[float, float], int] = {}

    def node(xz: tuple[float, float]) -> int:
        return nodes.setdefault(xz, len(nodes))

    triangles_2d = []
    for face in faces_2d:
        tris = []
        for tri in shapely.get_parts(shapely.constrained_delaunay_triangles(face)):
            a, b, c = (tuple(xy) for xy in tri.exterior.coords[:3])
            area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
            if area2 < 0:
                b, c = c, b
            tris.append((node(a), node(b), node(c)))
        triangles_2d.append(tris)
    edges_2d = [[(node(p), node(q)) for p, q in _ring_edges(face)] for face in faces_2d]

    n_levels = len(levels)
    vertex_ids = {}  # (node, level index) -> vertex index

    def vertex(n: int, k: int) -> int:
        return vertex_ids.setdefault((n, k), len(vertex_ids))

    def in_layer(i: int, k: int) -> bool:
        """Whether face *i* belongs to the layer between levels k and k + 1."""
        if k < 0 or k >= n_levels - 1:
            return False
        return membership[i] >= max(abs(levels[k]), abs(levels[k + 1]))

    triangles = []
    for k in range(n_levels):
        for i, tris in enumerate(triangles_2d):
            below, above = in_layer(i, k - 1), in_layer(i, k)
            if below == above:
                continue
            # (x, z) counter-clockwise seen in (x, y, z) has its normal along −y.
            for a, b, c in tris:
                if above:  # the face's solid lies at y > level: cap faces −y
                    triangles.append((vertex(a, k), vertex(b, k), vertex(c, k)))
                else:
                    triangles.append((vertex(a, k), vertex(c, k), vertex(b, k)))
    for k in range(n_levels - 1):
        layer_edges = set()
        for i, edges in enumerate(edges_2d):
            if in_layer(i, k):
                layer_edges.update(edges)
        for p, q in layer_edges:
            if (q, p) in layer_edges:
                continue
            p0, q0, p1, q1 = vertex(p, k), vertex(q, k), vertex(p, k + 1), vertex(q, k + 1)
            triangles.append((p0, p1, q1))
            triangles.append((p0, q1, q0))

    xz = np.array(list(nodes.keys()))
    vertices = np.empty((len(vertex_ids), 3))
    for (n, k), v in vertex_ids.items():
        vertices[v] = (xz[n, 0], levels[k], xz[n, 1])
    return trimesh.Trimesh(vertices=vertices, faces=np.array(triangles), process=True)
