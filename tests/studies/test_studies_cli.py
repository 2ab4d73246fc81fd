import pandas as pd
import pytest

from soilbin.cli import main

STUDY = """
name = "toy_compare"
runner = "studies_toy_functions:run_scenario"
bed_preparer = "studies_toy_functions:prepare_bed"

[base]
tool = {kind = "bioinspired", depth = 0.25}
bed = {seed = 1}

[axes]
"tool.kind" = KINDS
seeds = [1, 2]

[baseline]
"tool.kind" = "conventional"
"""


def write_study(folder, kinds='["bioinspired", "conventional"]'):
    path = folder / "study.toml"
    path.write_text(STUDY.replace("KINDS", kinds))
    return path


def soilbin(*args):
    with pytest.raises(SystemExit) as caught:
        main([str(a) for a in args])
    return caught.value.code


def test_study_command_runs_then_resumes_and_reports(tmp_path, capsys):
    study = write_study(tmp_path)
    out = tmp_path / "out"
    assert soilbin("study", study, "--out", out, "--scheduler", "synchronous") == 0
    assert "4 runs; 0 already done, 0 recovered, 4 done now, 0 failed" in capsys.readouterr().out
    assert soilbin("study", "run", study, "--out", out, "--scheduler", "synchronous") == 0
    assert "4 already done" in capsys.readouterr().out

    assert soilbin("study", "status", out) == 0
    assert "toy_compare: 0 pending, 0 running, 4 done, 0 failed" in capsys.readouterr().out

    csv = tmp_path / "summary.csv"
    assert soilbin("study", "summary", out, "--csv", csv) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("baseline: tool.kind = conventional")
    table = pd.read_csv(csv)
    draft = table[table["metric"] == "draft_force"].set_index("tool.kind")
    assert draft.loc["bioinspired", "mean"] == 1001.5
    assert draft.loc["conventional", "baseline_mean"] == 2001.5

    assert (
        soilbin("study", "summary", out, "--baseline", "tool.kind=bioinspired", "--csv", csv) == 0
    )
    assert pd.read_csv(csv)["baseline"].iloc[0] == "tool.kind = bioinspired"


def test_failed_runs_give_exit_status_1_and_are_listed(tmp_path, capsys):
    study = write_study(tmp_path, kinds='["conventional", "broken"]')
    out = tmp_path / "out"
    assert soilbin("study", study, "--out", out, "--scheduler", "synchronous") == 1
    capsys.readouterr()
    assert soilbin("study", "status", out) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("failed ")]
    assert len(lines) == 2
    assert all(line.endswith("RuntimeError: share snapped") for line in lines)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--runner", "nowhere.module:run"], "runner = 'nowhere.module:run' is not allowed"),
        (["--workers", "2"], "workers = 2 is not allowed: must be left out"),
    ],
)
def test_bad_study_options_print_one_line_and_exit_2(tmp_path, capsys, extra, message):
    study = write_study(tmp_path)
    code = soilbin("study", study, "--out", tmp_path / "out", "--scheduler", "synchronous", *extra)
    assert code == 2
    assert message in capsys.readouterr().err


def test_bad_study_file_and_folder_exit_2(tmp_path, capsys):
    (tmp_path / "bad.toml").write_text('base = {tool = {depth = 0.1}}\n[axes]\n"tool.dpth" = [1]\n')
    assert soilbin("study", tmp_path / "bad.toml", "--out", tmp_path / "out") == 2
    assert "axes = 'tool.dpth' is not allowed" in capsys.readouterr().err
    assert soilbin("study", "status", tmp_path) == 2
    assert soilbin("study", "summary", tmp_path, "--baseline", "kind") == 2


def test_an_interrupted_study_says_how_to_resume(tmp_path, capsys):
    study = write_study(tmp_path)
    runner = "studies_toy_functions:run_interrupted"
    args = ("study", study, "--out", tmp_path / "out", "--scheduler", "synchronous")
    assert soilbin(*args, "--runner", runner) == 130
    assert "run the same command again" in capsys.readouterr().err
    assert soilbin(*args) == 0
    assert "4 done now" in capsys.readouterr().out
