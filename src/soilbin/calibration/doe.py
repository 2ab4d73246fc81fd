"""Face-centred central composite designs (α = 1) for calibrating DEM parameters.

A face-centred CCD in k factors has 2^k factorial corners, 2k face (axial) points at coded ±1 and
n centre points, so every run lies inside the box spanned by the factor ranges.
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from soilbin.errors import InputError


def face_centred_ccd(
    factors: dict[str, tuple[float, float]],
    center_points: int = 5,
    randomize: bool = False,
    seed: int | None = None,
) -> pd.DataFrame:
    """Build a face-centred central composite design.

    Parameters
    ----------
    factors : dict of str to (float, float)
        Factor name → (low, high) in the factor's own (SI) units; at least two factors, low < high.
    center_points : int
        Number of replicated centre runs (≥ 0).
    randomize : bool
        Shuffle the run order (reproducible with *seed*).
    seed : int, optional
        Seed of the random run order.

    Returns
    -------
    pandas.DataFrame
        One row per run, sorted by ``run_order``: ``std_order`` (factorial corners with the first
        factor varying fastest, then face points −A, +A, −B, +B, …, then centres), ``run_order``,
        ``point_type`` (``factorial``, ``axial``, ``center``), one ``<name>_coded`` column in
        {−1, 0, 1} per factor and one ``<name>`` column in actual units per factor.

    Examples
    --------
    >>> design = face_centred_ccd({"yield_strength_Pa": (3e4, 6e4), "restitution": (0.2, 0.6)},
    ...                           center_points=3)
    >>> len(design)
    11
    >>> design["restitution"].tolist()[:4]
    [0.2, 0.2, 0.6, 0.6]
    """
    names = list(factors)
    if len(names) < 2:
        raise InputError("factors", names, "at least two factors for a central composite design")
    for name, bounds in factors.items():
        low, high = (float(v) for v in bounds)
        if not (np.isfinite(low) and np.isfinite(high)) or low >= high:
            raise InputError(f"factor {name} range", (low, high), "finite with LOW < HIGH")
    if int(center_points) != center_points or center_points < 0:
        raise InputError("center_points", center_points, "a whole number ≥ 0")

    k = len(names)
    corners = [tuple(reversed(p)) for p in itertools.product((-1, 1), repeat=k)]
    faces = []
    for i in range(k):
        for sign in (-1, 1):
            point = [0] * k
            point[i] = sign
            faces.append(tuple(point))
    centres = [(0,) * k] * int(center_points)
    coded = np.array(corners + faces + centres, dtype=float)
    kinds = ["factorial"] * len(corners) + ["axial"] * len(faces) + ["center"] * len(centres)

    design = pd.DataFrame({"std_order": np.arange(1, len(coded) + 1)})
    if randomize:
        design["run_order"] = np.random.default_rng(seed).permutation(len(coded)) + 1
    else:
        design["run_order"] = design["std_order"]
    design["point_type"] = kinds
    for i, name in enumerate(names):
        design[f"{name}_coded"] = coded[:, i]
    for i, name in enumerate(names):
        low, high = (float(v) for v in factors[name])
        centre = (low + high) / 2.0
        design[name] = np.where(coded[:, i] < 0, low, np.where(coded[:, i] > 0, high, centre))
    return design.sort_values("run_order").reset_index(drop=True)


def parse_factor_spec(spec: str) -> tuple[str, tuple[float, float]]:
    """Parse a ``NAME:LOW:HIGH`` factor specification.

    Examples
    --------
    >>> parse_factor_spec("restitution:0.2:0.6")
    ('restitution', (0.2, 0.6))
    """
    parts = spec.split(":")
    if len(parts) != 3 or not parts[0]:
        raise InputError("--factor", spec, "NAME:LOW:HIGH, e.g. restitution:0.2:0.6")
    try:
        low, high = float(parts[1]), float(parts[2])
    except ValueError:
        raise InputError("--factor", spec, "NAME:LOW:HIGH with numeric LOW and HIGH") from None
    if low >= high:
        raise InputError(f"factor {parts[0]} range", (low, high), "LOW < HIGH")
    return parts[0], (low, high)
