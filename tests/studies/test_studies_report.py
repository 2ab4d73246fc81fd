"""``soilbin report DIR`` on a finished toy study: statistics, trends, DEM versus field."""

import json

import pytest

from soilbin.cli import main

STUDY = """
name = "toy_depth"
runner = "studies_toy_functions:run_scenario"
bed_preparer = "studies_toy_functions:prepare_bed"

[base]
tool = {kind = "bioinspired", depth = 0.1}
bed = {seed = 1}

[axes]
"tool.depth" = [0.1, 0.2, 0.3]
seeds = [1, 2]

[baseline]
"tool.depth" = 0.1
"""


def soilbin(*args):
    with pytest.raises(SystemExit) as caught:
        main([str(a) for a in args])
    return caught.value.code


def test_study_report_has_statistics_trends_and_the_validation_table(tmp_path, capsys):
    study = tmp_path / "study.toml"
    study.write_text(STUDY)
    out = tmp_path / "out"
    assert soilbin("study", study, "--out", out, "--scheduler", "synchronous") == 0
    field = tmp_path / "field.json"
    field.write_text(json.dumps({"unit": "N", "summary": {"mean": 900.0}}))
    assert soilbin("report", out, "--field", field, "--setting", "tool.depth=0.2") == 0
    html = (out / "report.html").read_text()
    assert "Trends against tool.depth" in html
    assert html.count("data:image/png;base64") >= 1
    assert "DEM versus field" in html
    # toy draft at 0.2 m: 4000 N/m · 0.2 m + seed (1, 2) → mean 801.5 N; error (900 − 801.5)/900
    assert "10.94" in html or "10.9" in html
    assert "http://" not in html and "https://" not in html


def test_report_of_a_folder_without_runs_is_refused(tmp_path, capsys):
    assert soilbin("report", tmp_path) == 2
    assert "error:" in capsys.readouterr().err
