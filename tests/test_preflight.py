"""Input checks before the first time step: one test per class of bad input (no DEM work).

The classes are listed in docs/input_checks.md; every refusal names the dotted field.
"""

import math

import h5py
import numpy as np
import pytest
import trimesh

from soilbin.calibration.calibrate import CalibrationConfig
from soilbin.config import BedConfig, PackingScenario, ReposeScenario, parse_model, parse_scenario
from soilbin.errors import InputError
from soilbin.experiments.bed import Bed
from soilbin.io.checkpoint import save_checkpoint
from soilbin.preflight import (
    announce,
    check_bed,
    check_calibration,
    check_comparison,
    check_output,
    check_packing,
    check_repose,
    check_scenario,
    check_study,
)
from soilbin.studies.spec import expand_study

# the demo's bin (examples/demo.toml): quick to check, every check exercised
DEMO = {
    "bed": {"length": 1.0, "width": 0.4, "depth": 0.15, "particle_diameter": 0.012,
            "protocol": "surcharge", "surcharge_fill_height": 0.42},
    "tool": {"depth": 0.12},
    "run": {"start_clearance": 0.03},
    "analysis": {"zone_length": 0.3},
}  # fmt: skip


def scenario(**tables):
    """The demo scenario with some keys of its tables replaced."""
    data = {k: dict(v) for k, v in DEMO.items()}
    for table, values in tables.items():
        data.setdefault(table, {}).update(values)
    return parse_scenario(data)


def refused(call, *args, **kwargs) -> InputError:
    with pytest.raises(InputError) as info:
        call(*args, **kwargs)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{info.value.field} = ")
    return info.value


def shank_box(path, extents=(0.2, 0.03, 0.35), shift=(0.0, 0.0, 0.0), drop_face=False):
    """A box tool with its front at x = 0 and its bottom at z = 0 (plus *shift*), as a file."""
    mesh = trimesh.creation.box(extents)
    mesh.apply_translation((-0.5 * extents[0] + shift[0], shift[1], 0.5 * extents[2] + shift[2]))
    if drop_face:
        mesh = trimesh.Trimesh(mesh.vertices, mesh.faces[:-1], process=False)
    mesh.export(path)
    return str(path)


def mesh_tool(path, **tool):
    return scenario(tool={"kind": "mesh", "mesh_file": str(path), **tool})


# ----------------------------------------------------------------------------- a valid job
def test_a_valid_scenario_passes_with_an_estimate_from_the_benchmarks():
    e = check_scenario(scenario())
    assert e.particles_filled == 51287  # benchmarks/RESULTS.md: the demo bed's fill
    assert 0.9 * 45206 < e.particles_kept < 1.1 * 45206  # kept there (type C default)
    assert 60 < e.wall_time_s < e.wall_time_max_s  # the demo measured 2–3 min with two passes
    assert 2**27 < e.peak_memory_bytes < 2**30
    assert "particle-steps" in e.line() and "benchmarks/RESULTS.md" in e.line()


def test_the_tall_fill_count_is_the_benchmarks_own():
    e = check_bed(BedConfig(length=1.0, width=0.4, depth=0.15, particle_diameter=0.012,
                            fill_height=0.54))  # fmt: skip
    assert e.particles_filled == 66393  # benchmarks/RESULTS.md, bed protocols table
    assert 1.3 < e.particles_filled / e.particles_kept < 1.8  # type C: 66 393 / 45 943 measured


def test_a_mesh_tool_in_millimetres_passes(tmp_path):
    path = shank_box(tmp_path / "shank.stl", extents=(200.0, 30.0, 350.0))
    assert check_scenario(mesh_tool(path, mesh_units="mm")).particles_kept > 0


def test_the_estimate_is_announced_in_one_line(caplog):
    with caplog.at_level("INFO", logger="soilbin"):
        announce(check_scenario(scenario()))
    (record,) = caplog.records
    assert record.getMessage().startswith("estimate: ") and "\n" not in record.getMessage()


# ----------------------------------------------------------------------------- mesh files
def test_a_missing_mesh_file_is_refused(tmp_path):
    error = refused(check_scenario, mesh_tool(tmp_path / "none.stl"))
    assert error.field == "tool.mesh_file" and "existing file" in error.allowed


def test_an_unreadable_mesh_file_is_refused(tmp_path):
    path = tmp_path / "shank.stl"
    path.write_bytes(b"solid x\nfacet normal oops\nendsolid\n")
    error = refused(check_scenario, mesh_tool(path))
    assert error.field == "tool.mesh_file"


def test_an_empty_mesh_file_is_refused(tmp_path):
    path = tmp_path / "shank.obj"
    path.write_text("")
    assert refused(check_scenario, mesh_tool(path)).field == "tool.mesh_file"


def test_a_mesh_that_is_not_closed_is_refused(tmp_path):
    path = shank_box(tmp_path / "open.stl", drop_face=True)
    error = refused(check_scenario, mesh_tool(path))
    assert error.field == "tool.mesh_file" and "watertight" in error.allowed


def test_a_mesh_of_absurd_size_for_its_units_names_the_units_and_suggests_others(tmp_path):
    path = shank_box(tmp_path / "shank.stl", extents=(200.0, 30.0, 350.0))  # drawn in mm
    error = refused(check_scenario, mesh_tool(path))  # read as metres: 350 m tall
    assert error.field == "tool.mesh_units" and error.value == "m"
    assert "read in 'm' (assumed)" in error.allowed and "350 m" in error.allowed
    assert "'mm' (0.35 m)" in error.allowed


# ----------------------------------------------------------------------------- bed files
def fake_bed(path, **bed):
    config = BedConfig(**{**DEMO["bed"], **bed}).model_dump(mode="json")
    state = {"radius": np.full(3, 0.006), "nbr": np.zeros(0, np.int64)}
    return Bed(state, {"time": 0.0, "dt": 7e-5}, {"particles_kept": 3}, config).save(path)


def test_a_reused_bed_of_this_scenario_passes_without_a_fill(tmp_path):
    e = check_scenario(scenario(), bed_file=fake_bed(tmp_path / "bed.h5"))
    assert e.particles_filled == 0 and e.particles_kept == 3


def test_a_reused_bed_is_not_refused_for_how_its_fill_was_chosen(tmp_path):
    path = fake_bed(tmp_path / "bed.h5", surcharge_fill_height=0.2)
    assert check_scenario(scenario(bed={"surcharge_fill_height": 0.2}), bed_file=path)


def test_a_missing_bed_file_is_refused(tmp_path):
    error = refused(check_scenario, scenario(), bed_file=tmp_path / "none.h5")
    assert error.field == "--bed" and "bed prepare" in error.allowed


def test_a_bed_file_that_is_not_hdf5_is_refused(tmp_path):
    path = tmp_path / "bed.h5"
    path.write_text("not a bed")
    assert "not HDF5" in refused(check_scenario, scenario(), bed_file=path).allowed


def test_an_hdf5_file_that_is_not_soilbins_is_refused(tmp_path):
    path = tmp_path / "bed.h5"
    with h5py.File(path, "w") as file:
        file["x"] = np.zeros(2)
    assert "not soilbin's" in refused(check_scenario, scenario(), bed_file=path).allowed


def test_a_checkpoint_that_is_not_a_bed_is_refused(tmp_path):
    path = save_checkpoint(tmp_path / "checkpoint.h5", {"x": np.zeros(2)}, {"time": 1.0})
    assert "not a prepared bed" in refused(check_scenario, scenario(), bed_file=path).allowed


def test_a_bed_of_the_old_format_is_refused_with_how_to_rebuild_it(tmp_path):
    config = BedConfig(**DEMO["bed"]).model_dump(mode="json")
    path = save_checkpoint(tmp_path / "old.h5", {"radius": np.ones(2)},
                           {"format": "soilbin-bed", "bed": config, "report": {}})  # fmt: skip
    error = refused(check_scenario, scenario(), bed_file=path)
    assert error.field == "--bed" and "older soilbin" in error.allowed
    assert "soilbin bed prepare" in error.allowed


@pytest.mark.parametrize(
    ("made", "field"),
    [({"width": 0.5}, "bed.width"), ({"length": 1.2}, "bed.length"),
     ({"particle_diameter": 0.01}, "bed.particle_diameter"),
     ({"soil": {"yield_strength": 30000.0}}, "bed.soil.yield_strength")],
)  # fmt: skip
def test_a_bed_file_of_another_bin_particles_or_soil_is_refused(tmp_path, made, field):
    path = fake_bed(tmp_path / "bed.h5", **made)
    error = refused(check_scenario, scenario(), bed_file=path)
    assert error.field == field and "as in the bed file" in error.allowed


# ----------------------------------------------------------------------------- geometry
def test_particles_larger_than_the_bin_is_wide_are_refused():
    error = refused(check_scenario, scenario(bed={"particle_diameter": 0.5}))
    assert error.field == "bed.particle_diameter" and "across its width" in error.allowed


def test_particles_too_large_for_the_bed_depth_are_refused():
    error = refused(check_scenario, scenario(bed={"particle_diameter": 0.04}))
    assert error.field == "bed.particle_diameter" and "across its depth" in error.allowed


def test_a_fill_too_low_to_settle_above_the_surface_is_refused():
    error = refused(check_scenario, scenario(bed={"surcharge_fill_height": 0.2}))
    assert error.field == "bed.surcharge_fill_height" and "settle" in error.allowed


def test_a_built_shank_of_inconsistent_dimensions_is_refused_naming_the_dimension():
    bad = scenario(tool={"kind": "conventional", "shank_length": 0.05})
    assert refused(check_scenario, bad).field == "tool.shank_length"


def test_a_tool_wider_than_the_bin_is_refused():
    assert refused(check_scenario, scenario(tool={"scale": 12.0})).field == "bed.width"


def test_a_tool_outside_the_bin_is_refused(tmp_path):
    path = shank_box(tmp_path / "shank.stl", shift=(0.0, 0.19, 0.0))
    error = refused(check_scenario, mesh_tool(path))
    assert error.field == "tool.mesh_file" and "inside the bin" in error.allowed


def test_a_tool_starting_inside_the_bed_is_refused(tmp_path):
    path = shank_box(tmp_path / "shank.stl", shift=(0.1, 0.0, 0.0))  # front 0.1 m ahead
    assert refused(check_scenario, mesh_tool(path)).field == "run.start_clearance"


@pytest.mark.parametrize(
    ("depth", "words"),
    [(0.005, "below the surface"), (0.15, "above the bin floor"), (0.145, "above the bin floor")],
)
def test_a_tool_depth_at_the_surface_or_the_floor_is_refused(depth, words):
    error = refused(check_scenario, scenario(tool={"depth": depth}))
    assert error.field == "tool.depth" and words in error.allowed


def test_a_tool_that_does_not_reach_above_the_surface_is_refused():
    deep = scenario(bed={"depth": 0.5, "surcharge_fill_height": 1.3}, tool={"depth": 0.4})
    error = refused(check_scenario, deep)
    assert error.field == "tool.depth" and "above the surface" in error.allowed


@pytest.mark.parametrize(
    ("analysis", "field"),
    [({"zone_length": 1.2}, "analysis.zone_length"), ({"zone_start": -0.1}, "analysis.zone_start"),
     ({"zone_start": 0.8}, "analysis.zone_start"),
     ({"density_box": [0.2, 0.5, -0.3, 0.3, -0.1, 0.0]}, "analysis.density_box"),
     ({"density_box": [0.5, 0.2, -0.1, 0.1, -0.1, 0.0]}, "analysis.density_box")],
)  # fmt: skip
def test_an_analysis_zone_or_density_box_outside_the_bed_is_refused(analysis, field):
    assert refused(check_scenario, scenario(analysis=analysis)).field == field


@pytest.mark.parametrize(
    ("tables", "field"),
    [({"analysis": {"zone_length": 0.6}}, "analysis.zone_length"),
     ({"analysis": {"zone_start": 0.6}}, "analysis.zone_start"),
     ({"bed": {"length": 0.45}}, "bed.length")],
)  # fmt: skip
def test_a_travel_too_short_for_the_tool_to_cross_the_zone_is_refused(tables, field):
    error = refused(check_scenario, scenario(tool={"kind": "conventional"}, **tables))
    assert error.field == field and "0.2152 m from share tip to rear" in error.allowed


@pytest.mark.parametrize(
    ("analysis", "field"),
    [({"draft_end": 2.0}, "analysis.draft_end"), ({"draft_start": -0.5}, "analysis.draft_start"),
     ({"draft_start": 0.5, "draft_end": 0.4}, "analysis.draft_start")],
)  # fmt: skip
def test_a_draft_window_off_the_travel_is_refused(analysis, field):
    assert refused(check_scenario, scenario(analysis=analysis)).field == field


def test_a_missing_furrow_profile_is_refused(tmp_path):
    bad = scenario(analysis={"furrow_profile": str(tmp_path / "none.csv")})
    assert refused(check_scenario, bad).field == "analysis.furrow_profile"


# ----------------------------------------------------------------------------- numbers
@pytest.mark.parametrize(
    ("tables", "field"),
    [({"bed": {"length": math.inf}}, "bed.length"),
     ({"analysis": {"zone_start": math.nan}}, "analysis.zone_start"),
     ({"analysis": {"density_box": [0.2, 0.5, -0.1, 0.1, -math.inf, 0.0]}},
      "analysis.density_box"),
     ({"tool": {"speed": math.inf}}, "tool.speed")],
)  # fmt: skip
def test_non_finite_numbers_are_refused(tables, field):
    error = refused(check_scenario, scenario(**tables))
    assert error.field == field and "finite" in error.allowed


def test_a_time_step_above_the_stable_limit_is_refused():
    error = refused(check_scenario, scenario(run={"dt": 1e-3}))
    assert error.field == "run.dt" and "stable limit" in error.allowed


def test_a_tool_too_fast_for_the_time_step_is_refused():
    error = refused(check_scenario, scenario(tool={"speed": 50.0}))
    assert error.field == "tool.speed" and "per time step" in error.allowed


# ----------------------------------------------------------------------------- resources
def test_a_bed_beyond_the_machines_memory_is_refused_with_the_estimate():
    error = refused(check_scenario, scenario(bed={"particle_diameter": 0.0004}))
    assert error.field == "bed.particle_diameter" and "memory" in error.allowed
    assert "GiB" in error.allowed and "benchmarks/RESULTS.md" in error.allowed


def test_a_reused_bed_beyond_the_memory_names_the_bed_file(tmp_path):
    error = refused(check_scenario, scenario(), bed_file=fake_bed(tmp_path / "bed.h5"),
                    memory_limit=1e8)  # fmt: skip
    assert error.field == "--bed"


def test_workers_beyond_the_memory_are_refused():
    config = CalibrationConfig()
    one = check_calibration(config, workers=1).peak_memory_bytes
    error = refused(check_calibration, config, workers=4, memory_limit=2.5 * one)
    assert error.field == "--workers" and error.allowed.startswith("at most 2")


def test_a_cuda_run_where_cuda_cannot_run_is_refused_naming_run_backend(monkeypatch):
    from soilbin.engine.cuda import runtime

    monkeypatch.setattr(runtime, "cuda_status", lambda: (False, "no CUDA GPU or driver found"))
    error = refused(check_scenario, scenario(run={"backend": "cuda"}))
    assert error.field == "run.backend" and "no CUDA GPU" in error.allowed


# ----------------------------------------------------------------------------- other jobs
def test_a_comparison_checks_every_tool():
    e = check_comparison(scenario(), {"a": {"kind": "bioinspired"}, "b": {"kind": "conventional"}})
    assert e.particle_steps > check_scenario(scenario()).particle_steps
    error = refused(check_comparison, scenario(analysis={"zone_length": 0.55}),
                    {"a": {"kind": "bioinspired"}, "b": {"kind": "conventional"}})  # fmt: skip
    assert error.field == "analysis.zone_length"


def test_bed_prepare_checks_the_bed_alone():
    assert check_bed(scenario().bed).particles_filled == 51287
    assert refused(check_bed, BedConfig(length=0.03)).field == "bed.particle_diameter"


@pytest.mark.parametrize(
    ("test", "field"),
    [({"central_radius": 0.06}, "test.central_radius"),
     ({"rest_min_time": 4.0}, "test.rest_min_time"),
     ({"pipe_height": math.inf}, "test.pipe_height")],
)  # fmt: skip
def test_a_bad_repose_test_is_refused(test, field):
    assert refused(check_repose, parse_model(ReposeScenario, {"test": test})).field == field


def test_a_repose_test_passes_with_an_estimate():
    assert check_repose(ReposeScenario(), threads=1).particles_filled > 1000


@pytest.mark.parametrize(
    ("test", "field"),
    [({"depth": 0.03}, "test.particle_diameter"),
     ({"protocol": "surcharge", "surcharge_fill_height": 0.3}, "test.surcharge_fill_height")],
)  # fmt: skip
def test_a_bad_packing_test_is_refused_under_its_own_names(test, field):
    error = refused(check_packing, parse_model(PackingScenario, {"test": test}))
    assert error.field == field and "bed." not in error.allowed


def test_a_calibration_checks_its_virtual_tests_under_their_keys():
    data = {"packing": {"test": {"depth": 0.03}}}
    error = refused(check_calibration, parse_model(CalibrationConfig, data), workers=1)
    assert error.field == "packing.test.particle_diameter"
    data = {"repose": {"test": {"rest_min_time": 4.0}}}
    error = refused(check_calibration, parse_model(CalibrationConfig, data), workers=1)
    assert error.field == "repose.test.rest_min_time"


def test_a_study_is_checked_combination_by_combination_before_its_first_run():
    study = expand_study({"base": DEMO, "axes": {"tool.depth": [0.06, 0.12, 0.145],
                                                 "seeds": [1, 2]}})  # fmt: skip
    error = refused(check_study, study, workers=2)
    assert error.field == "tool.depth" and error.value == 0.145
    assert error.allowed.endswith("(study run depth=0.145_seed=1)")
    fine = expand_study({"base": DEMO, "axes": {"tool.depth": [0.06, 0.12], "seeds": [1, 2]}})
    assert check_study(fine, workers=2).processes == 2


def test_a_study_of_other_functions_is_left_to_them():
    study = expand_study({"base": {"x": 1}, "axes": {"x": [1, 2]}, "runner": "m:run",
                          "bed_preparer": "m:bed"})  # fmt: skip
    assert check_study(study) is None


def test_a_study_beyond_the_memory_is_refused_per_worker():
    study = expand_study({"base": DEMO, "axes": {"tool.depth": [0.06, 0.12]}})
    one = check_study(study, workers=1).peak_memory_bytes
    error = refused(check_study, study, workers=2, memory_limit=1.5 * one)
    assert error.field == "--workers"


# ----------------------------------------------------------------------------- outputs
def test_an_existing_output_is_refused_without_overwrite(tmp_path):
    (tmp_path / "run").mkdir()
    assert refused(check_output, tmp_path / "run", overwrite=False).field == "--out"
    check_output(tmp_path / "run", overwrite=True)


def test_an_output_below_a_file_is_refused(tmp_path):
    (tmp_path / "file").write_text("x")
    error = refused(check_output, tmp_path / "file" / "run")
    assert "is a file" in error.allowed
    assert "a folder path" in refused(check_output, tmp_path / "file").allowed
    assert "a file path" in refused(check_output, tmp_path, kind="file").allowed


def test_a_file_output_in_a_missing_folder_is_refused_where_the_job_does_not_create_it(tmp_path):
    error = refused(check_output, tmp_path / "no" / "bed.h5", kind="file", field="--save-bed",
                    parents=False)  # fmt: skip
    assert error.field == "--save-bed" and "does not exist" in error.allowed
    check_output(tmp_path / "bed.h5", kind="file", parents=False)


# ----------------------------------------------------------------------------- the examples
def test_every_example_passes_its_checks():
    from pathlib import Path

    from soilbin.calibration.calibrate import load_calibration_config
    from soilbin.config import load_model_file, load_scenario
    from soilbin.studies.spec import load_study

    examples = Path(__file__).parents[1] / "examples"
    for path in examples.glob("*.toml"):
        check_scenario(load_scenario(path))
    for path in (examples / "studies").glob("*.toml"):
        assert check_study(load_study(path), workers=2) is not None
    for name in ("ci_small", "paper"):
        check_calibration(load_calibration_config(examples / "calibration" / f"{name}.toml"), 2)
    for name in ("repose_ci", "repose_paper"):
        check_repose(load_model_file(ReposeScenario, examples / "calibration" / f"{name}.toml"))
    for name in ("packing_ci", "packing_paper"):
        check_packing(load_model_file(PackingScenario, examples / "calibration" / f"{name}.toml"))
