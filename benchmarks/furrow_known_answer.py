"""How well does the lattice heat map recover a furrow of known shape in a real bed?

A run folder's pre-tillage frame (``frames.h5``) is loosened on purpose: inside a V or a
half-ellipse of known width and depth, a share of the particles is removed (the count drop a
loosened furrow leaves in the lattice). The furrow boundary is then measured as a pass is
(:func:`soilbin.analysis.lattice.measure_furrow_cross_section`, Otsu threshold on the count
change), and its area and per-column depth are set against the exact ones, with and without a
three-column median of the boundary depths (the smoothing a jagged boundary invites)::

    python benchmarks/furrow_known_answer.py ~/soilbin-runs/demo24/out/bioinspired --draws 20

Prints one row per (shape, size, share removed, boundary): the area error, mean ± SD over the
draws (%), and the depth RMSE (mm). The zone is the run's analysis zone.
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import h5py
import numpy as np
from scipy.ndimage import median_filter


def furrow_depth(shape: str, half_width: float, depth: float):
    """Exact depth (m) below the surface against lateral position y (m)."""
    if shape == "V":
        return lambda y: np.clip(depth * (1 - np.abs(y) / half_width), 0.0, None)
    return lambda y: depth * np.sqrt(np.clip(1 - (y / half_width) ** 2, 0.0, 1.0))


def main() -> None:
    from soilbin.analysis.lattice import compute_heat_maps, measure_furrow_cross_section
    from soilbin.config import parse_scenario
    from soilbin.experiments.subsoiling import analysis_zone

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder (frames.h5, scenario.toml)")
    parser.add_argument("--draws", type=int, default=20, help="random loosenings per row")
    args = parser.parse_args()
    scenario = parse_scenario(tomllib.loads((args.run / "scenario.toml").read_text()))
    zone = analysis_zone(scenario)
    radius = 0.5 * scenario.bed.particle_diameter
    with h5py.File(args.run / "frames.h5", "r") as f:
        before = f["arrays"]["before_positions"][:]
    rng = np.random.default_rng(0)
    for shape in ("V", "U"):
        for half_width, depth in ((0.14, 0.12), (0.10, 0.08)):
            exact_depth = furrow_depth(shape, half_width, depth)
            inside = -before[:, 2] < exact_depth(before[:, 1])
            for share in (0.10, 0.15, 0.20):
                errors = {"per column": [], "median of 3": []}
                for _ in range(args.draws):
                    loosened = inside & (rng.random(len(before)) < share)
                    pair = compute_heat_maps(before, before[~loosened], zone, radius)
                    found = measure_furrow_cross_section(pair.after, background=pair.before)
                    widths = np.diff(pair.after.y_edges)
                    exact = exact_depth(pair.after.y_centres)
                    measured = np.nan_to_num(found.boundary.depth)
                    smoothed = median_filter(measured, 3, mode="nearest")
                    for name, d in (("per column", measured), ("median of 3", smoothed)):
                        area_error = np.sum(d * widths) / np.sum(exact * widths) - 1
                        errors[name].append((area_error, np.sqrt(np.mean((d - exact) ** 2))))
                for name, rows in errors.items():
                    e = np.array(rows)
                    print(f"{shape} {1e3 * 2 * half_width:.0f} × {1e3 * depth:.0f} mm, "
                          f"{100 * share:.0f} % removed, {name:11s}: area error "
                          f"{100 * e[:, 0].mean():+5.1f} ± {100 * e[:, 0].std():3.1f} %, "
                          f"depth RMSE {1e3 * e[:, 1].mean():4.1f} mm")  # fmt: skip


if __name__ == "__main__":
    main()
