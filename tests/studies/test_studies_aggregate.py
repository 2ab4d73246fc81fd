import math

import numpy as np
import pandas as pd
import pytest
import studies_toy_functions as toy

from soilbin.errors import InputError
from soilbin.studies.aggregate import (
    compare_to_baseline,
    load_results,
    summarize_settings,
    summarize_study,
)
from soilbin.studies.runner import run_study
from soilbin.studies.spec import expand_study

# t quantiles for a two-sided 95 % interval, from printed tables
T_975 = {1: 12.706, 2: 4.303, 3: 3.182}


def tidy(rows):
    return pd.DataFrame(rows, columns=["tool.kind", "tool.depth", "bed.seed", "metric", "value"])


def comparison_results():
    rows = []
    for seed, (bio, conv) in enumerate([(830.0, 880.0), (834.0, 888.0), (838.0, 896.0)], 1):
        rows += [
            ("bioinspired", 0.25, seed, "draft_force", bio),
            ("conventional", 0.25, seed, "draft_force", conv),
            ("bioinspired", 0.25, seed, "ridge_height", 0.03),
            ("conventional", 0.25, seed, "ridge_height", 0.04),
        ]
    return tidy(rows)


def test_replicate_mean_sd_and_student_t_interval():
    summary = summarize_settings(comparison_results())
    row = summary[(summary["tool.kind"] == "conventional") & (summary["metric"] == "draft_force")]
    row = row.iloc[0]
    assert (row["n"], row["mean"], row["sd"]) == (3, 888.0, 8.0)
    half = T_975[2] * 8.0 / math.sqrt(3)
    assert row["ci_low"] == pytest.approx(888.0 - half, abs=1e-2)
    assert row["ci_high"] == pytest.approx(888.0 + half, abs=1e-2)
    assert len(summary) == 4  # two settings × two metrics; the seeds are pooled
    assert "bed.seed" not in summary.columns


def test_a_single_replicate_has_a_mean_but_no_spread():
    summary = summarize_settings(tidy([("bioinspired", 0.1, 1, "draft_force", 95.0)]))
    assert summary.loc[0, "mean"] == 95.0
    assert np.isnan(summary.loc[0, "sd"]) and np.isnan(summary.loc[0, "ci_high"])


def test_a_narrower_confidence_level_gives_a_narrower_interval():
    results = comparison_results()
    results = results[results["metric"] == "draft_force"]
    wide = summarize_settings(results, confidence=0.95)
    narrow = summarize_settings(results, confidence=0.5)
    assert ((narrow["ci_high"] - narrow["ci_low"]) < (wide["ci_high"] - wide["ci_low"])).all()
    with pytest.raises(InputError, match="confidence"):
        summarize_settings(results, confidence=95)


def test_relative_difference_and_welch_test_against_an_explicit_baseline():
    table = compare_to_baseline(comparison_results(), {"tool.kind": "conventional"})
    draft = table[table["metric"] == "draft_force"].set_index("tool.kind")
    assert set(table["baseline"]) == {"tool.kind = conventional"}
    bio = draft.loc["bioinspired"]
    assert bio["baseline_mean"] == 888.0
    assert bio["difference"] == -54.0
    assert bio["relative_difference"] == pytest.approx(-54.0 / 888.0)
    # Welch: t = (834 − 888) / sqrt(4²/3 + 8²/3)
    assert bio["welch_t"] == pytest.approx(-54.0 / math.sqrt(16 / 3 + 64 / 3))
    assert 0 < bio["welch_p"] < 0.01
    assert draft.loc["conventional", "relative_difference"] == 0.0
    ridge = table[(table["metric"] == "ridge_height") & (table["tool.kind"] == "bioinspired")]
    assert ridge["relative_difference"].iloc[0] == pytest.approx(-0.25)
    assert ridge["welch_p"].iloc[0] == 0.0  # no spread on either side, different means


def test_the_baseline_is_matched_on_the_other_axes():
    rows = []
    for depth, conv in ((0.1, 400.0), (0.2, 800.0)):
        for seed in (1, 2):
            rows += [
                ("bioinspired", depth, seed, "draft_force", conv * 0.9),
                ("conventional", depth, seed, "draft_force", conv),
            ]
    table = compare_to_baseline(tidy(rows), {"tool.kind": "conventional"})
    bio = table[table["tool.kind"] == "bioinspired"].set_index("tool.depth")
    assert bio["baseline_mean"].to_dict() == {0.1: 400.0, 0.2: 800.0}
    assert bio["relative_difference"].to_numpy() == pytest.approx([-0.1, -0.1])


@pytest.mark.parametrize(
    ("baseline", "field"),
    [
        ({}, "baseline"),
        ({"tool.angle": 35}, "baseline"),
        ({"bed.seed": 1}, "baseline"),
        ({"tool.kind": "winged"}, "baseline.tool.kind"),
    ],
)
def test_a_bad_baseline_raises_input_error(baseline, field):
    with pytest.raises(InputError) as caught:
        compare_to_baseline(comparison_results(), baseline)
    assert caught.value.field == field


def test_results_of_a_study_folder_aggregate_end_to_end(tmp_path):
    study = expand_study(
        {
            "base": {"tool": {"kind": "bioinspired", "depth": 0.25}, "bed": {"seed": 1}},
            "axes": {"tool.kind": ["bioinspired", "conventional", "broken"], "seeds": [1, 2, 3]},
            "baseline": {"tool.kind": "conventional"},
        }
    )
    run_study(
        study, tmp_path, toy.run_scenario, toy.prepare_bed, scheduler="synchronous", progress=False
    )
    results = load_results(tmp_path)
    assert list(results.columns) == ["run_id", "name", "tool.kind", "bed.seed", "metric", "value"]
    assert len(results) == 6 * 2  # the failed runs have no results
    table = summarize_study(tmp_path)  # the study file's baseline
    draft = table[table["metric"] == "draft_force"].set_index("tool.kind")
    # toy draft force: 1000 N + seed (bioinspired), 2000 N + seed (conventional)
    assert draft.loc["bioinspired", "mean"] == 1002.0
    assert draft.loc["conventional", "mean"] == 2002.0
    assert draft.loc["bioinspired", "relative_difference"] == pytest.approx(-1000 / 2002)
    assert draft.loc["bioinspired", "sd"] == pytest.approx(1.0)
    plain = summarize_study(tmp_path, baseline={})
    assert "baseline" not in plain.columns
    with pytest.raises(InputError, match=r"study\.sqlite"):
        load_results(tmp_path / "runs")
