"""Tool comparison on one bed, its report, and the ``soilbin run`` command."""

import numpy as np
import pytest

from soilbin.benchmark import tiled_bed
from soilbin.cli import main
from soilbin.config import dump_toml, parse_scenario
from soilbin.engine import Particles
from soilbin.errors import InputError
from soilbin.experiments.comparison import compare_tools
from soilbin.report.comparison import write_comparison_report

SMALL = {
    "bed": {"length": 0.36, "width": 0.16, "depth": 0.08, "particle_diameter": 0.016,
            "protocol": "direct", "settle_max_time": 0.6, "relax_time": 0.05, "seed": 3},
    "tool": {"depth": 0.06},
    "run": {"threads": 1, "paraview": False, "start_clearance": 0.02},
    "analysis": {"zone_length": 0.1},
}  # fmt: skip
TOOLS = {"bioinspired": {"kind": "bioinspired"}, "conventional": {"kind": "conventional"}}


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    scenario = parse_scenario(SMALL)
    return out, scenario, compare_tools(scenario, TOOLS, out, baseline="conventional",
                                        progress=False)  # fmt: skip


def test_both_tools_ran_on_one_bed_and_the_table_states_its_baseline(comparison):
    out, _, result = comparison
    assert (out / "bed.h5").is_file()
    assert set(result.metrics) == set(TOOLS)
    table = result.table()
    column = "bioinspired vs conventional (%)"
    draft = table.set_index("parameter").loc["Draft force"]
    expected = 100 * (draft["bioinspired"] - draft["conventional"]) / draft["conventional"]
    assert draft[column] == pytest.approx(expected)
    # the same bed: identical density before tillage in both runs
    before = [m["bulk_density_before"] for m in result.metrics.values()]
    assert before[0] == before[1]


def test_comparison_resumes_without_rerunning_finished_tools(comparison):
    out, scenario, result = comparison
    stamp = (out / "conventional" / "metrics.json").stat().st_mtime_ns
    again = compare_tools(scenario, TOOLS, out, baseline="conventional", progress=False)
    assert (out / "conventional" / "metrics.json").stat().st_mtime_ns == stamp
    assert again.metrics == result.metrics


def test_comparison_report_is_one_self_contained_file(comparison):
    out, scenario, result = comparison
    path = write_comparison_report(result, scenario, out / "report.html", "test comparison")
    html = path.read_text()
    assert html.count("data:image/png;base64") == 10  # five figures of each tool
    for tool in TOOLS:
        assert f"<figcaption>{tool}: Failure zone" in html
    assert "relative differences against the conventional shank" in html
    assert "http://" not in html and "https://" not in html


def test_run_command_reuses_a_bed_and_prints_the_metrics(comparison, tmp_path, capsys):
    out, scenario, _ = comparison
    path = tmp_path / "scenario.toml"
    path.write_text(dump_toml(scenario.model_dump()))
    with pytest.raises(SystemExit) as caught:
        main(["run", str(path), "--out", str(tmp_path / "run"), "--bed", str(out / "bed.h5"),
              "--quiet", "--set", "analysis.zone_start=0.02"])  # fmt: skip
    assert caught.value.code in (0, None)
    assert "draft_force" in capsys.readouterr().out
    assert (tmp_path / "run" / "metrics.json").is_file()


def test_run_command_refuses_a_bad_scenario_in_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[tool]\ndepth = -1\n")
    with pytest.raises(SystemExit) as caught:
        main(["run", str(path), "--out", str(tmp_path / "x")])
    assert caught.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: tool.depth = -1 is not allowed: must be greater than 0"]
    assert not (tmp_path / "x").exists()


def test_benchmark_bed_is_tiled_to_the_requested_count():
    g = np.arange(5) * 0.02 + 0.01
    x = np.stack(np.meshgrid(g, g - 0.05, -g, indexing="ij"), -1).reshape(-1, 3)
    tile = Particles.from_spheres(x, 0.004, 2000.0)
    bed, (length, width) = tiled_bed(1000, tile)
    assert len(bed) == 1000
    assert len(np.unique(bed.ids)) == 1000
    assert width == pytest.approx(0.2) and 0.3 < length <= 0.4


def test_scenario_chooses_the_rolling_model_and_refuses_an_unknown_one():
    from soilbin.errors import InputError

    soil = parse_scenario({"bed": {"soil": {"rolling_model": "C"}}}).bed.soil
    assert soil.contact_options().rolling_spring
    with pytest.raises(InputError, match=r"bed\.soil\.rolling_model"):
        parse_scenario({"bed": {"soil": {"rolling_model": "B"}}})


def test_a_tool_the_tool_table_refuses_is_named_before_any_bed_is_made(tmp_path):
    scenario = parse_scenario({"bed": {"depth": 0.05}, "tool": {"depth": 0.03}})
    tools = {"conventional": {"kind": "conventional"}, "plate": {"kind": "mesh"}}
    with pytest.raises(InputError) as caught:
        compare_tools(scenario, tools, tmp_path / "cmp", baseline="conventional", progress=False)
    assert caught.value.field == "tools.plate.mesh_file"
    assert not (tmp_path / "cmp").exists()
