"""A small but complete subsoiling pass: run folder, metrics, files, resume."""

import json

import numpy as np
import pytest

from soilbin.config import dump_scenario, load_scenario, parse_scenario
from soilbin.engine.simulation import Simulation
from soilbin.errors import InputError
from soilbin.experiments.bed import prepare_bed
from soilbin.experiments.subsoiling import build_tool, run_subsoiling
from soilbin.geometry import Share, build_conventional_shank
from soilbin.io.runfolder import is_complete, read_metrics, read_time_series_csv
from soilbin.io.snapshots import read_snapshot_times

REQUIRED = ("draft_force", "draft_force_sd", "furrow_cross_section_area", "furrow_width",
            "lateral_soil_throw", "ridge_height", "dislodged_particles", "disturbed_particles",
            "disturbed_fraction_by_layer", "bulk_density_before", "bulk_density_after",
            "bulk_density_reduction_percent", "performance_index",
            "specific_loosening_resistance")  # fmt: skip

SMALL = {
    "bed": {"length": 0.36, "width": 0.16, "depth": 0.08, "particle_diameter": 0.016,
            "protocol": "direct", "settle_max_time": 0.6, "relax_time": 0.05},
    "tool": {"kind": "conventional", "depth": 0.06},
    "run": {"threads": 1, "checkpoint_interval": 0.1, "start_clearance": 0.02,
            "snapshot_interval": 0.1},
    "analysis": {"zone_length": 0.1},
}  # fmt: skip


@pytest.fixture(scope="module")
def small():
    scenario = parse_scenario(SMALL)
    return scenario, prepare_bed(scenario.bed, threads=1, progress=False)


@pytest.fixture(scope="module")
def finished(small, tmp_path_factory):
    scenario, bed = small
    out = tmp_path_factory.mktemp("runs") / "pass"
    return out, run_subsoiling(scenario, bed, out, progress=False)


def test_tool_mesh_sits_with_its_tip_at_the_origin():
    mesh = build_tool(parse_scenario({}).tool)
    assert mesh.is_watertight
    assert mesh.bounds[0, 2] == pytest.approx(0.0, abs=1e-9)
    assert mesh.bounds[1, 0] == pytest.approx(0.0, abs=1e-9)  # nothing ahead of the tip


def test_a_scenario_share_table_sets_the_share_of_either_shank():
    for kind in ("bioinspired", "conventional"):
        default = build_tool(parse_scenario({"tool": {"kind": kind}}).tool)
        wide = build_tool(parse_scenario({"tool": {"kind": kind, "share": {"width": 0.05}}}).tool)
        assert default.bounds[:, 1] == pytest.approx([-0.020, 0.020])
        assert wide.bounds[:, 1] == pytest.approx([-0.025, 0.025])  # the share is 50 mm wide
        # the share (L3 · L4 · t) grows by L3 · t · 10 mm where it stands out of the shank
        assert wide.volume - default.volume == pytest.approx(0.165 * 0.010 * 0.010, rel=1e-6)


def test_scenario_shank_dimensions_reach_the_builder():
    tool = {"kind": "conventional", "rake_angle_deg": 30.0, "shank_width": 0.03,
            "shank_length": 0.4, "shank_chord": 0.07,
            "share": {"length": 0.15, "width": 0.05, "thickness": 0.012}}  # fmt: skip
    built = build_tool(parse_scenario({"tool": tool}).tool)
    expected = build_conventional_shank(
        30.0, shank_width=0.03, shank_length=0.4, shank_chord=0.07, share=Share(0.15, 0.05, 0.012)
    )
    np.testing.assert_array_equal(built.vertices, expected.vertices)
    np.testing.assert_array_equal(built.faces, expected.faces)


def test_unset_shank_dimensions_leave_the_scenario_and_its_file_as_before():
    tool = parse_scenario({}).tool
    assert tool.share is None and tool.shank_keywords() == {}
    text = dump_scenario(parse_scenario({"tool": {"kind": "mesh", "mesh_file": "a.stl"}}))
    assert "share" not in text and "shank" not in text  # a mesh run's scenario.toml reads back


def test_a_share_table_reads_back_from_the_dumped_scenario(tmp_path):
    scenario = parse_scenario({"tool": {"share": {"width": 0.05}, "shank_length": 0.3}})
    (tmp_path / "s.toml").write_text(dump_scenario(scenario))
    assert load_scenario(tmp_path / "s.toml") == scenario


@pytest.mark.parametrize(
    ("tool", "field"),
    [
        ({"kind": "mesh", "mesh_file": "a.stl", "share": {"width": 0.05}}, "tool.share"),
        ({"kind": "mesh", "mesh_file": "a.stl", "shank_width": 0.03}, "tool.shank_width"),
        ({"kind": "mesh", "mesh_file": "a.stl", "shank_length": 0.3}, "tool.shank_length"),
        ({"kind": "mesh", "mesh_file": "a.stl", "shank_chord": 0.07}, "tool.shank_chord"),
        ({"kind": "bioinspired", "shank_chord": 0.07}, "tool.shank_chord"),
        ({"share": {"width": 0.0}}, "tool.share.width"),
        ({"share": {"length": -0.1}}, "tool.share.length"),
        ({"share": {"thick": 0.01}}, "tool.share.thick"),
        ({"shank_width": 0.0}, "tool.shank_width"),
    ],
)
def test_bad_or_misplaced_shank_dimensions_are_refused_naming_the_field(tool, field):
    with pytest.raises(InputError) as err:
        parse_scenario({"tool": tool})
    assert err.value.field == field
    assert "\n" not in str(err.value)


def test_a_dimension_the_builder_refuses_names_its_tool_key():
    tool = parse_scenario({"tool": {"kind": "conventional", "share": {"length": 0.9}}}).tool
    with pytest.raises(InputError, match="share's top") as err:
        build_tool(tool)
    assert err.value.field == "tool.shank_length"


def test_pass_writes_a_complete_run_folder(finished):
    out, _ = finished
    assert is_complete(out)
    for name in ("scenario.toml", "metrics.json", "forces.csv", "snapshots.h5", "vtk/particles.pvd",
                 "figures/draft_force.png", "figures/furrow_heat_map.png",
                 "figures/surface_profile.png", "figures/layer_distribution.png"):  # fmt: skip
        assert (out / name).is_file(), name
    assert not (out / "checkpoint.h5").exists()
    times = read_snapshot_times(out / "snapshots.h5")
    assert len(times) >= 4 and times[0] < 0.05 and np.all(np.diff(times) > 0)  # [0]: before
    pvd = (out / "vtk" / "particles.pvd").read_text()
    assert pvd.count("<DataSet") == len(times)
    on_disk = json.loads((out / "metrics.json").read_text())
    for key in REQUIRED:
        assert key in on_disk and key in on_disk["units"]


def test_pass_metrics_are_physical(finished):
    out, m = finished
    assert 5.0 < m["draft_force"] < 2000.0
    assert m["furrow_cross_section_area"] > 0.0
    assert m["bulk_density_after"] < m["bulk_density_before"]
    layers = m["disturbed_fraction_by_layer"]
    assert len(layers) == 3 and sum(layers) == pytest.approx(1.0)
    assert layers[0] == max(layers)  # a 60 mm deep pass disturbs the top layer most
    assert m["disturbed_particles"] > 0
    forces = read_time_series_csv(out / "forces.csv")
    assert np.all(np.diff(forces["tool_x_m"]) >= 0)  # the tool only moves forward
    assert forces["draft_N"].max() > 0


def test_interrupted_pass_resumes_to_the_same_result(small, finished, tmp_path, monkeypatch):
    scenario, bed = small
    _, whole = finished
    out = tmp_path / "pass"
    original = Simulation.run
    calls = {"n": 0}

    def interrupted(self, duration, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return original(self, duration, **kwargs)

    monkeypatch.setattr(Simulation, "run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_subsoiling(scenario, bed, out, progress=False)
    monkeypatch.setattr(Simulation, "run", original)
    assert not is_complete(out)
    resumed = run_subsoiling(scenario, bed, out, progress=False)
    assert is_complete(out)
    assert resumed["draft_force"] == whole["draft_force"]
    assert resumed["disturbed_particles"] == whole["disturbed_particles"]
    assert read_metrics(out)[0]["furrow_width"] == whole["furrow_width"]
    np.testing.assert_array_equal(read_snapshot_times(out / "snapshots.h5"),
                                  read_snapshot_times(finished[0] / "snapshots.h5"))  # fmt: skip


def test_a_pass_leaves_the_bed_it_started_from_unchanged(small, finished):
    scenario, bed = small
    again = prepare_bed(scenario.bed, threads=1, progress=False)
    for name, array in again.state.items():  # `finished` ran a pass on `bed` already
        np.testing.assert_array_equal(bed.state[name], array, err_msg=name)
