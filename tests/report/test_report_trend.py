import math

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from soilbin.errors import InputError
from soilbin.report.trend import draw_trend, find_best_setting, plot_trends
from soilbin.stats import summarize_replicates, welch_t_test


def _sweep():
    return pd.DataFrame(
        {
            "rake_angle": [15, 15, 15, 25, 25, 25, 35, 35, 35, 45, 45, 45],
            "draft_force": [700, 710, 720, 740, 750, 760, 800, 810, 820, 870, 880, 890.0],
            "performance_index": [1.0, 1.1, 1.2, 1.5, 1.6, 1.7, 2.4, 2.5, 2.6, 2.3, 2.45, 2.5],
        }
    )


def _bar_half_lengths(ax):
    segments = ax.containers[0].lines[2][0].get_segments()
    return np.array([(s[1][1] - s[0][1]) / 2.0 for s in segments])


def test_trend_points_are_means_and_bars_are_t_intervals():
    fig = Figure()
    ax = fig.subplots()
    summary = draw_trend(ax, _sweep(), "rake_angle", "draft_force", error="ci")
    line = ax.containers[0].lines[0]
    assert line.get_xdata().tolist() == [15, 25, 35, 45]
    assert line.get_ydata().tolist() == pytest.approx([710, 750, 810, 880])
    half = summarize_replicates([700, 710, 720]).ci_high - 710
    assert _bar_half_lengths(ax) == pytest.approx(np.full(4, half))
    assert summary["n"].tolist() == [3, 3, 3, 3]


def test_sd_bars_and_single_run_settings():
    df = pd.DataFrame({"depth": [0.05, 0.05, 0.25], "ridge": [0.01, 0.03, 0.04]})
    ax = Figure().subplots()
    draw_trend(ax, df, "depth", "ridge", error="sd")
    assert _bar_half_lengths(ax) == pytest.approx([np.std([0.01, 0.03], ddof=1), 0.0])
    with pytest.raises(InputError, match="error"):
        draw_trend(ax, df, "depth", "ridge", error="range")
    with pytest.raises(InputError, match="numeric"):
        draw_trend(ax, df.assign(depth=["a", "a", "b"]), "depth", "ridge")


def test_plot_trends_one_panel_per_metric_with_labels():
    fig = plot_trends(
        _sweep(),
        "rake_angle",
        ["draft_force", "performance_index"],
        labels={"draft_force": "Draft force (N)"},
        setting_label="Rake angle (°)",
    )
    assert len(fig.axes) == 2
    assert fig.axes[0].get_ylabel() == "Draft force (N)"
    assert fig.axes[1].get_ylabel() == "performance_index"
    assert fig.axes[0].get_xlabel() == "Rake angle (°)"
    with pytest.raises(InputError, match="columns"):
        plot_trends(_sweep(), "depth", ["draft_force"])


def test_best_setting_maximises_and_reports_runner_up():
    best = find_best_setting(_sweep(), "rake_angle", "performance_index")
    assert best.setting == 35 and best.runner_up == 45
    assert best.mean == pytest.approx(2.5) and best.n == 3
    assert best.runner_up_mean == pytest.approx(7.25 / 3)
    expected = welch_t_test([2.4, 2.5, 2.6], [2.3, 2.45, 2.5]).p_value
    assert best.welch_p == pytest.approx(expected)
    assert best.welch_p > 0.05  # like the paper's 35 vs 45 deg: too close to separate


def test_best_setting_minimises_and_handles_single_runs():
    df = pd.DataFrame({"rake_angle": [15, 25, 35], "draft_force": [700.0, 650.0, 690.0]})
    best = find_best_setting(df, "rake_angle", "draft_force", goal="min")
    assert (best.setting, best.runner_up) == (25, 35)
    assert math.isnan(best.welch_p)
    single = find_best_setting(df.iloc[:1], "rake_angle", "draft_force")
    assert single.setting == 15 and single.runner_up is None
    with pytest.raises(InputError, match="goal"):
        find_best_setting(df, "rake_angle", "draft_force", goal="best")
