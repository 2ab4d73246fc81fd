import numpy as np
import pytest

from soilbin.config import BedConfig
from soilbin.errors import InputError
from soilbin.experiments.bed import load_bed, measure_packing, prepare_bed, save_bed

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
    return cfg, *prepare_bed(cfg, threads=1, progress=False)


def test_prepared_bed_lies_below_the_surface_and_is_settled(direct_bed):
    cfg, particles, report = direct_bed
    assert (particles.position[:, 2] <= 0.0).all()
    assert (particles.position[:, 2] - particles.radius >= -cfg.depth - 1e-3).all()
    assert report.settle["settled"]
    assert report.particles_kept < report.particles_filled  # the trim removed the top
    assert 0.45 < report.packing.solid_fraction < 0.7
    assert report.packing.coordination_number > 3.0


def test_bed_round_trips_through_its_file(direct_bed, tmp_path):
    cfg, particles, report = direct_bed
    path = save_bed(tmp_path / "bed.h5", particles, report, cfg)
    again, meta = load_bed(path)
    np.testing.assert_array_equal(again.position, particles.position)
    assert meta["bed"]["protocol"] == "direct"
    assert meta["report"]["particles_kept"] == len(particles)


def test_surcharge_compacts_the_bed_more_than_no_surcharge(direct_bed):
    _, _, loose = direct_bed
    cfg = BedConfig(protocol="surcharge", surcharge_fill_height=0.15, surcharge_stress=6000.0,
                    **SMALL)  # fmt: skip
    _, pressed = prepare_bed(cfg, threads=1, progress=False)
    stage = next(s for s in pressed.stages if s["stage"] == "surcharge")
    assert stage["reached"]
    assert pressed.packing.bulk_density > loose.packing.bulk_density * 1.03


def test_a_fill_too_low_to_reach_the_depth_is_refused():
    cfg = BedConfig(protocol="tall-fill", fill_height=0.07, **SMALL)
    with pytest.raises(InputError, match=r"bed\.fill_height"):
        prepare_bed(cfg, threads=1, progress=False)
