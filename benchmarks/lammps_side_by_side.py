"""Side-by-side speed: soilbin against LAMMPS ``pair granular`` on the same settled packing.

Both codes step the same bed (the engine benchmark's tiled bed of the paper's soil, 8 mm
particles, gravity, walls on the five sides, no tool) for the same number of steps at the same
time step. LAMMPS runs the closest model it has: hooke (k_n = K1 of the soil pair) + damping +
tangential linear history (k_t = 0.95 K1, μ 0.6) + rolling sds (μ_r 0.29); soilbin runs its full
law (HSCM + linear cohesion + tangential history + rolling friction).

    python benchmarks/lammps_side_by_side.py --particles 200000 --steps 300 [--ranks 2]

Needs ``lmp`` and ``mpirun`` (Debian packages lammps, openmpi-bin). Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from soilbin.benchmark import TILE, settled_tile, tiled_bed
from soilbin.engine.simulation import Simulation
from soilbin.engine.walls import box_walls
from soilbin.io.lammps import write_lammps_data
from soilbin.materials import STEEL

LAMMPS_INPUT = """units si
atom_style sphere
boundary f f f
newton off
comm_modify vel yes
read_data {data}
neighbor {skin} bin
neigh_modify every 1 delay 0 check yes
pair_style granular
pair_coeff * * {law} rolling sds {kn} 0.05 0.29 damping mass_velocity
fix walls all wall/gran granular {law} xplane {xlo} {xhi}
fix wally all wall/gran granular {law} yplane {ylo} {yhi}
fix floor all wall/gran granular {law} zplane {zlo} NULL
fix g all gravity 9.81 vector 0 0 -1
fix 1 all nve/sphere
timestep {dt}
thermo 100
run {steps}
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=200_000)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--threads", type=int, default=None)
    args = parser.parse_args()

    bed, (length, width) = tiled_bed(args.particles, settled_tile(progress=False))
    lo = np.array([0.0, -0.5 * width, -TILE.depth])
    hi = np.array([length, 0.5 * width, 0.3])
    table = TILE.soil.material_table()
    sim = Simulation(bed, table, box_walls(lo, hi, STEEL), threads=args.threads)
    sim.run(5 * sim.dt, progress=False)  # compile and heal seams outside the timing
    start = time.perf_counter()
    sim.run(args.steps * sim.dt, progress=False)
    ours = sim.n * args.steps / (time.perf_counter() - start)

    result = {
        "particles": sim.n,
        "steps": args.steps,
        "dt": sim.dt,
        "soilbin_particle_steps_per_second": ours,
        "soilbin_threads": sim.threads,
    }
    lmp = shutil.which("lmp")
    if lmp is None:
        result["lammps"] = "not installed (apt-get install lammps openmpi-bin)"
        print(json.dumps(result))
        return
    r_star = 0.5 * TILE.particle_diameter / 2
    kn = 5.0 * r_star * TILE.soil.yield_strength
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "bed.data"
        p = sim.particles
        box = [[lo[0], hi[0]], [lo[1], hi[1]], [lo[2], hi[2]]]
        write_lammps_data(data, p.position, p.radius, TILE.soil.particle_density, box)
        script = Path(tmp) / "in.bed"
        script.write_text(LAMMPS_INPUT.format(
            data=data, skin=sim.neighbors.skin, kn=kn, dt=sim.dt, steps=args.steps,
            law=f"hooke {kn} 0.05 tangential linear_history {0.95 * kn} 1.0 0.6",
            xlo=lo[0], xhi=hi[0], ylo=lo[1], yhi=hi[1], zlo=lo[2],
        ))  # fmt: skip
        outcome = run_lammps(lmp, script, args.ranks, tmp)
    print_comparison(result, ours, outcome, args.ranks)


def print_comparison(result: dict, ours: float, outcome: tuple, ranks: int) -> None:
    """Print *result* with LAMMPS's rate and the ratio added (or why LAMMPS failed)."""
    theirs, failure = outcome
    if failure:
        result["lammps"] = failure
    else:
        result.update(lammps_particle_steps_per_second=theirs, lammps_ranks=ranks,
                      ratio_soilbin_over_lammps=ours / theirs)  # fmt: skip
    print(json.dumps(result))


def run_lammps(lmp: str, script: Path, ranks: int, workdir, variables=()) -> tuple:
    """Run *script* on *ranks* MPI ranks; return (particle-steps per second from its "Loop
    time" line, None) or (None, the reason it failed)."""
    command = ["mpirun", "--allow-run-as-root", "-np", str(ranks), lmp, *variables, "-in",
               str(script), "-log", str(Path(workdir) / "log.lammps")]  # fmt: skip
    out = subprocess.run(command, capture_output=True, text=True, cwd=workdir, check=False)
    pattern = r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms"
    match = re.search(pattern, out.stdout)
    if not match:
        return None, "failed: " + (out.stderr or out.stdout)[-2000:]
    loop, steps, atoms = float(match[1]), int(match[3]), int(match[4])
    return atoms * steps / loop, None


if __name__ == "__main__":
    main()
