"""Compile every kernel of the CUDA backend to PTX for a real GPU, without a GPU.

Step 1 (``record``, under the simulator): run a small scene that launches every kernel, with
``SOILBIN_CUDA_RECORD_SIGNATURES=1``, and save the argument types of each launch. Step 2
(``compile``, without the simulator; needs libNVVM, e.g. ``pip install nvidia-nvvm
nvidia-cuda-nvrtc``): compile each kernel's Python function for those types to PTX for
compute capability 9.0 (H100), which types and lowers every device function it calls (the CPU
laws included) exactly as a launch on the GPU would.

    NUMBA_ENABLE_CUDASIM=1 SOILBIN_CUDA_RECORD_SIGNATURES=1 \
        python benchmarks/cuda_compile_check.py record sigs.pkl
    NUMBA_ENABLE_CUDASIM=0 python benchmarks/cuda_compile_check.py compile sigs.pkl
"""

from __future__ import annotations

import importlib
import pickle
import sys


def record(path: str) -> None:
    import numpy as np
    import trimesh

    from soilbin.engine import ContactOptions, Particles
    from soilbin.engine.cuda import runtime
    from soilbin.engine.cuda.simulation import CudaSimulation
    from soilbin.engine.factory import fill_box
    from soilbin.engine.freezing import Freezing
    from soilbin.engine.walls import Cylinder, Motion, Plane, TriangleMesh, box_walls
    from soilbin.materials import paper_loam

    lo, hi = (0.0, 0.0, 0.0), (0.03, 0.03, 0.05)
    for model in ("A", "C"):
        p = fill_box(lo, hi, 0.008, 2000.0, count=12, seed=1)
        plate = trimesh.creation.box((0.02, 0.02, 0.01))
        plate.apply_translation((0.015, 0.015, 0.03))
        turning = trimesh.creation.box((0.01, 0.01, 0.01))
        turning.apply_translation((0.015, 0.015, 0.04))
        geoms = [
            *box_walls(lo, hi, 1),
            Cylinder("pipe", 1, base=(0.015, 0.015, 0.0), radius=0.012, length=0.05),
            TriangleMesh.from_trimesh("plate", 1, plate, Motion(velocity=(0, 0, -0.2))),
            TriangleMesh.from_trimesh(
                "spin", 1, turning, Motion(angular_velocity=(0, 0, 1), center=(0.015, 0.015, 0.04))
            ),
        ]
        sim = CudaSimulation(
            p,
            paper_loam(),
            geoms,
            options=ContactOptions(rolling_model=model),
            domain=((-1, -1, -1), (1, 1, 0.045)),
        )
        sim.drag = 10.0
        for _ in range(3):
            sim.step()
        sim.freeze(Freezing(("plate",), wake_distance=0.005, check_interval=1,
                            sleep_speed=0.001))  # fmt: skip
        sim.set_velocity((0.0, 0.0, 0.01))
        sim.step()
        sim.unfreeze()
        sim.delete_above(0.04)
        sim.step()
        _ = sim.contact_count, sim.forces, sim.state_arrays(), sim.contact_statistics()
        np.asarray(sim.geometry.last)
    # a particle touching more planes than the first slots hold: the slots widen, it is redone
    one = Particles.from_spheres([[0.0, 0.0, 0.0]], 0.004, 2000.0)
    planes = [Plane(f"p{k}", 1, point=tuple(-0.0035 * np.array(d)), normal=d)
              for k, d in enumerate(np.eye(3).tolist() + (-np.eye(3)).tolist()
                                    + [[0.6, 0.8, 0.0], [0.0, 0.6, 0.8]])]  # fmt: skip
    CudaSimulation(one, paper_loam(), planes, gravity=(0, 0, 0)).step()
    with open(path, "wb") as fh:
        pickle.dump({k: sorted(v, key=str) for k, v in runtime.signatures.items()}, fh)
    print(
        f"recorded {sum(len(v) for v in runtime.signatures.values())} signatures of "
        f"{len(runtime.signatures)} kernels"
    )


def compile_all(path: str, cc=(9, 0)) -> None:
    from numba import cuda

    with open(path, "rb") as fh:
        signatures = pickle.load(fh)
    failed = 0
    for name, sigs in sorted(signatures.items()):
        module, func = name.split(":")
        kernel = getattr(importlib.import_module(module), func)
        for sig in sigs:
            try:
                ptx, _ = cuda.compile_ptx(kernel.py_func, sig, cc=cc)
                print(f"ok   {name} ({len(ptx)} bytes of PTX)")
            except Exception as exc:  # report every failure, then fail
                failed += 1
                print(f"FAIL {name} {sig}: {type(exc).__name__}: {exc}")
    if failed:
        sys.exit(f"{failed} kernel signatures failed to compile")


if __name__ == "__main__":
    {"record": record, "compile": compile_all}[sys.argv[1]](sys.argv[2])
