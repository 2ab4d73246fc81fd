import json

import numpy as np
import pytest
from typer.testing import CliRunner

from soilbin.analysis.pile import find_connected_pile, measure_pile
from soilbin.cli import app, main
from soilbin.config import (
    ReposeScenario,
    ReposeTestConfig,
    SoilConfig,
    load_model_file,
    parse_model,
)
from soilbin.errors import InputError
from soilbin.experiments.repose import run_lifting_cylinder

CI_SCENARIO = "examples/calibration/repose_ci.toml"


def lattice_pile(surface, spacing=0.002, extent=0.05):
    """Spheres of diameter *spacing* on a cubic lattice under the surface z = surface(r)."""
    g = np.arange(-extent, extent, spacing) + 0.5 * spacing
    x, y, z = (a.ravel() for a in np.meshgrid(g, g, np.arange(0.5, 40) * spacing))
    keep = z + 0.5 * spacing <= surface(np.hypot(x, y))
    return np.c_[x, y, z][keep], np.full(int(keep.sum()), 0.5 * spacing)


def test_cone_gives_its_height_and_angle():
    positions, radii = lattice_pile(lambda r: 0.04 - np.tan(np.radians(35.0)) * r)
    m = measure_pile(positions, radii, cap_radius=0.05, central_radius=0.002)
    assert m.cone_formed
    assert m.angle_of_repose_deg == pytest.approx(35.0, abs=2.0)
    assert m.pile_height == pytest.approx(0.04, abs=0.003)


def test_dome_reports_no_angle():
    positions, radii = lattice_pile(lambda r: np.sqrt(np.clip(0.05**2 - r**2, 0, None)) - 0.01)
    m = measure_pile(positions, radii, cap_radius=0.05, central_radius=0.004)
    assert not m.cone_formed and m.angle_of_repose_deg is None
    assert m.pile_height == pytest.approx(0.04, abs=0.0025)


def test_stray_and_perched_particles_do_not_move_the_height():
    positions, radii = lattice_pile(lambda r: 0.03 - 0.5 * r)
    base = measure_pile(positions, radii, central_radius=0.006).pile_height
    floating = np.array([[0.0, 0.0, 0.09]])  # in the air above the crest
    crest = np.hypot(positions[:, 0] - 0.001, positions[:, 1] - 0.001) < 1e-9
    perched = np.array([[0.001, 0.001, positions[crest, 2].max() + 2 * radii[0]]])  # on top
    more = np.r_[positions, floating, perched]
    m = measure_pile(more, np.full(len(more), radii[0]), central_radius=0.006)
    assert m.pile_height == pytest.approx(base, abs=1e-9)
    assert m.stray_particles == 1
    mask = find_connected_pile(more, np.full(len(more), radii[0]), 0.0, 0.05)
    assert not mask[-2] and mask[-1]


def test_no_particle_on_the_floor_is_refused():
    with pytest.raises(InputError, match="particles"):
        measure_pile(np.array([[0.0, 0.0, 0.5]]), np.array([0.004]))


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"test": {"cap_inner_diameter": 0.08}}, "test.cap_inner_diameter"),
        ({"test": {"fill_height": 0.3}}, "test.fill_height"),
        ({"test": {"particle_diameter": 0.04}}, "test.particle_diameter"),
        ({"test": {"lift_speed": 0}}, "test.lift_speed"),
        ({"test": {"lift_rate": 0.1}}, "test.lift_rate"),
        ({"soil": {"restitution": 2}}, "soil.restitution"),
    ],
)
def test_bad_scenario_values_name_their_field(data, field):
    with pytest.raises(InputError) as info:
        parse_model(ReposeScenario, data)
    assert info.value.field == field


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("repose") / "run"
    result = CliRunner().invoke(app, ["repose", CI_SCENARIO, "--out", str(out), "--threads", "1"])
    assert result.exit_code == 0, result.output
    assert "pile height" in result.stdout
    return out


def test_cli_writes_a_complete_run_folder(cli_run):
    metrics = json.loads((cli_run / "metrics.json").read_text())
    values = metrics.get("metrics", metrics)
    test = load_model_file(ReposeScenario, CI_SCENARIO).test
    assert 0.0 < values["pile_height"] < test.fill_height + test.particle_diameter
    assert values["at_rest"] is True
    assert (cli_run / "figures" / "pile.png").stat().st_size > 1000
    assert (cli_run / "scenario.toml").read_text() == open(CI_SCENARIO).read()
    pile = json.loads((cli_run / "pile.json").read_text())
    assert pile["pile"]["pile_particles"] + pile["pile"]["stray_particles"] == pile["particles"]


def test_less_rolling_friction_gives_a_lower_pile(cli_run):
    values = json.loads((cli_run / "metrics.json").read_text())
    values = values.get("metrics", values)
    test = load_model_file(ReposeScenario, CI_SCENARIO).test
    _, slippery = run_lifting_cylinder(
        test, SoilConfig(rolling_friction=0.02, cohesion_energy_density=0.0), 1, False
    )
    assert slippery.pile.pile_height < values["pile_height"] - 0.3 * test.particle_diameter


def test_cli_refuses_a_bad_scenario(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[test]\ncap_depth = -1\n")
    with pytest.raises(SystemExit) as info:
        main(["repose", str(bad), "--out", str(tmp_path / "run")])
    assert info.value.code == 2
    assert "test.cap_depth" in capsys.readouterr().err


def test_default_config_is_the_papers():
    test = ReposeTestConfig()
    assert (test.pipe_inner_diameter, test.pipe_height, test.fill_height) == (0.09, 0.25, 0.15)
    assert (test.lift_speed, test.cap_inner_diameter, test.cap_depth) == (0.0367, 0.1, 0.028)
