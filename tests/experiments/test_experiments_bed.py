import numpy as np
import pytest

from soilbin.config import BedConfig
from soilbin.engine.simulation import Simulation
from soilbin.engine.walls import box_walls
from soilbin.errors import InputError
from soilbin.experiments.bed import Bed, load_bed, measure_packing, prepare_bed, save_bed
from soilbin.materials import STEEL

SMALL = dict(length=0.16, width=0.08, depth=0.06, particle_diameter=0.012, settle_max_time=0.8,
             relax_time=0.05)  # fmt: skip


def test_measure_packing_of_a_cubic_lattice():
    g = np.arange(12) * 0.01
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    m = measure_packing(x, np.full(len(x), 0.0051), np.full(len(x), 2.0), [0.03] * 3, [0.08] * 3)
    assert m.coordination_number == 6.0
    assert m.bulk_density == pytest.approx(2.0 * m.particles / 0.05**3)
    assert m.mean_overlap_ratio == pytest.approx(0.0002 / 0.0051)


@pytest.fixture(scope="module")
def direct_bed():
    cfg = BedConfig(protocol="direct", **SMALL)
    return cfg, prepare_bed(cfg, threads=1, progress=False)


def test_prepared_bed_lies_below_the_surface_and_is_settled(direct_bed):
    cfg, bed = direct_bed
    particles, report = bed.particles, bed.report
    # trimmed at z = 0, the bed springs back a little as the cut relieves its overlaps (HSCM's
    # unloading branch): tens of micrometres here, far below a hundredth of a diameter
    assert (particles.position[:, 2] <= 0.01 * cfg.particle_diameter).all()
    assert (particles.position[:, 2] - particles.radius >= -cfg.depth - 1e-3).all()
    assert report["settle"]["settled"]
    assert report["particles_kept"] < report["particles_filled"]  # the trim removed the top
    assert 0.45 < report["packing"]["solid_fraction"] < 0.7
    assert report["packing"]["coordination_number"] > 3.0
    relax = next(s for s in report["stages"] if s["stage"] == "relax")
    step = 1e-3  # s: the stage ends on a whole step
    assert cfg.relax_time - step <= relax["time_s"] <= cfg.relax_max_time + step
    assert relax["at_rest"] == (relax["speed_p99"] <= cfg.rest_speed)


def _continue(bed: Bed, steps: int) -> Simulation:
    """A new simulation of the bed's scene, loaded with the bed's state, run *steps* steps."""
    cfg = BedConfig.model_validate(bed.config)
    lo = np.array([0.0, -0.5 * cfg.width, -cfg.depth])
    hi = np.array([cfg.length, 0.5 * cfg.width, -cfg.depth + 2.5 * cfg.depth])
    walls = box_walls(lo, hi + np.array([0, 0, 1.25 * cfg.depth]), STEEL)
    sim = Simulation(bed.particles, cfg.soil.material_table(), walls,
                     options=cfg.soil.contact_options(), threads=1)  # fmt: skip
    sim.load_state(bed.state, bed.engine)
    for _ in range(steps):
        sim.step()
    return sim


def test_a_saved_bed_continues_exactly_as_the_bed_in_memory(direct_bed, tmp_path):
    _, bed = direct_bed
    path = save_bed(tmp_path / "bed.h5", bed)
    again = load_bed(path)
    assert again.report == bed.report and again.config["protocol"] == "direct"
    for name, array in bed.state.items():
        np.testing.assert_array_equal(again.state[name], array, err_msg=name)
    in_memory, reloaded = _continue(bed, 200), _continue(again, 200)
    a, b = in_memory.state_arrays(), reloaded.state_arrays()
    assert a.keys() == b.keys()
    for name in a:  # everything: particles, velocities, list, pair and wall histories
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert in_memory.state_meta() == reloaded.state_meta()
    for name, series in in_memory.forces.as_arrays().items():
        np.testing.assert_array_equal(series, reloaded.forces.as_arrays()[name], err_msg=name)


def test_the_bed_keeps_its_contact_history_and_rests(direct_bed):
    _, bed = direct_bed
    assert (bed.state["nbr_delta0"] > 0).mean() > 0.5  # plastic overlaps of the settled bed
    assert np.abs(bed.state["nbr_spring"]).max() > 0  # tangential springs
    assert bed.engine["time"] > 0 and bed.report["speed_median"] < 0.01


def test_a_bed_file_without_history_is_refused_with_the_command_to_rebuild_it(tmp_path):
    from soilbin.io.checkpoint import save_checkpoint

    old = tmp_path / "old_bed.h5"
    save_checkpoint(old, {"position": np.zeros((1, 3))}, {"report": {}, "bed": {}})
    with pytest.raises(InputError, match="soilbin bed prepare"):
        load_bed(old)


def test_surcharge_compacts_the_bed_more_than_no_surcharge(direct_bed):
    _, loose = direct_bed
    cfg = BedConfig(protocol="surcharge", surcharge_fill_height=0.18, surcharge_stress=6000.0,
                    **SMALL)  # fmt: skip
    pressed = prepare_bed(cfg, threads=1, progress=False).report
    stage = next(s for s in pressed["stages"] if s["stage"] == "surcharge")
    assert stage["reached"]
    assert pressed["packing"]["bulk_density"] > loose.report["packing"]["bulk_density"] * 1.03


def test_an_interrupted_preparation_continues_to_the_same_bed(tmp_path):
    cfg = BedConfig(protocol="surcharge", surcharge_fill_height=0.18, surcharge_stress=6000.0,
                    **SMALL)  # fmt: skip
    whole = prepare_bed(cfg, threads=1, progress=False)
    calls = {"n": 0}

    def interrupt(history):
        calls["n"] += 1
        if calls["n"] == 4:  # in the settling, after a few checkpoints
            raise KeyboardInterrupt

    from soilbin.experiments import bed as bed_module

    original = bed_module.settle

    def settle_then_stop(sim, *args, on_check=None, **kwargs):
        def both(history):
            on_check(history)
            interrupt(history)

        return original(sim, *args, on_check=both, **kwargs)

    bed_module.settle = settle_then_stop
    try:
        with pytest.raises(KeyboardInterrupt):
            prepare_bed(cfg, threads=1, progress=False, work_dir=tmp_path, checkpoint_interval=0.1)
    finally:
        bed_module.settle = original
    assert (tmp_path / "bed_preparation.h5").is_file()
    resumed = prepare_bed(cfg, threads=1, progress=False, work_dir=tmp_path)
    for name, array in whole.state.items():
        np.testing.assert_array_equal(resumed.state[name], array, err_msg=name)
    assert resumed.report["stages"] == whole.report["stages"]


def test_a_fill_too_low_to_reach_the_depth_is_refused():
    cfg = BedConfig(protocol="tall-fill", fill_height=0.07, **SMALL)
    with pytest.raises(InputError, match=r"bed\.fill_height"):
        prepare_bed(cfg, threads=1, progress=False)
