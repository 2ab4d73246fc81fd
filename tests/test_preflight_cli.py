"""Every command that starts long work refuses a bad input in one line, with exit status 2, no
traceback and nothing written (no DEM work is started here)."""

import pytest
import trimesh

from soilbin.cli import main
from soilbin.config import dump_toml

SCENARIO = {
    "bed": {"length": 1.0, "width": 0.4, "depth": 0.15, "particle_diameter": 0.012,
            "protocol": "surcharge", "surcharge_fill_height": 0.42},
    "tool": {"depth": 0.12},
    "run": {"start_clearance": 0.03},
    "analysis": {"zone_length": 0.3},
}  # fmt: skip


def files(folder) -> set:
    return {p.relative_to(folder) for p in folder.rglob("*")}


def refused(folder, capsys, *args) -> str:
    """Run the command; assert exit 2, one stderr line, no traceback, nothing new in *folder*."""
    before = files(folder)
    with pytest.raises(SystemExit) as caught:
        main([str(a) for a in args])
    assert caught.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert files(folder) == before
    return lines[0]


def write_scenario(folder, **tables):
    data = {k: dict(v) for k, v in SCENARIO.items()}
    for table, values in tables.items():
        data.setdefault(table, {}).update(values)
    path = folder / "scenario.toml"
    path.write_text(dump_toml(data))
    return path


def test_run_refuses_an_open_mesh_before_preparing_the_bed(tmp_path, capsys):
    box = trimesh.creation.box((0.2, 0.03, 0.35))
    box.apply_translation((-0.1, 0.0, 0.175))
    trimesh.Trimesh(box.vertices, box.faces[:-2], process=False).export(tmp_path / "tool.stl")
    path = write_scenario(tmp_path, tool={"kind": "mesh", "mesh_file": str(tmp_path / "tool.stl")})
    line = refused(tmp_path, capsys, "run", path, "--out", tmp_path / "out")
    assert line.startswith("error: tool.mesh_file = ") and "watertight" in line


def test_run_refuses_particles_larger_than_the_bin_is_wide(tmp_path, capsys):
    path = write_scenario(tmp_path, bed={"particle_diameter": 0.5})
    line = refused(tmp_path, capsys, "run", path, "--out", tmp_path / "out")
    assert line.startswith("error: bed.particle_diameter = 0.5 is not allowed")


def test_run_refuses_a_bed_file_of_another_bin(tmp_path, capsys):
    import numpy as np

    from soilbin.config import BedConfig
    from soilbin.experiments.bed import Bed

    config = BedConfig(**{**SCENARIO["bed"], "width": 0.5}).model_dump(mode="json")
    state = {"radius": np.full(2, 0.006), "nbr": np.zeros(0, np.int64)}
    Bed(state, {"dt": 7e-5}, {"particles_kept": 2}, config).save(tmp_path / "bed.h5")
    path = write_scenario(tmp_path)
    line = refused(tmp_path, capsys, "run", path, "--out", tmp_path / "out", "--bed",
                   tmp_path / "bed.h5")  # fmt: skip
    assert line.startswith("error: bed.width = 0.4 is not allowed: must be 0.5 as in the bed")


def test_run_refuses_a_save_bed_path_in_a_missing_folder(tmp_path, capsys):
    path = write_scenario(tmp_path)
    line = refused(tmp_path, capsys, "run", path, "--out", tmp_path / "out", "--save-bed",
                   tmp_path / "no" / "bed.h5")  # fmt: skip
    assert line.startswith("error: --save-bed = ")


def test_run_refuses_an_existing_run_folder_before_any_work(tmp_path, capsys):
    (tmp_path / "out").mkdir()
    path = write_scenario(tmp_path)
    assert "--overwrite" in refused(tmp_path, capsys, "run", path, "--out", tmp_path / "out")


def test_bed_prepare_refuses_a_fill_too_low_without_a_preparation_folder(tmp_path, capsys):
    path = write_scenario(tmp_path, bed={"surcharge_fill_height": 0.2})
    line = refused(tmp_path, capsys, "bed", "prepare", path, "--out", tmp_path / "bed.h5")
    assert line.startswith("error: bed.surcharge_fill_height = 0.2 is not allowed")


def test_demo_refuses_an_output_below_a_file(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    line = refused(tmp_path, capsys, "demo", "--out", tmp_path / "file" / "demo")
    assert line.startswith("error: --out = ")


def test_study_refuses_a_bad_combination_before_its_first_run(tmp_path, capsys):
    study = tmp_path / "study.toml"
    study.write_text(dump_toml({"base": SCENARIO}) + '[axes]\n"tool.depth" = [0.06, 0.145]\n')
    line = refused(tmp_path, capsys, "study", study, "--out", tmp_path / "out", "--scheduler",
                   "synchronous")  # fmt: skip
    assert line.startswith("error: tool.depth = 0.145 is not allowed")
    assert line.endswith("(study run depth=0.145)")


def test_calibrate_refuses_a_packing_test_of_too_few_particles(tmp_path, capsys):
    config = tmp_path / "calibration.toml"
    config.write_text("[packing.test]\ndepth = 0.03\n")
    line = refused(tmp_path, capsys, "calibrate", config, "--out", tmp_path / "out")
    assert line.startswith("error: packing.test.particle_diameter = 0.008 is not allowed")


def test_repose_refuses_a_rest_that_ends_before_it_may_start(tmp_path, capsys):
    scenario = tmp_path / "repose.toml"
    scenario.write_text("[test]\nrest_min_time = 4.0\nrest_max_time = 3.0\n")
    line = refused(tmp_path, capsys, "repose", scenario, "--out", tmp_path / "out")
    assert line.startswith("error: test.rest_min_time = 4.0 is not allowed")


def test_packing_refuses_a_container_too_shallow_for_its_particles(tmp_path, capsys):
    scenario = tmp_path / "packing.toml"
    scenario.write_text("[test]\ndepth = 0.03\n")
    line = refused(tmp_path, capsys, "packing", scenario, "--out", tmp_path / "out")
    assert line.startswith("error: test.particle_diameter = 0.008 is not allowed")


@pytest.mark.parametrize(
    "command, setting, message",
    [
        ("repose", "test.lift_speed=-1", "error: test.lift_speed = -1 is not allowed"),
        ("packing", "test.depth=0.03", "error: test.particle_diameter = 0.008 is not allowed"),
        ("calibrate", "packing.test.depth=0.03",
         "error: packing.test.particle_diameter = 0.008 is not allowed"),
        ("packing", "soil.static_friction=-0.1", "error: soil.static_friction = -0.1"),
    ],
)  # fmt: skip
def test_the_virtual_tests_and_calibrate_take_set_overrides_and_validate_them(
    tmp_path, capsys, command, setting, message
):
    scenario = tmp_path / "input.toml"
    scenario.write_text("")
    line = refused(tmp_path, capsys, command, scenario, "--out", tmp_path / "out", "--set",
                   setting)  # fmt: skip
    assert line.startswith(message)
