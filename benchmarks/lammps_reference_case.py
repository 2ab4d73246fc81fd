"""The LAMMPS reference case (``benchmarks/in.sc-granular``) and soilbin on the same packing,
one run each, on this machine.

The case is a simple-cubic bed of C³ spheres (8 mm, 2000 kg/m³, spacing 7.995 mm: six
contacts each), no gravity, Δt 5e-5 s, skin 0.8 mm. LAMMPS runs it periodic with ``pair
granular`` (hooke + damping + tangential linear history + rolling sds); soilbin has no
periodic boundaries, so the same lattice sits in a box of walls touching its outer layer, and
runs its full law with the paper's soil (HSCM + linear cohesion + tangential history +
rolling friction).

    python benchmarks/lammps_reference_case.py --cells 59 --steps 300 [--ranks 2]

Prints one JSON object. The LAMMPS input is the project's own (written for this comparison, not
a file of the LAMMPS distribution); the script reads it from ``REFERENCE``, beside itself, and
runs ``lmp`` found on the PATH; without either it prints soilbin's rate and what is missing.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from lammps_side_by_side import print_comparison, run_lammps

from soilbin.benchmark import TILE
from soilbin.engine import Particles
from soilbin.engine.simulation import Simulation
from soilbin.engine.walls import box_walls
from soilbin.materials import STEEL

REFERENCE = Path(__file__).resolve().with_name("in.sc-granular")
SPACING = 0.007995  # m, the case's lattice constant
DIAMETER = 0.008  # m
DENSITY = 2000.0  # kg/m³


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=59, help="lattice cells per side")
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()

    g = (np.arange(args.cells) + 0.5) * SPACING
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    bed = Particles.from_spheres(x, 0.5 * DIAMETER, DENSITY)
    rng = np.random.default_rng(4928459)
    bed.velocity[:] = rng.normal(0.0, 1e-6, bed.velocity.shape)
    lo = np.full(3, 0.5 * SPACING - 0.5 * DIAMETER)
    hi = lo + (args.cells - 1) * SPACING + DIAMETER
    walls = box_walls(lo, hi, STEEL, open_top=False)
    sim = Simulation(bed, TILE.soil.material_table(), walls, gravity=(0, 0, 0), dt=5e-5,
                     skin=0.0008, threads=args.threads)  # fmt: skip
    sim.run(5 * sim.dt, progress=False)  # compile outside the timing
    start = time.perf_counter()
    sim.run(args.steps * sim.dt, progress=False)
    ours = sim.n * args.steps / (time.perf_counter() - start)
    result = {"particles": sim.n, "steps": args.steps, "soilbin_particle_steps_per_second": ours,
              "soilbin_threads": sim.threads, "soilbin_contacts_per_particle":
              2.0 * sim.contact_count / sim.n}  # fmt: skip
    lmp = shutil.which("lmp")
    if lmp is None or not REFERENCE.is_file():
        result["lammps"] = "needs lmp (apt-get install lammps openmpi-bin) and " + str(REFERENCE)
        print(json.dumps(result))
        return
    with tempfile.TemporaryDirectory() as tmp:
        variables = ("-var", "C", str(args.cells), "-var", "N", str(args.steps))
        outcome = run_lammps(lmp, REFERENCE, args.ranks, tmp, variables)
    print_comparison(result, ours, outcome, args.ranks)


if __name__ == "__main__":
    main()
