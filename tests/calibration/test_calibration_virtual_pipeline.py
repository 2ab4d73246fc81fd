import json
import sqlite3

import pandas as pd
import pytest
from typer.testing import CliRunner

from soilbin.calibration import virtual_tests
from soilbin.calibration.calibrate import CalibrationConfig, calibrate, load_calibration_config
from soilbin.calibration.virtual_tests import run_virtual_tests, virtual_test
from soilbin.cli import app, main
from soilbin.config import PackingTestConfig, SoilConfig, parse_model
from soilbin.errors import InputError, SoilbinError
from soilbin.studies.spec import short_hash
from soilbin.studies.store import ResultsStore

TINY = """
name = "tiny"
max_iterations = 2

[repose]
target_pile_height = 0.03
low = 0.02
high = 0.6
max_evaluations = 2

[repose.test]
pipe_inner_diameter = 0.06
cap_inner_diameter = 0.07
fill_height = 0.04
particle_diameter = 0.014
lift_speed = 0.3
settle_max_time = 0.4
rest_min_time = 0.1
rest_max_time = 0.2

[packing]
target_bulk_density = 1150.0
center_points = 1

[packing.factors]
yield_strength = [30000.0, 60000.0]
restitution = [0.2, 0.6]

[packing.test]
container_length = 0.17
container_width = 0.17
depth = 0.07
particle_diameter = 0.014
protocol = "direct"
fill_solid_fraction = 0.36
settle_max_time = 0.4
relax_time = 0.0
"""


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    folder = tmp_path_factory.mktemp("calibrate")
    config = folder / "tiny.toml"
    config.write_text(TINY)
    out = folder / "out"
    result = CliRunner().invoke(
        app, ["calibrate", str(config), "--out", str(out), "--workers", "2"]
    )
    assert result.exit_code == 0, result.output
    return config, out, json.loads((out / "calibration.json").read_text())


def test_pipeline_writes_design_json_and_report(calibrated):
    _, out, _ = calibrated
    design = pd.read_csv(out / "design.csv")
    assert len(design) == 9  # 4 corners, 4 faces, 1 centre
    assert design["bulk_density"].between(800.0, 1800.0).all()
    assert {"solid_fraction", "coordination_number", "mean_overlap_ratio"} <= set(design)
    document = json.loads((out / "calibration.json").read_text())
    # the design, two pile heights per search, confirmations, pile checks: all recorded
    steps = [step["step"] for step in document["path"]]
    assert steps[:3] == ["pile search", "density", "density"][: len(steps[:3])]
    assert "pile check" in steps and document["runs"] >= 9 + 2 + 1
    assert len(document["virtual_tests"]) == document["runs"]
    targets = document["targets"]
    assert set(targets) == {"bulk_density", "pile_height"}
    density = targets["bulk_density"]
    assert density["target_met"] == (abs(density["value"] - 1150.0) <= 11.5)
    assert document["target_met"] == all(t["target_met"] for t in targets.values())
    surface = document["packing"]["surface"]
    assert surface["anova"][0]["term"] == "model"
    confirmation = document["packing"]["confirmation"]
    expected = 100 * (confirmation["bulk_density"] - 1150.0) / 1150.0
    assert confirmation["error_percent"] == pytest.approx(expected)
    optimum = document["packing"]["optimum"]["factors"]
    assert document["calibrated_soil"]["yield_strength"] == pytest.approx(optimum["yield_strength"])
    friction = document["friction"]
    assert [e["value"] for e in friction["evaluations"]][:2] == [0.02, 0.6]
    assert document["calibrated_soil"]["rolling_friction"] == friction["value"]
    import tomllib

    soil_file = tomllib.loads((out / "soil.toml").read_text())["bed"]["soil"]
    assert soil_file == pytest.approx(document["calibrated_soil"])
    html = (out / "report.html").read_text()
    assert "ANOVA" in html and "data:image/png;base64" in html and "confirmation" in html


def _without_wall_times(document):
    design = [{k: v for k, v in row.items() if k != "wall_time"}
              for row in document["packing"]["design"]]  # fmt: skip
    return {key: document[key] for key in ("friction", "targets", "path", "calibrated_soil")} | {
        "packing": {**document["packing"], "design": design}
    }


def test_an_interrupted_calibration_resumes_without_rerunning_finished_tests(
    calibrated, tmp_path, monkeypatch
):
    config, _, uninterrupted = calibrated
    run_virtual_test = virtual_tests.run_virtual_test
    ran = []

    def interrupted_in_the_fifth_test(scenario, bed_dir, run_dir):
        if len(ran) == 4:
            raise KeyboardInterrupt  # Ctrl-C in the middle of the design
        ran.append(short_hash(scenario))
        return run_virtual_test(scenario, bed_dir, run_dir)

    def recorded(scenario, bed_dir, run_dir):
        ran.append(short_hash(scenario))
        return run_virtual_test(scenario, bed_dir, run_dir)

    monkeypatch.setattr(virtual_tests, "run_virtual_test", interrupted_in_the_fifth_test)
    with pytest.raises(KeyboardInterrupt):
        calibrate(load_calibration_config(config), tmp_path, workers=1)
    finished, ran[:] = list(ran), []
    assert len(list((tmp_path / "tests" / "runs").glob(".*.partial"))) == 1
    monkeypatch.setattr(virtual_tests, "run_virtual_test", recorded)
    document = calibrate(load_calibration_config(config), tmp_path, workers=1)
    assert not set(finished) & set(ran)  # the four finished tests were read back
    assert document["runs"] == len(ran) == uninterrupted["runs"] - 4
    assert len(document["virtual_tests"]) == uninterrupted["runs"]
    # the same tests and numbers as the uninterrupted calibration on two Dask workers
    assert _without_wall_times(document) == _without_wall_times(uninterrupted)


def test_a_bin_density_ratio_sets_the_confirmation_against_the_target_in_the_bin(
    calibrated, tmp_path
):
    import shutil

    config, out, _ = calibrated
    shutil.copytree(out / "tests", tmp_path / "tests")
    base = load_calibration_config(config)
    in_container = calibrate(base, tmp_path, workers=1)
    # a bin that packs twice as dense as the test, and a target twice as high: the same tests
    doubled = load_calibration_config(
        config, ["packing.bin_density_ratio=2.0", "packing.target_bulk_density=2300.0"]
    )
    in_bin = calibrate(doubled, tmp_path, workers=1)
    assert in_bin["runs"] == 0
    assert in_bin["calibrated_soil"] == in_container["calibrated_soil"]
    confirmation = in_bin["packing"]["confirmation"]
    measured = in_container["packing"]["confirmation"]["bulk_density"]
    assert confirmation["bulk_density"] == pytest.approx(measured)
    assert confirmation["bin_bulk_density"] == pytest.approx(2.0 * measured)
    assert in_bin["targets"]["bulk_density"]["value"] == pytest.approx(2.0 * measured)
    assert in_bin["targets"]["bulk_density"]["tolerance"] == pytest.approx(23.0)
    assert confirmation["error_percent"] == pytest.approx(
        in_container["packing"]["confirmation"]["error_percent"]
    )


def test_second_run_resumes_without_rerunning(calibrated):
    config, out, _ = calibrated
    again = CliRunner().invoke(app, ["calibrate", str(config), "--out", str(out), "--workers", "1"])
    assert again.exit_code == 0, again.output
    assert "0 virtual tests run" in again.stdout  # every test read back from the folder
    with ResultsStore(out / "tests") as store:
        runs = store.runs_frame(current_only=False)
    point = runs[runs["name"] == "packing_001"].iloc[0]
    stored = json.loads(point["metrics"])
    stored["bulk_density"] += 100.0  # a re-run would overwrite this
    with sqlite3.connect(out / "tests" / "study.sqlite") as con:
        con.execute("update runs set metrics = ? where id = ?", (json.dumps(stored), point["id"]))
    result = CliRunner().invoke(
        app, ["calibrate", str(config), "--out", str(out), "--workers", "1"]
    )
    assert result.exit_code == 0, result.output
    design = pd.read_csv(out / "design.csv")
    assert design.loc[design["std_order"] == 1, "bulk_density"].item() == pytest.approx(
        stored["bulk_density"]
    )


def _seed_of(scenario, bed_dir, run_dir):
    return {"seed": scenario["test"]["seed"]}


def test_virtual_tests_run_once_and_again_when_their_parameters_change(tmp_path, monkeypatch):
    monkeypatch.setattr(virtual_tests, "run_virtual_test", _seed_of)
    tests = [virtual_test(f"packing_{k}", PackingTestConfig(seed=k), SoilConfig())
             for k in range(3)]  # fmt: skip
    results, ran = run_virtual_tests(tests, tmp_path)
    assert ran == 3 and results[2] == {"seed": 2}
    changed = [*tests[:2], virtual_test("packing_2", PackingTestConfig(seed=5), SoilConfig())]
    results, ran = run_virtual_tests(changed, tmp_path)
    assert ran == 1 and results == [{"seed": 0}, {"seed": 1}, {"seed": 5}]


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"packing": {"factors": {"yield_strength": [3e4, 6e4], "moisture": [0, 1]}}},
         "packing.factors"),
        ({"packing": {"factors": {"yield_strength": [6e4, 3e4], "restitution": [0.2, 0.6]}}},
         "packing.factors.yield_strength"),
        ({"packing": {"factors": {"yield_strength": [3e4, 6e4], "restitution": [0.2, 1.5]}}},
         "packing.factors.restitution"),
        ({"packing": {"factors": {"yield_strength": [3e4, 6e4]}}}, "packing.factors"),
        ({"repose": {"low": 0.5, "high": 0.1}}, "repose.low"),
        ({"repose": {"search": "sliding"}}, "repose.search"),
        ({"workers": 0}, "workers"),
    ],
)  # fmt: skip
def test_bad_config_names_the_field(data, field):
    with pytest.raises(InputError) as info:
        parse_model(CalibrationConfig, data)
    assert info.value.field == field


def test_example_configs_are_valid():
    small = load_calibration_config("examples/calibration/ci_small.toml")
    paper = load_calibration_config("examples/calibration/paper.toml")
    assert len(small.packing.factors) == 3 and paper.packing.center_points == 5
    assert paper.packing.target_bulk_density == 1516.0


def test_cli_refuses_bad_workers(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["calibrate", "examples/calibration/ci_small.toml", "--out", str(tmp_path),
              "--workers", "0"])  # fmt: skip
    assert info.value.code == 2
    assert "--workers" in capsys.readouterr().err


def _refused(scenario, bed_dir, run_dir):
    raise InputError("bed.fill_height", 0.9, "tall enough")


def test_a_refused_virtual_test_raises_input_error_in_the_parent(tmp_path, monkeypatch):
    monkeypatch.setattr(virtual_tests, "run_virtual_test", _refused)
    tests = [virtual_test(f"j{k}", PackingTestConfig(seed=k), SoilConfig()) for k in range(2)]
    with pytest.raises(InputError) as info:
        run_virtual_tests(tests, tmp_path)
    assert info.value.field == "bed.fill_height" and "(virtual test j" in str(info.value)
    run_id = short_hash(tests[0][1])
    assert not (tmp_path / "tests" / "runs" / run_id).exists()  # not done: it runs again


def _broken(scenario, bed_dir, run_dir):
    raise RuntimeError("the container leaked")


def test_a_failed_virtual_test_raises_naming_the_test_and_its_traceback(tmp_path, monkeypatch):
    monkeypatch.setattr(virtual_tests, "run_virtual_test", _broken)
    tests = [virtual_test("packing_001", PackingTestConfig(), SoilConfig())]
    with pytest.raises(SoilbinError, match="virtual test packing_001 failed: RuntimeError: the "
                       "container leaked") as info:  # fmt: skip
        run_virtual_tests(tests, tmp_path)
    run_id = short_hash(tests[0][1])
    assert f"{run_id}.failed" in str(info.value)
    assert "the container leaked" in (tmp_path / "tests" / "runs" / f"{run_id}.failed" /
                                      "error.txt").read_text()  # fmt: skip
