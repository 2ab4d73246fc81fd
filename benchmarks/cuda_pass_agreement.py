"""A whole tool pass on both backends, step by step (benchmarks/RESULTS.md, CUDA backend).

A 68-particle bin is prepared on the CPU, then ``simulate_pass`` drives the conventional shank
through it (far-field freezing on) once on each backend; a recorder keeps, every step, the
particles (by id), their active flags, the geometry loads and the contact count, and the
first step where the two runs differ is printed. Run it with the JIT off and the simulator on,
so both backends round every operation once:

    NUMBA_DISABLE_JIT=1 NUMBA_ENABLE_CUDASIM=1 python benchmarks/cuda_pass_agreement.py --one-chunk

``--one-chunk`` makes the CPU's pair pass one chunk (the device's summation order); without
it the CPU adds some contributions in another order and the runs drift apart by rounding.
About 7 minutes in the simulator on one core.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from soilbin.config import parse_scenario
from soilbin.engine import backend as backend_module
from soilbin.engine import contacts
from soilbin.experiments import subsoiling
from soilbin.experiments.bed import prepare_bed

SCENARIO = {
    "bed": {"length": 0.16, "width": 0.06, "depth": 0.04, "particle_diameter": 0.016,
            "protocol": "direct", "settle_max_time": 0.2, "relax_time": 0.01},
    "tool": {"kind": "conventional", "depth": 0.025, "speed": 4.0},
    "run": {"threads": 1, "start_clearance": 0.01, "freeze_wake_distance": 0.02},
    "analysis": {"zone_length": 0.05, "zone_start": 0.05},
}  # fmt: skip


def record_pass(scenario, bed, backend: str) -> list[tuple]:
    """(step, positions, velocities, active, geometry loads, contacts) of every step."""
    rows: list[tuple] = []
    build = backend_module.make_simulation

    def make(*args, **kwargs):
        sim = build(*args, **kwargs)

        def snap(s):
            state = s.state
            order = np.argsort(state.ids)
            rows.append(
                (
                    s.steps,
                    state.position[order].copy(),
                    state.velocity[order].copy(),
                    state.active[order].copy(),
                    s.geometry.last.copy(),
                    s.contact_count,
                )
            )

        sim.add_recorder(snap, sim.dt)
        return sim

    run = scenario.run.model_copy(update={"backend": backend})
    original = subsoiling.make_simulation
    subsoiling.make_simulation = make
    try:
        subsoiling.simulate_pass(scenario.model_copy(update={"run": run}), bed, progress=False)
    finally:
        subsoiling.make_simulation = original
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--one-chunk", action="store_true",
                        help="the CPU's pair pass in one chunk (the device's order)")  # fmt: skip
    args = parser.parse_args()
    if args.one_chunk:
        contacts.chunk_length = lambda n, distance, threads: max(n, 1)
    scenario = parse_scenario(SCENARIO)
    bed = prepare_bed(scenario.bed, threads=1, progress=False)
    runs = {}
    for backend in ("cpu", "cuda"):
        t0 = time.perf_counter()
        runs[backend] = record_pass(scenario, bed, backend)
        print(f"{backend}: {len(runs[backend])} steps in {time.perf_counter() - t0:.0f} s")
    a_rows, b_rows = runs["cpu"], runs["cuda"]
    for a, b in zip(a_rows, b_rows, strict=True):
        differs = (not np.array_equal(a[1], b[1]) or not np.array_equal(a[2], b[2])
                   or not np.array_equal(a[3], b[3]) or a[5] != b[5]
                   or not np.array_equal(a[4][:, 6], b[4][:, 6]))  # fmt: skip
        if differs:
            print(
                f"first difference at step {a[0]}: positions {np.abs(a[1] - b[1]).max():.3g} m,"
                f" velocities {np.abs(a[2] - b[2]).max():.3g} m/s, active flags "
                f"{int((a[3] != b[3]).sum())}, contacts {a[5]} / {b[5]}"
            )
            break
    else:
        print(
            f"positions, velocities, active flags and contact counts equal over all "
            f"{len(a_rows)} steps"
        )
    loads = max(np.abs(a[4] - b[4]).max() for a, b in zip(a_rows, b_rows, strict=True))
    print(
        f"largest geometry-load difference {loads:.3g} N of "
        f"{max(np.abs(a[4]).max() for a in a_rows):.4g} N; fewest particles awake "
        f"{min(int(a[3].sum()) for a in a_rows)} of {len(a_rows[0][3])}"
    )


if __name__ == "__main__":
    main()
