"""CPU–CUDA agreement on a cohesive bed with a moving tool (issue 18), printed as JSON.

A bed of N particles of the paper's soil is settled on the CPU, then a box plate is driven
into it (1 m/s along x, 0.1 m/s down) and the same scene runs on the CPU with one thread (the
reference), on the CPU with two threads (another summation order: the scale of a pure
rounding difference after the bed's amplification) and on the CUDA backend (a GPU, or the
simulator with ``NUMBA_ENABLE_CUDASIM=1``). At each checkpoint step it prints the largest
difference from the reference over the largest value, for positions, velocities, spins and
the plate force.

    python benchmarks/cuda_agreement.py --particles 2000 --steps 100,300,1000
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import trimesh

from soilbin.engine.backend import make_simulation
from soilbin.engine.factory import fill_box
from soilbin.engine.walls import Motion, TriangleMesh, box_walls
from soilbin.materials import paper_loam


def relative(a, b) -> dict:
    pa, pb = a.particles, b.particles
    ia, ib = np.argsort(pa.ids), np.argsort(pb.ids)
    out = {}
    for k in ("position", "velocity", "angular_velocity"):
        x, y = getattr(pa, k)[ia], getattr(pb, k)[ib]
        out[k] = float(np.abs(x - y).max() / np.abs(x).max())
    fa, fb = a.forces.as_arrays()["plate"][:, :3], b.forces.as_arrays()["plate"][:, :3]
    out["plate_force"] = float(np.abs(fa - fb).max() / max(np.abs(fa).max(), 1e-300))
    return out


def agreement(
    particles: int = 2000, checkpoints=(100, 300, 1000), settle_time: float = 0.3, emit=None
) -> list[dict]:
    """Run the three scenes to each checkpoint step; return (and pass to *emit*) one row per
    checkpoint."""
    side = 0.12 * (particles / 2000) ** (1 / 3)
    lo, hi = (0.0, 0.0, 0.0), (side, side, 1.7 * side)
    table = paper_loam()
    p = fill_box(lo, hi, 0.008, 2000.0, count=particles, seed=7)
    settle = make_simulation(p, table, box_walls(lo, hi, 1))
    settle.run(settle_time, progress=False)
    bed = settle.particles
    top = float((bed.position[:, 2] + bed.radius).max())
    plate = trimesh.creation.box((0.25 * side, 0.5 * side, 0.25 * side))
    plate.apply_translation((0.17 * side, 0.5 * side, top - 0.08 * side))

    def scene(backend, threads=None):
        mesh = TriangleMesh.from_trimesh("plate", 1, plate, Motion(velocity=(1.0, 0, -0.1)))
        kw = {"threads": threads} if threads else {}
        return make_simulation(bed.take(np.arange(len(bed))), table,
                               [*box_walls(lo, hi, 1), mesh], backend=backend, **kw)  # fmt: skip

    runs = {"cpu1": scene("cpu", 1), "cuda": scene("cuda")}
    import numba

    if numba.config.NUMBA_NUM_THREADS >= 2:
        runs["cpu2"] = scene("cpu", 2)
    wall = dict.fromkeys(runs, 0.0)
    done = 0
    rows = []
    for target in sorted(int(s) for s in checkpoints):
        for name, sim in runs.items():
            t0 = time.perf_counter()
            for _ in range(target - done):
                sim.step()
            wall[name] += time.perf_counter() - t0
        done = target
        ref = runs["cpu1"]
        row = {"particles": ref.n, "step": target, "device": runs["cuda"].device_name,
               "rebuilds": {k: s.neighbors.builds for k, s in runs.items()},
               "plate_contacts": float(ref.geometry.last[-1, 6]),
               "cuda_vs_cpu1": relative(ref, runs["cuda"])}  # fmt: skip
        if "cpu2" in runs:
            row["cpu2_vs_cpu1"] = relative(ref, runs["cpu2"])
        row["wall_s"] = {k: round(v, 2) for k, v in wall.items()}
        rows.append(row)
        if emit is not None:
            emit(row)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=2000)
    parser.add_argument("--steps", default="100,300,1000", help="checkpoints, comma-separated")
    parser.add_argument("--settle", type=float, default=0.3, help="s of settling on the CPU")
    args = parser.parse_args()
    agreement(args.particles, [int(s) for s in args.steps.split(",")], args.settle,
              emit=lambda row: print(json.dumps(row), flush=True))  # fmt: skip


if __name__ == "__main__":
    main()
