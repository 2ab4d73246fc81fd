"""The CUDA backend against the CPU engine on small cohesive scenes (run in numba-cuda's
simulator where there is no GPU): agreement over many steps, history across rebuilds,
checkpoints, geometry force recording, deletion and domain loss, and the experiments' use."""

import itertools
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh
from cuda_scenes import (
    HI,
    LO,
    by_id,
    needs_cuda,
    pair_of_runs,
    plate_scene,
    relative_difference,
    settled_bed,
)

from soilbin.engine import ContactOptions
from soilbin.errors import InputError

pytestmark = needs_cuda


@pytest.fixture(scope="module")
def bed():
    return settled_bed()


def _step_both(cpu, gpu, steps):
    for _ in range(steps):
        cpu.step()
        gpu.step()


def test_cuda_cohesive_bed_with_a_moving_mesh_agrees_with_the_cpu(bed):
    cpu, gpu = pair_of_runs(bed, lambda: plate_scene(bed))
    _step_both(cpu, gpu, 40)
    diff = relative_difference(cpu, gpu)
    # measured 3e-16 (positions), 3e-14 (velocities), 7e-13 (spins): the CPU kernels contract
    # a·b + c into fused multiply–adds and the device path here does not; without that
    # (NUMBA_DISABLE_JIT, next test) the two agree bit for bit
    assert diff["position"] < 1e-13 and diff["velocity"] < 1e-11, diff
    assert diff["angular_velocity"] < 1e-10, diff
    assert gpu.contact_count == cpu.contact_count > 0
    assert gpu.neighbors.builds == cpu.neighbors.builds >= 2
    g = gpu.geometry.index["plate"]
    assert gpu.geometry.last[g, 6] == cpu.geometry.last[g, 6] > 0  # the plate is pressing
    a, b = cpu.forces.as_arrays(), gpu.forces.as_arrays()
    assert set(a) == set(b)
    for key in a:
        np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-10 * np.abs(a[key]).max())


_BITWISE = """
import numpy as np
from cuda_scenes import pair_of_runs, plate_scene, relative_difference, settled_bed
from soilbin.engine import ContactOptions
from soilbin.engine.freezing import Freezing
bed = settled_bed(count=20, time=0.01)
cpu, gpu = pair_of_runs(bed, lambda: plate_scene(bed, velocity=(0.5, 0.0, -1.0)))
for _ in range(15):
    cpu.step()
    gpu.step()
d = relative_difference(cpu, gpu)
f = np.abs(cpu.forces.as_arrays()["plate"] - gpu.forces.as_arrays()["plate"]).max()
assert cpu.neighbors.builds >= 2 and cpu.geometry.last[-1, 6] > 0
# the newer options, the background drag and freezing around the moving plate
options = ContactOptions(tangential_model="mindlin", cohesion_version="V2-half",
                         rolling_model="C")
cpu, gpu = pair_of_runs(bed, lambda: plate_scene(bed, velocity=(0.5, 0.0, -1.0)),
                        options=options)
for sim in (cpu, gpu):
    sim.drag = 20.0
    sim.freeze(Freezing(("plate",), wake_distance=0.004, wake_speed=1e-3, check_interval=3,
                        sleep_speed=9e-4, sleep_time=6 * sim.dt))
assert 0 < cpu.active_count < cpu.n, cpu.active_count
for _ in range(15):
    cpu.step()
    gpu.step()
assert gpu.active_count == cpu.active_count and cpu.geometry.last[-1, 6] > 0
d2 = relative_difference(cpu, gpu)
f2 = np.abs(cpu.forces.as_arrays()["plate"] - gpu.forces.as_arrays()["plate"]).max()
print(max(d.values()), f, max(d2.values()), f2)
"""


@pytest.mark.slow
def test_cuda_run_reproduces_the_uncompiled_cpu_engine_bit_for_bit():
    # with Numba's JIT off the CPU kernels run as Python, rounding each operation once, as the
    # simulator does: then every position, velocity, spin and plate force is the same double
    env = dict(os.environ, NUMBA_DISABLE_JIT="1", NUMBA_ENABLE_CUDASIM="1")
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(_BITWISE)], env=env,
                         cwd=Path(__file__).parent, capture_output=True, text=True,
                         timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split() == ["0.0"] * 4, out.stdout


def test_cuda_history_survives_rebuilds(bed):
    cpu, gpu = pair_of_runs(bed, lambda: plate_scene(bed, velocity=(0.0, 0.0, -0.5)))
    _step_both(cpu, gpu, 30)
    assert gpu.neighbors.builds >= 3
    a, b = _holding(cpu.state_arrays()), _holding(gpu.state_arrays())
    for key in ("nbr_start", "nbr", "geo_rows", "geo_key", "geo_count"):
        np.testing.assert_array_equal(b[key], a[key])
    for key in ("nbr_delta0", "nbr_spring", "geo_delta0", "geo_spring"):
        scale = np.abs(a[key]).max()
        assert scale > 0.0, key  # plastic overlaps and springs built up and were carried
        np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-9 * scale)


def _holding(arrays):
    """Checkpoint arrays with the geometry rows of particles holding contacts only (the CPU
    also keeps empty rows of particles near geometry)."""
    keep = arrays["geo_count"] > 0
    out = dict(arrays)
    for key in ("geo_rows", "geo_key", "geo_delta0", "geo_spring", "geo_count"):
        out[key] = arrays[key][keep]
    return out


@pytest.mark.parametrize("rolling_model", ["A", "C"])
def test_cuda_checkpoint_round_trip_continues_the_same_run(bed, tmp_path, rolling_model):
    from soilbin.engine.cuda.simulation import CudaSimulation
    from soilbin.engine.simulation import Simulation
    from soilbin.io.checkpoint import load_checkpoint, save_checkpoint
    from soilbin.materials import paper_loam

    options = ContactOptions(rolling_model=rolling_model)

    def scene(kind=CudaSimulation):
        kw = {"threads": 1} if kind is Simulation else {}
        return kind(bed.take(np.arange(len(bed))), paper_loam(), plate_scene(bed),
                    options=options, **kw)  # fmt: skip

    whole = scene()
    for _ in range(20):
        whole.step()
    first = scene()
    for _ in range(10):
        first.step()
    save_checkpoint(tmp_path / "state.h5", first.state_arrays(), first.state_meta())
    arrays, meta = load_checkpoint(tmp_path / "state.h5")
    second = scene()
    second.load_state(arrays, meta)
    for _ in range(10):
        second.step()
    assert second.steps == whole.steps and second.time == whole.time
    for key in ("position", "velocity", "angular_velocity"):
        np.testing.assert_array_equal(getattr(second.state, key), getattr(whole.state, key))
    # the checkpoint has the CPU's layout: the CPU engine resumes it too
    on_cpu = scene(Simulation)
    on_cpu.load_state(arrays, meta)
    for _ in range(10):
        on_cpu.step()
    diff = relative_difference(whole, on_cpu)
    assert max(diff.values()) < 1e-10, diff


def test_cuda_geometry_force_series_is_recorded_every_step_and_batched(bed, monkeypatch):
    from soilbin.engine.cuda import geometry

    monkeypatch.setattr(geometry, "RECORD_ROWS", 3)  # copy to the host every 3 records
    cpu, gpu = pair_of_runs(bed, lambda: plate_scene(bed))
    gpu.forces.every = cpu.forces.every = 2
    _step_both(cpu, gpu, 11)
    a, b = cpu.forces.as_arrays(), gpu.forces.as_arrays()
    assert len(b["time"]) == len(a["time"]) == 5
    np.testing.assert_array_equal(b["time"], a["time"])
    np.testing.assert_array_equal(b["plate.position"], a["plate.position"])
    scale = np.abs(a["plate"]).max()
    np.testing.assert_allclose(b["plate"], a["plate"], rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(gpu.geometry.last, cpu.geometry.last, rtol=1e-10, atol=1e-14)


def test_cuda_type_c_rolling_deletion_and_domain_loss_agree_with_the_cpu(bed):
    from soilbin.engine.walls import box_walls

    flying = bed.take(np.arange(len(bed)))
    top = int(np.argmax(flying.position[:, 2]))
    flying.velocity[top] = (0.0, 0.0, 3.0)  # leaves the domain within a few steps
    z_top = float(flying.position[top, 2])
    domain = ((-0.01, -0.01, -0.01), (0.05, 0.05, z_top + 0.0005))
    cpu, gpu = pair_of_runs(flying, lambda: box_walls((0, 0, 0), (0.04, 0.04, 0.08), 1),
                            options=ContactOptions(rolling_model="C"), domain=domain)  # fmt: skip
    _step_both(cpu, gpu, 12)
    assert gpu.lost_particles == cpu.lost_particles == 1
    z_cut = float(np.median(cpu.state.position[:, 2]))
    assert gpu.delete_above(z_cut) == cpu.delete_above(z_cut) > 0
    assert gpu.n == cpu.n
    np.testing.assert_array_equal(np.sort(gpu.state.ids), np.sort(cpu.state.ids))
    _step_both(cpu, gpu, 8)
    diff = relative_difference(cpu, gpu)
    assert max(diff.values()) < 1e-9, diff
    assert np.abs(by_id(gpu, "torque")).max() > 0.0


def test_cuda_backend_is_refused_in_one_line_naming_run_backend(monkeypatch, bed):
    from soilbin.engine.backend import make_simulation
    from soilbin.engine.cuda import runtime, simulation
    from soilbin.materials import paper_loam

    def unavailable():
        return False, "no CUDA GPU or driver found (and NUMBA_ENABLE_CUDASIM is not 1)"

    monkeypatch.setattr(runtime, "cuda_status", unavailable)
    monkeypatch.setattr(simulation, "cuda_status", unavailable)
    for build in (lambda: make_simulation(bed, paper_loam(), backend="cuda"),
                  lambda: simulation.CudaSimulation(bed, paper_loam())):  # fmt: skip
        with pytest.raises(InputError, match=r"run\.backend") as err:
            build()
        assert "\n" not in str(err.value) and "no CUDA GPU" in str(err.value)
    with pytest.raises(InputError, match="'cpu' or 'cuda'"):
        make_simulation(bed, paper_loam(), backend="opencl")


def test_cuda_simulation_serves_the_experiments_interface(bed):
    from soilbin.config import RunConfig
    from soilbin.engine.backend import make_simulation
    from soilbin.experiments.settling import settle
    from soilbin.materials import paper_loam

    settings = RunConfig(backend="cuda", threads=1).engine_settings()
    sim = make_simulation(bed.take(np.arange(len(bed))), paper_loam(), plate_scene(bed),
                          **settings)  # fmt: skip
    assert type(sim).__name__ == "CudaSimulation"
    seen, fired = [], []
    sim.add_recorder(lambda s: seen.append((s.steps, float(s.state.velocity[:, 2].sum()))),
                     3 * sim.dt)  # fmt: skip
    sim.add_event(5 * sim.dt, lambda s: fired.append(s.steps))
    first = sim.state.position
    assert np.shares_memory(sim.state.position, first)  # one host copy while nothing changes
    with pytest.raises(ValueError, match="read-only"):
        sim.state.position[0, 0] = 1.0
    report = settle(sim, 10 * sim.dt, check_interval=4 * sim.dt, progress=False)
    assert not np.shares_memory(sim.state.position, first) and sim.steps == 10
    assert [s for s, _ in seen] == [3, 6, 9] and fired == [5]
    assert report.contact_counts[-1] == sim.contact_count > 0
    assert sim.kinetic_energy() > 0.0
    assert sim.run_until(lambda s: s.steps >= 12, 10 * sim.dt, progress=False)
    assert sim.steps == 12 and sim.time == pytest.approx(12 * sim.dt)
    assert len(sim.particles) == sim.n == len(bed)


def test_cuda_engine_benchmark_reports_the_cpu_fields(bed):
    from soilbin import benchmark
    from soilbin.engine.walls import box_walls

    def run(backend):
        walls = box_walls((0, 0, 0), (0.04, 0.04, 0.08), 1)
        return benchmark._timed_run(bed, walls, 3, 1, False, ContactOptions(), backend=backend)

    cpu, gpu = run("cpu"), run("cuda")
    assert set(gpu) == set(cpu) and gpu["particles"] == len(bed)
    assert "simulator" in gpu["device"] or "NVIDIA" in gpu["device"].upper() or gpu["device"]
    assert set(gpu["stage_seconds"]) == set(cpu["stage_seconds"])


def _nvvm_found() -> bool:
    try:
        from cuda.pathfinder import load_nvidia_dynamic_lib

        load_nvidia_dynamic_lib("nvvm")
        load_nvidia_dynamic_lib("nvrtc")
        return True
    except Exception:
        return False


@pytest.mark.slow
@pytest.mark.skipif(
    not _nvvm_found(),
    reason="libNVVM not found (pip install -e .[ptx] "
    "to compile the CUDA kernels to PTX without a GPU)",
)
def test_cuda_kernels_compile_to_ptx_for_the_h100(tmp_path):
    script = Path(__file__).parents[2] / "benchmarks" / "cuda_compile_check.py"
    sigs = str(tmp_path / "sigs.pkl")
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1", SOILBIN_CUDA_RECORD_SIGNATURES="1")
    rec = subprocess.run([sys.executable, str(script), "record", sigs], env=env,
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert rec.returncode == 0, rec.stderr[-3000:]
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="0")
    env.pop("SOILBIN_CUDA_RECORD_SIGNATURES", None)
    out = subprocess.run([sys.executable, str(script), "compile", sigs], env=env,
                         capture_output=True, text=True, timeout=900)  # fmt: skip
    assert out.returncode == 0, (out.stdout + out.stderr)[-3000:]
    assert out.stdout.count("ok ") >= 20


@pytest.mark.slow
def test_cuda_bed_preparation_gives_the_cpu_bed():
    from soilbin.config import BedConfig
    from soilbin.experiments.bed import prepare_bed

    cfg = BedConfig(length=0.08, width=0.05, depth=0.03, particle_diameter=0.012,
                    fill_height=0.08, settle_max_time=0.01, relax_time=0.004,
                    relax_max_time=0.004)  # fmt: skip
    cpu = prepare_bed(cfg, threads=1, progress=False)
    gpu = prepare_bed(cfg, threads=1, progress=False, engine={"backend": "cuda"})
    a_ids, b_ids = cpu.state["ids"], gpu.state["ids"]
    assert len(b_ids) == len(a_ids) > 10
    np.testing.assert_array_equal(np.sort(b_ids), np.sort(a_ids))
    a = cpu.state["position"][np.argsort(a_ids)]
    b = gpu.state["position"][np.argsort(b_ids)]
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12)
    assert gpu.report["packing"] == pytest.approx(cpu.report["packing"])
    assert set(gpu.state) == set(cpu.state) and gpu.engine.keys() == cpu.engine.keys()


def test_cuda_mindlin_spring_and_v2_half_cohesion_agree_with_the_cpu(bed):
    options = ContactOptions(tangential_model="mindlin", cohesion_version="V2-half",
                             rolling_model="C")  # fmt: skip
    cpu, gpu = pair_of_runs(bed, lambda: plate_scene(bed), options=options)
    _step_both(cpu, gpu, 30)
    diff = relative_difference(cpu, gpu)
    assert diff["position"] < 1e-13 and diff["velocity"] < 1e-11, diff
    assert diff["angular_velocity"] < 1e-10, diff
    assert gpu.contact_count == cpu.contact_count > 0
    g = gpu.geometry.index["plate"]
    assert gpu.geometry.last[g, 6] == cpu.geometry.last[g, 6] > 0
    np.testing.assert_allclose(gpu.geometry.last, cpu.geometry.last, rtol=1e-9, atol=1e-12)
    # the options change the run: the linear spring and V2 give another one
    plain = pair_of_runs(bed, lambda: plate_scene(bed))[1]
    for _ in range(30):
        plain.step()
    assert relative_difference(plain, gpu)["velocity"] > 1e-6


def test_cuda_type_a_rolling_without_its_limiter_agrees_with_the_cpu(bed):
    options = ContactOptions(rolling_model="A", rolling_limiter=False)
    cpu, gpu = pair_of_runs(bed, lambda: plate_scene(bed), options=options)
    _step_both(cpu, gpu, 20)
    diff = relative_difference(cpu, gpu)
    assert diff["position"] < 1e-13 and diff["velocity"] < 1e-11, diff
    assert diff["angular_velocity"] < 1e-10, diff
    limited = pair_of_runs(bed, lambda: plate_scene(bed),
                           options=ContactOptions(rolling_model="A"))[1]  # fmt: skip
    for _ in range(20):
        limited.step()
    assert relative_difference(limited, gpu)["angular_velocity"] > 1e-6


def _probe_scene(bed, probe_at=(0.01, 0.02, 0.012), size=0.004):
    """The box walls and a small still cube inside the bed (freezing watches it)."""
    from soilbin.engine.walls import TriangleMesh, box_walls

    cube = trimesh.creation.box((size,) * 3)
    cube.apply_translation(probe_at)
    return [*box_walls(LO, HI, 1), TriangleMesh.from_trimesh("probe", 1, cube)]


def test_cuda_freezing_agrees_with_the_cpu_and_keeps_the_frozen_history(bed):
    from soilbin.engine.freezing import Freezing
    from soilbin.engine.simulation import Simulation
    from soilbin.materials import paper_loam

    cpu, gpu = pair_of_runs(bed, lambda: _probe_scene(bed))
    settings = Freezing(("probe",), wake_distance=0.008, wake_speed=1e-4, check_interval=2)
    frozen = gpu.freeze(settings)
    assert frozen == cpu.freeze(settings) and 0 < frozen < gpu.n
    assert gpu.active_count == cpu.active_count == gpu.n - frozen
    before = gpu.state_arrays()
    still = ~before["active"]
    # the awake soil is kicked upwards: it wakes frozen neighbours it touches
    for sim in (cpu, gpu):
        sim.set_velocity([0.0, 0.0, 0.05])
    np.testing.assert_array_equal(by_id(gpu, "velocity"), by_id(cpu, "velocity"))
    assert not by_id(gpu, "velocity")[~by_id(gpu, "active")].any()  # frozen stay at rest
    _step_both(cpu, gpu, 10)
    assert gpu.active_count == cpu.active_count > gpu.n - frozen  # some woke
    np.testing.assert_array_equal(by_id(gpu, "active"), by_id(cpu, "active"))
    diff = relative_difference(cpu, gpu)
    assert diff["position"] < 1e-13 and diff["velocity"] < 1e-11, diff
    assert gpu.contact_count == cpu.contact_count
    # particles still frozen have not moved, bit for bit
    after = gpu.state_arrays()
    asleep = ~by_id(gpu, "active")
    x0 = before["position"][np.argsort(before["ids"])]
    np.testing.assert_array_equal(by_id(gpu, "position")[asleep], x0[asleep])
    assert still.sum() > asleep.sum() > 0
    # pairs of two frozen particles kept their plastic overlap and springs
    a_hist, b_hist = _pairs_by_ids(before), _pairs_by_ids(after)
    asleep_ids = set(np.sort(before["ids"])[asleep].tolist())
    both = [k for k in a_hist if k in b_hist and set(k) <= asleep_ids and a_hist[k][0] > 0]
    assert both
    for key in both:
        np.testing.assert_array_equal(b_hist[key], a_hist[key])
    # the frozen state restarts on the CPU, where the same particles are frozen
    on_cpu = Simulation(bed.take(np.arange(len(bed))), paper_loam(), _probe_scene(bed),
                        threads=1)  # fmt: skip
    on_cpu.load_state(after, gpu.state_meta())
    assert on_cpu.active_count == gpu.active_count
    gpu.unfreeze()
    assert gpu.active_count == gpu.n and gpu.freezing is None


def test_cuda_soil_at_rest_freezes_again_as_on_the_cpu(bed):
    from soilbin.engine.freezing import Freezing

    cpu, gpu = pair_of_runs(bed, lambda: _probe_scene(bed))
    settings = Freezing(("probe",), wake_distance=0.008, wake_speed=0.02, check_interval=2,
                        sleep_speed=0.019, sleep_time=4 * cpu.dt)  # fmt: skip
    for sim in (cpu, gpu):
        sim.freeze(settings)
        sim.set_velocity([0.0, 0.0, 0.05])
    counts = []
    for _ in range(8):
        _step_both(cpu, gpu, 1)
        counts.append(gpu.active_count)
        np.testing.assert_array_equal(by_id(gpu, "active"), by_id(cpu, "active"))
        np.testing.assert_array_equal(by_id(gpu, "resting"), by_id(cpu, "resting"))
    fell_asleep = any(b < a for a, b in itertools.pairwise(counts))
    assert fell_asleep and counts[-1] > min(counts), counts  # and woke again
    diff = relative_difference(cpu, gpu)
    assert diff["position"] < 1e-13 and diff["velocity"] < 1e-11, diff


def _pairs_by_ids(arrays):
    """(plastic overlap, springs...) of each listed pair, by the pair's ids (lower row's first)."""
    start, nbr, ids = arrays["nbr_start"], arrays["nbr"], arrays["ids"]
    owner = np.repeat(np.arange(len(start) - 1), np.diff(start))
    hist = np.column_stack([arrays["nbr_delta0"], arrays["nbr_spring"]])
    return {(int(ids[i]), int(ids[j])): hist[e]
            for e, (i, j) in enumerate(zip(owner, nbr, strict=True))}  # fmt: skip


def test_cuda_background_drag_state_view_and_statistics_agree_with_the_cpu(bed):
    cpu, gpu = pair_of_runs(bed, lambda: plate_scene(bed))
    for sim in (cpu, gpu):
        sim.drag = 40.0
        sim.set_velocity([0.0, 0.1, 0.0], mask=sim.state.position[:, 2] > 0.012)
    _step_both(cpu, gpu, 15)
    diff = relative_difference(cpu, gpu)
    assert diff["position"] < 1e-13 and diff["velocity"] < 1e-11, diff
    for a, b in zip(cpu.contact_statistics(), gpu.contact_statistics(), strict=True):
        order_a, order_b = np.argsort(cpu.state.ids), np.argsort(gpu.state.ids)
        np.testing.assert_allclose(b[order_b], a[order_a], rtol=1e-9, atol=1e-15)
    assert gpu.contact_statistics()[1].max() > 0
    assert gpu.state.n == gpu.n and gpu.state.force.shape == (gpu.n, 3)
    assert gpu.kinetic_energy() == pytest.approx(cpu.kinetic_energy(), rel=1e-10)


def _many_planes(count):
    """*count* planes each cutting a particle at the origin 0.5 mm deep."""
    from soilbin.engine.walls import Plane

    golden = np.pi * (3.0 - np.sqrt(5.0))
    out = []
    for k in range(count):
        z = 1.0 - 2.0 * (k + 0.5) / count
        d = (np.sqrt(1 - z * z) * np.cos(golden * k), np.sqrt(1 - z * z) * np.sin(golden * k), z)
        out.append(Plane(f"p{k}", 1, point=tuple(-0.0035 * np.array(d)), normal=d))
    return out


def test_cuda_geometry_slots_grow_as_on_the_cpu_up_to_the_device_limit():
    from soilbin.engine import Particles
    from soilbin.engine.cuda.geometry_kernels import MAX_SLOTS
    from soilbin.engine.cuda.simulation import CudaSimulation
    from soilbin.engine.simulation import Simulation
    from soilbin.errors import CapacityError
    from soilbin.materials import paper_loam

    def scene(kind, count, capacity=None):
        p = Particles.from_spheres([[0.0, 0.0, 0.0]], 0.004, 2000.0, velocity=[[0.01, 0, 0]])
        kw = {"threads": 1} if kind is Simulation else {}
        return kind(p, paper_loam(), _many_planes(count), gravity=(0, 0, 0),
                    geometry_capacity=capacity, **kw)  # fmt: skip

    grown, wide = scene(CudaSimulation, 12), scene(CudaSimulation, 12, MAX_SLOTS)
    cpu = scene(Simulation, 12)
    for sim in (grown, wide, cpu):
        for _ in range(5):
            sim.step()
    assert grown.geometry.capacity == 12 and grown.geometry.host_history()["count"].max() == 12
    np.testing.assert_array_equal(grown.state.position, wide.state.position)
    np.testing.assert_array_equal(grown.forces.as_arrays()["p0"], wide.forces.as_arrays()["p0"])
    x = cpu.state.position
    np.testing.assert_allclose(grown.state.position, x, rtol=0, atol=1e-12 * np.abs(x).max())
    with pytest.raises(CapacityError, match=r"run\.geometry_capacity"):
        scene(CudaSimulation, 12, 6)
    with pytest.raises(InputError, match=r"run\.geometry_capacity.*run\.backend = 'cpu'") as err:
        scene(CudaSimulation, MAX_SLOTS + 2)
    assert "\n" not in str(err.value)
    with pytest.raises(InputError, match=r"run\.geometry_capacity"):
        scene(CudaSimulation, 12, MAX_SLOTS + 1)


def test_cuda_neighbour_rows_grow_and_a_fixed_capacity_names_its_setting(bed):
    from soilbin.engine.walls import box_walls
    from soilbin.errors import CapacityError

    wide_skin = 0.012  # many neighbours within R_i + R_j + skin
    cpu, gpu = pair_of_runs(bed, lambda: box_walls(LO, HI, 1), skin=wide_skin)
    most = int(np.diff(gpu.neighbors.arrays()["nbr_start"]).max())
    np.testing.assert_array_equal(gpu.neighbors.arrays()["nbr"], cpu.neighbors.nbr)
    with pytest.raises(CapacityError, match=r"run\.neighbor_capacity") as err:
        pair_of_runs(bed, lambda: box_walls(LO, HI, 1), skin=wide_skin,
                     neighbor_capacity=most - 1)  # fmt: skip
    assert err.value.setting == "run.neighbor_capacity" and err.value.needed == most


def test_cuda_load_state_keeps_the_state_skin_unless_one_was_given(bed):
    from soilbin.engine.cuda.simulation import CudaSimulation
    from soilbin.materials import paper_loam

    source = CudaSimulation(bed.take(np.arange(len(bed))), paper_loam(), plate_scene(bed),
                            skin=0.002)  # fmt: skip
    source.step()
    arrays, meta = source.state_arrays(), source.state_meta()
    assert meta["skin"] == 0.002
    kept = CudaSimulation(bed.take(np.arange(len(bed))), paper_loam(), plate_scene(bed))
    kept.load_state(arrays, meta)
    assert kept.neighbors.skin == kept.geometry.skin == 0.002
    np.testing.assert_array_equal(kept.neighbors.arrays()["nbr"], arrays["nbr"])
    given = CudaSimulation(bed.take(np.arange(len(bed))), paper_loam(), plate_scene(bed),
                           skin=0.0005)  # fmt: skip
    builds = given.neighbors.builds
    given.load_state(arrays, meta)
    assert given.neighbors.skin == 0.0005 and given.neighbors.builds == builds + 1
    arrays["position"][:] += 1.0  # the simulation holds its own copy
    assert given.state.position.max() < 1.0


def test_cuda_passes_build_their_engine_from_run_settings(monkeypatch):
    from soilbin.config import Scenario
    from soilbin.experiments import bed as bed_module
    from soilbin.experiments import subsoiling

    seen = []

    class Stop(Exception):
        pass

    def capture(*args, **kwargs):
        seen.append(kwargs)
        raise Stop

    from soilbin.engine import Particles

    scenario = Scenario.model_validate({
        "bed": {"length": 0.3, "width": 0.1, "depth": 0.1, "particle_diameter": 0.02,
                "fill_height": 0.15},
        "tool": {"depth": 0.05}, "run": {"backend": "cuda", "neighbor_capacity": 50},
    })  # fmt: skip
    monkeypatch.setattr(bed_module, "make_simulation", capture)
    with pytest.raises(Stop):
        bed_module.prepare_bed(scenario.bed, progress=False,
                               engine=scenario.run.engine_settings())  # fmt: skip
    assert seen[-1]["backend"] == "cuda" and seen[-1]["neighbor_capacity"] == 50
    monkeypatch.setattr(subsoiling, "make_simulation", capture)
    particles = Particles.from_spheres([[0.1, 0.0, -0.05]], 0.01, 2000.0)
    fake = bed_module.Bed(particles.arrays(), {"time": 0.0}, {},
                          scenario.bed.model_dump(mode="json"))  # fmt: skip
    with pytest.raises(Stop):
        subsoiling.simulate_pass(scenario, fake, progress=False)
    assert seen[-1]["backend"] == "cuda" and seen[-1]["neighbor_capacity"] == 50
