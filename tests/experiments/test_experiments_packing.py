import json

import pytest
from typer.testing import CliRunner

from soilbin.cli import app, main
from soilbin.config import (
    PackingScenario,
    PackingTestConfig,
    SoilConfig,
    load_model_file,
    parse_model,
)
from soilbin.errors import InputError
from soilbin.experiments.packing import run_packing_test

CI_SCENARIO = "examples/calibration/packing_ci.toml"


@pytest.fixture(scope="module")
def soft_run(tmp_path_factory):
    """The CI scenario at the paper's lowest yield strength, through the CLI."""
    folder = tmp_path_factory.mktemp("packing")
    scenario = folder / "soft.toml"
    scenario.write_text(
        open(CI_SCENARIO).read().replace("[test]", "[soil]\nyield_strength = 30000.0\n\n[test]")
    )
    out = folder / "run"
    result = CliRunner().invoke(
        app, ["packing", str(scenario), "--out", str(out), "--threads", "1"]
    )
    assert result.exit_code == 0, result.output
    assert "bulk density" in result.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    return out, metrics.get("metrics", metrics)


def test_cli_run_folder_reports_density_beside_the_packing_measures(soft_run):
    out, values = soft_run
    assert 0.5 < values["solid_fraction"] < 0.8
    assert values["bulk_density"] == pytest.approx(2000.0 * values["solid_fraction"])
    assert values["coordination_number"] > 3.5
    assert values["mean_overlap_ratio"] > 0.05
    assert values["settled"] is True
    document = json.loads((out / "packing.json").read_text())
    assert [s["stage"] for s in document["stages"]][:3] == ["settle", "surcharge", "trim"]


def test_density_falls_with_yield_strength(soft_run):
    _, soft = soft_run
    test = load_model_file(PackingScenario, CI_SCENARIO).test
    hard = run_packing_test(test, SoilConfig(yield_strength=60000.0), threads=1, progress=False)
    # Table 1: 30 -> 60 kPa lowers the density by ~15 %; the plastic overlap shows why
    assert hard.bulk_density < 0.93 * soft["bulk_density"]
    assert hard.mean_overlap_ratio < soft["mean_overlap_ratio"]


def test_bed_config_carries_the_container_and_protocol():
    test = PackingTestConfig(protocol="surcharge", surcharge_stress=4000.0, seed=7)
    bed = test.bed_config()
    assert (bed.length, bed.width, bed.depth) == (0.2, 0.2, 0.25)
    assert (bed.protocol, bed.surcharge_stress, bed.seed) == ("surcharge", 4000.0, 7)


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"test": {"container_length": 0.05}}, "test.container_length"),
        ({"test": {"container_width": 0.05}}, "test.container_width"),
        ({"test": {"protocol": "poured"}}, "test.protocol"),
        ({"test": {"fill_height": 0.1}}, "test.fill_height"),
        ({"soil": {"yield_strength": -1}}, "soil.yield_strength"),
    ],
)
def test_bad_scenario_values_name_their_field(data, field):
    with pytest.raises(InputError) as info:
        parse_model(PackingScenario, data)
    assert info.value.field == field


def test_cli_refuses_a_missing_scenario(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["packing", str(tmp_path / "none.toml"), "--out", str(tmp_path / "run")])
    assert info.value.code == 2
    assert "scenario" in capsys.readouterr().err


def test_walls_with_the_soil_tool_contact_hold_a_tall_fill_up_and_frictionless_ones_do_not():
    # a fill three times the container's width: Janssen's depth D / (4 μ_w K) ≈ 0.15 m
    results = {}
    for walls in ("tool", "frictionless"):
        test = PackingTestConfig(container_length=0.17, container_width=0.17, depth=0.08,
                                 particle_diameter=0.014, fill_height=0.5, settle_max_time=1.0,
                                 relax_time=0.05, wall_contact=walls)  # fmt: skip
        results[walls] = run_packing_test(test, SoilConfig(), threads=1, progress=False)
    assert results["tool"].particles_filled == results["frictionless"].particles_filled
    assert results["frictionless"].bulk_density > 1.05 * results["tool"].bulk_density
