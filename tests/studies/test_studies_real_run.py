"""A study with the real bed preparer and soil-bin run (tiny bed), then its report."""

import pytest

from soilbin.cli import main

STUDY = """
name = "tiny_compare"

[base.tool]
kind = "bioinspired"
depth = 0.06

[base.bed]
seed = 1
length = 0.36
width = 0.16
depth = 0.08
particle_diameter = 0.016
protocol = "direct"
settle_max_time = 0.6
relax_time = 0.05

[base.run]
threads = 1
paraview = false
start_clearance = 0.02

[base.analysis]
zone_length = 0.1
zone_start = 0.02

[axes]
"tool.kind" = ["bioinspired", "conventional"]

[baseline]
"tool.kind" = "conventional"
"""


def test_a_study_of_real_runs_shares_its_bed_and_reports(tmp_path, capsys, monkeypatch):
    """... and, with no terminal, writes the bed's and each pass's progress lines by id."""
    monkeypatch.setenv("SOILBIN_PROGRESS_INTERVAL", "1e-9")
    study = tmp_path / "study.toml"
    study.write_text(STUDY)
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as caught:
        main(["study", str(study), "--out", str(out), "--scheduler", "synchronous"])
    assert caught.value.code == 0
    captured = capsys.readouterr()
    assert "2 runs; 0 already done, 0 recovered, 2 done now, 0 failed" in captured.out
    lines = captured.err.splitlines()
    assert any(x.startswith("soilbin: bed ") and ": settling bed" in x for x in lines)
    passes = [x for x in lines if x.startswith("soilbin: run ") and ": tool pass: t = " in x]
    assert len({x.split(":")[1] for x in passes}) == 2  # both runs, named
    totals = {x.split(":")[1]: set() for x in passes}
    for x in passes:  # each counts its whole pass, across checkpoint segments
        totals[x.split(":")[1]].add(x.split(" of ")[1].split(" s")[0])
    assert all(len(t) == 1 for t in totals.values())
    assert len(list((out / "beds").iterdir())) == 1  # one bed for both tools
    with pytest.raises(SystemExit) as caught:
        main(["report", str(out)])
    assert caught.value.code in (0, None)
    html = (out / "report.html").read_text()
    assert "draft_force" in html and "conventional" in html
