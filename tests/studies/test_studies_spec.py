from pathlib import Path

import pytest

from soilbin.errors import InputError
from soilbin.studies.spec import SEED_AXIS, expand_study, load_study, short_hash

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "studies"

BASE = {
    "tool": {"kind": "bioinspired", "rake_angle_deg": 35, "depth": 0.25, "speed": 1.34},
    "bed": {"seed": 1, "length": 0.5, "width": 0.3, "depth": 0.25, "particle_diameter": 0.025},
}


def study_of(axes, **fields):
    return expand_study({"base": BASE, "axes": axes, **fields})


def test_full_factorial_expansion_counts_and_substitutes_values():
    study = study_of(
        {
            "tool.kind": ["bioinspired", "conventional"],
            "tool.rake_angle_deg": [15, 25, 35, 45],
            "tool.depth": [0.05, 0.1, 0.15, 0.2, 0.25],
            "seeds": [1, 2, 3],
        }
    )
    assert len(study.runs) == 2 * 4 * 5 * 3
    assert len({run.id for run in study.runs}) == len(study.runs)
    assert len(study.beds) == 3
    run = study.runs[-1]
    assert run.parameters == {
        "tool.kind": "conventional",
        "tool.rake_angle_deg": 45,
        "tool.depth": 0.25,
        SEED_AXIS: 3,
    }
    assert run.scenario["tool"]["rake_angle_deg"] == 45
    assert run.scenario["bed"]["seed"] == 3
    assert run.scenario["tool"]["speed"] == 1.34
    assert run.name == "kind=conventional_rake_angle_deg=45_depth=0.25_seed=3"
    assert study.setting_axes == ["tool.kind", "tool.rake_angle_deg", "tool.depth"]
    # the base is not modified by the expansion
    assert BASE["tool"]["rake_angle_deg"] == 35


def test_zip_mode_pairs_settings_and_crosses_seeds():
    study = study_of(
        {"tool.rake_angle_deg": [15, 45], "tool.depth": [0.1, 0.2], "seeds": [1, 2]}, mode="zip"
    )
    pairs = [(r.parameters["tool.rake_angle_deg"], r.parameters["tool.depth"]) for r in study.runs]
    assert pairs == [(15, 0.1), (15, 0.1), (45, 0.2), (45, 0.2)]


def test_run_ids_are_stable_hashes_of_the_scenario():
    first = study_of({"tool.depth": [0.1, 0.2], "seeds": [1]})
    reordered_base = {"bed": dict(reversed(BASE["bed"].items())), "tool": BASE["tool"]}
    second = expand_study(
        {"base": reordered_base, "axes": {"seeds": [1], "tool.depth": [0.1, 0.2]}}
    )
    assert sorted(r.id for r in first.runs) == sorted(r.id for r in second.runs)
    assert first.runs[0].id == short_hash(first.runs[0].scenario)
    # pinned: a change of the hashing would orphan every finished run of existing studies
    assert (
        short_hash({"tool": {"depth": 0.1}, "bed": {"seed": 1}}) == "6600c2df5fed"
    )  # sha256 of {"bed":{"seed":1},"tool":{"depth":0.1}}


def test_runs_with_identical_bed_tables_share_a_bed():
    study = study_of({"tool.kind": ["bioinspired", "conventional"], "seeds": [1, 2, 3]})
    assert len(study.beds) == 3
    by_seed = {}
    for run in study.runs:
        by_seed.setdefault(run.parameters[SEED_AXIS], set()).add(run.bed_id)
    assert all(len(ids) == 1 for ids in by_seed.values())
    assert {study.beds[i].parameters["seed"] for ids in by_seed.values() for i in ids} == {1, 2, 3}
    # a bed axis other than the seed also splits the beds
    wider = study_of({"bed.width": [0.3, 0.4], "seeds": [1, 2]})
    assert len(wider.beds) == 4


def test_base_scenario_file_is_read_relative_to_the_study(tmp_path):
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "demo.toml").write_text('[tool]\nkind = "bioinspired"\ndepth = 0.2\n')
    (tmp_path / "study.toml").write_text(
        'base = "scenarios/demo.toml"\n[axes]\n"tool.depth" = [0.1, 0.2]\nseeds = [4]\n'
    )
    study = load_study(tmp_path / "study.toml")
    assert study.name == "study"
    assert [r.scenario["bed"]["seed"] for r in study.runs] == [4, 4]
    assert [r.scenario["tool"]["depth"] for r in study.runs] == [0.1, 0.2]


@pytest.mark.parametrize(
    ("stem", "demo_counts", "paper_counts", "axis", "demo", "paper"),
    [
        ("compare_shanks", (6, 3), (2, 1), "tool.kind", ["bioinspired", "conventional"],
         ["bioinspired", "conventional"]),
        ("rake_sweep", (12, 3), (12, 3), "tool.rake_angle_deg", [15, 25, 35, 45],
         [15, 25, 35, 45]),
        ("depth_sweep", (15, 3), (15, 3), "tool.depth", [0.03, 0.06, 0.09, 0.12, 0.135],
         [0.05, 0.1, 0.15, 0.2, 0.24]),
    ],
)  # fmt: skip
def test_example_studies_expand_at_demo_and_paper_size(
    stem, demo_counts, paper_counts, axis, demo, paper
):
    """(runs, beds) at demo size and at paper size (the paper-size comparison shares one bed
    between its two tools); the demo-size studies use the demo's bin."""
    from soilbin.config import load_scenario, parse_scenario

    demo_bed = load_scenario(EXAMPLES.parent / "demo.toml").bed
    for suffix, length, diameter, values, counts in (
        ("", demo_bed.length, demo_bed.particle_diameter, demo, demo_counts),
        ("_paper", 2.0, 0.008, paper, paper_counts),
    ):
        study = load_study(EXAMPLES / f"{stem}{suffix}.toml")
        assert (len(study.runs), len(study.beds)) == counts
        assert study.axes[axis] == values
        bed = study.runs[0].scenario["bed"]
        assert (bed["length"], bed["particle_diameter"]) == (length, diameter)
        assert study.runs[0].scenario["tool"]["speed"] == 1.34
        assert study.baseline
        for run in study.runs:  # every run is a valid soil-bin scenario
            parse_scenario(run.scenario)


def test_the_calibrated_paper_study_runs_on_the_soil_file_calibrate_wrote():
    from soilbin.config import read_toml

    study = load_study(EXAMPLES / "compare_shanks_paper_calibrated.toml")
    (bed,) = study.beds.values()
    soil = bed.parameters["soil"]
    assert soil["cohesion_version"] == "V2-elastic"  # what paper.toml calibrates with
    written = read_toml(EXAMPLES.parent / "calibration" / "paper_soil.toml")["bed"]["soil"]
    assert soil["static_friction"] == written["static_friction"] != 0.6  # not Table 3's
    assert len(study.runs) == 2


def test_the_cohesive_paper_study_runs_on_the_cohesive_soil_file():
    study = load_study(EXAMPLES / "compare_shanks_paper_cohesive.toml")
    (bed,) = study.beds.values()
    soil = bed.parameters["soil"]
    assert soil["cohesion_version"] == "V2"  # bonds kept, unlike paper.toml's soil
    assert soil["cohesion_energy_density"] == pytest.approx(2000.0)
    assert soil["rolling_friction"] == pytest.approx(0.02)
    assert len(study.runs) == 2


def test_the_demo_and_the_demo_size_studies_run_on_one_soil_the_package_ships():
    """One soil file: the demo, its example copy and the demo-size studies all include the
    packaged ``paper_cohesive`` soil, whose values are those soilbin calibrate wrote (its
    cohesion rounded from the optimiser's 1 999.99999 J/m³)."""
    from importlib import resources

    from soilbin.config import load_scenario, read_toml

    packaged = resources.files("soilbin").joinpath("data/demo.toml").read_text()
    assert (EXAMPLES.parent / "demo.toml").read_text() == packaged
    demo_soil = load_scenario(EXAMPLES.parent / "demo.toml").bed.soil.model_dump()
    calibrated = read_toml(EXAMPLES.parent / "calibration" / "paper_cohesive_soil.toml")
    for key, value in calibrated["bed"]["soil"].items():
        assert demo_soil[key] == (
            pytest.approx(value, rel=1e-8) if isinstance(value, float) else value
        )
    for stem in ("compare_shanks", "depth_sweep", "rake_sweep", "compare_shanks_paper_cohesive"):
        for bed in load_study(EXAMPLES / f"{stem}.toml").beds.values():
            assert bed.parameters["soil"] == demo_soil


def test_an_unknown_soil_name_is_refused_naming_the_soils_soilbin_ships(tmp_path):
    from soilbin.config import include_soil_file

    with pytest.raises(InputError, match="paper_cohesive") as caught:
        include_soil_file({"bed": {"soil_file": "loam"}}, tmp_path)
    assert caught.value.field == "bed.soil_file"
    (tmp_path / "paper_cohesive").write_text("[bed.soil]\nrolling_friction = 0.1\n")
    local = include_soil_file({"bed": {"soil_file": "paper_cohesive"}}, tmp_path)
    assert local["bed"]["soil"] == {"rolling_friction": 0.1}  # a file of that name wins


def test_example_sweeps_hold_the_other_setting_fixed():
    rake = load_study(EXAMPLES / "rake_sweep.toml")
    assert {r.scenario["tool"]["depth"] for r in rake.runs} == {0.135}
    rake = load_study(EXAMPLES / "rake_sweep_paper.toml")
    assert {r.scenario["tool"]["depth"] for r in rake.runs} == {0.24}
    depth = load_study(EXAMPLES / "depth_sweep.toml")
    assert {r.scenario["tool"]["rake_angle_deg"] for r in depth.runs} == {35}


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"axes": {"tool.rake_angel_deg": [15]}}, "axes"),
        ({"axes": {"tool.depth": []}}, "axes.tool.depth"),
        ({"axes": {"tool.depth": [0.1, 0.1]}}, "axes.tool.depth"),
        ({"axes": {"seeds": [1.5]}}, "axes.seeds"),
        ({"axes": {"seeds": [1], "bed.seed": [2]}}, "axes.seeds"),
        ({"axes": {}}, "axes"),
        ({"axes": {"tool.depth": 0.1}}, "axes.tool.depth"),
        ({"axes": {"tool.depth": [0.1]}, "mode": "diagonal"}, "mode"),
        ({"axes": {"tool.depth": [0.1]}, "repeats": 3}, "repeats"),
        ({"axes": {"tool.depth": [0.1, 0.2], "tool.kind": ["a"]}, "mode": "zip"}, "axes"),
        ({"axes": {"tool.depth": [0.1]}, "baseline": {"tool.kind": "x"}}, "baseline"),
        ({"axes": {"tool.depth": [0.1]}, "baseline": {"tool.depth": 0.3}}, "baseline.tool.depth"),
        ({"axes": {"seeds": [1]}, "baseline": {"bed.seed": 1}}, "baseline"),
        ({"axes": {"tool.depth": [0.1]}, "runner": "not a name"}, "runner"),
        ({"axes": {"tool.depth.value": [0.1]}}, "axes"),
    ],
)
def test_bad_study_fields_raise_input_error_naming_the_field(fields, field):
    with pytest.raises(InputError) as caught:
        expand_study({"base": BASE, **fields})
    assert caught.value.field == field


def test_validation_messages_name_the_field_plainly():
    with pytest.raises(InputError) as caught:
        expand_study({"base": 5, "axes": {"seeds": [1]}})
    assert str(caught.value) == (
        "base = 5 is not allowed: must be a table or the path of a scenario file"
    )
    with pytest.raises(InputError) as caught:
        expand_study({"axes": {"seeds": [1]}})
    assert str(caught.value) == "base = None is not allowed: must be given: the field is required"
    with pytest.raises(InputError) as caught:
        expand_study({"base": BASE, "axes": {"tool.depth": 0.1}})
    assert str(caught.value) == "axes.tool.depth = 0.1 is not allowed: must be a valid list"


def test_missing_base_file_and_bad_toml_name_the_field(tmp_path):
    (tmp_path / "study.toml").write_text('base = "nowhere.toml"\n[axes]\nseeds = [1]\n')
    with pytest.raises(InputError, match=r"base = .*nowhere\.toml"):
        load_study(tmp_path / "study.toml")
    (tmp_path / "broken.toml").write_text("[axes\n")
    with pytest.raises(InputError) as caught:
        load_study(tmp_path / "broken.toml")
    assert caught.value.field == "study"
    with pytest.raises(InputError, match="an existing TOML file"):
        load_study(tmp_path / "absent.toml")
