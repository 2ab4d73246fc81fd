"""Does a settled bed keep moving? A box of soil filled at random, settled under gravity for a
while, then watched: every 0.05 s the median and 99th-percentile particle speed and the mean
vertical velocity of the bed's upper half (a coherent mode shows there as a swinging mean).

    python benchmarks/bed_ringing.py --length 1.0 --width 0.15 --fill 0.5 --diameter 0.012
    python benchmarks/bed_ringing.py --length 1.0 --width 0.15 --fill 0.5 --diameter 0.012 \
        --normal-dashpot
    python benchmarks/bed_ringing.py --length 0.1 --width 0.1 --fill 0.3 --diameter 0.008 \
        --settle 0.6 --soil table3

Soil: the packaged calibrated one (``paper_cohesive``, default) or Table 3's set (``table3``);
one engine thread; SI units.
"""

from __future__ import annotations

import argparse
import tomllib
from importlib import resources

import numpy as np


def main() -> None:
    from soilbin.config import SoilConfig
    from soilbin.engine.factory import fill_box
    from soilbin.engine.simulation import Simulation
    from soilbin.engine.walls import box_walls
    from soilbin.materials import STEEL

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--length", type=float, default=1.0, help="m")
    parser.add_argument("--width", type=float, default=0.15, help="m")
    parser.add_argument("--fill", type=float, default=0.5, help="m of random fill")
    parser.add_argument("--diameter", type=float, default=0.012, help="m")
    parser.add_argument("--settle", type=float, default=0.8, help="s before watching")
    parser.add_argument("--watch", type=float, default=1.0, help="s watched")
    parser.add_argument("--soil", choices=("paper_cohesive", "table3"), default="paper_cohesive")
    parser.add_argument("--normal-dashpot", action="store_true")
    args = parser.parse_args()
    settings = {"normal_dashpot": args.normal_dashpot}
    if args.soil == "paper_cohesive":
        text = resources.files("soilbin").joinpath("data/soils/paper_cohesive.toml").read_text()
        settings = {**tomllib.loads(text)["bed"]["soil"], **settings}
    soil = SoilConfig(**settings)
    lo, hi = (0.0, 0.0, 0.0), (args.length, args.width, args.fill)
    p = fill_box(lo, hi, args.diameter, soil.particle_density, method="random",
                 solid_fraction=0.3, seed=1)  # fmt: skip
    walls = box_walls(lo, (args.length, args.width, 2.0 * args.fill), STEEL)
    sim = Simulation(p, soil.material_table(), walls, options=soil.contact_options(), threads=1)
    sim.run(args.settle, progress=False)
    print(f"{args.soil}, normal dashpot {args.normal_dashpot}: {len(p)} particles, "
          f"dt {sim.dt:.3g} s")  # fmt: skip
    for _ in range(round(args.watch / 0.05) + 1):
        state = sim.state
        speed = np.linalg.norm(state.velocity, axis=1)
        upper = state.position[:, 2] > np.median(state.position[:, 2])
        print(f"t {sim.time:.2f} s: contacts {sim.contact_count}, speed median "
              f"{1e3 * np.median(speed):.3f} p99 {1e3 * np.percentile(speed, 99):.2f} mm/s, "
              f"upper half mean v_z {1e3 * state.velocity[upper, 2].mean():+.3f} mm/s")  # fmt: skip
        sim.run(0.05, progress=False)


if __name__ == "__main__":
    main()
