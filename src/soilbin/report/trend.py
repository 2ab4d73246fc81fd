"""Trend figures of metrics against a swept setting, with error bars, and the best setting.

These draw the paper's Figures 14–18 kind of plot (draft, bulk density, ridge height, lateral
throw, performance index against rake angle or depth) from one row per run: the group mean at
each setting with a Student-t confidence interval (or ± SD) over the replicates there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from soilbin.errors import InputError
from soilbin.stats import summarize_groups, welch_t_test

ERROR_BARS = ("ci", "sd", "none")


@dataclass(frozen=True)
class BestSetting:
    """The setting with the best mean of a metric, and how clearly it beats the runner-up.

    Attributes
    ----------
    setting : object
        Value of the swept variable with the best mean.
    mean : float
        Its mean of the metric.
    n : int
        Its number of replicates.
    runner_up, runner_up_mean : object, float
        The second-best setting and its mean (``None`` and NaN with a single setting).
    welch_p : float
        Two-sided Welch p-value of best versus runner-up (NaN when either has < 2 replicates).
    """

    setting: object
    mean: float
    n: int
    runner_up: object
    runner_up_mean: float
    welch_p: float


def _check_columns(data: pd.DataFrame, columns: Sequence[str]) -> None:
    missing = [c for c in columns if c not in data.columns]
    if missing:
        raise InputError("columns", missing, f"among {list(data.columns)}")


def _plain(value: object) -> object:
    """A NumPy scalar as the Python scalar it holds (for printing and JSON)."""
    return value.item() if isinstance(value, np.generic) else value


def draw_trend(
    ax: Axes,
    data: pd.DataFrame,
    setting: str,
    metric: str,
    error: str = "ci",
    confidence: float = 0.95,
    label: str | None = None,
) -> pd.DataFrame:
    """Draw the mean of *metric* at each value of *setting* with error bars on *ax*.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    data : pandas.DataFrame
        One row per run, with numeric *setting* and *metric* columns.
    setting, metric : str
        Swept variable (x axis) and metric (y axis) columns.
    error : {"ci", "sd", "none"}
        Error bars: Student-t confidence interval of the mean, ± one SD, or none. Settings with
        a single run get no bar.
    confidence : float
        Level of the ``"ci"`` bars.
    label : str, optional
        Legend label of the line.

    Returns
    -------
    pandas.DataFrame
        The plotted summary (see :func:`soilbin.stats.summarize_groups`).

    Examples
    --------
    >>> fig = Figure()
    >>> df = pd.DataFrame({"rake_angle": [15, 15, 25, 25], "draft": [700, 720, 760, 780]})
    >>> draw_trend(fig.subplots(), df, "rake_angle", "draft")["mean"].tolist()
    [710.0, 770.0]
    """
    if error not in ERROR_BARS:
        raise InputError("error", error, f"one of {ERROR_BARS}")
    _check_columns(data, [setting, metric])
    if not pd.api.types.is_numeric_dtype(data[setting]):
        raise InputError(setting, str(data[setting].dtype), "a numeric swept variable")
    summary = summarize_groups(data, setting, [metric], confidence)
    x, mean = summary[setting].to_numpy(dtype=float), summary["mean"].to_numpy()
    if error == "ci":
        bar = (mean - summary["ci_low"].to_numpy(), summary["ci_high"].to_numpy() - mean)
    elif error == "sd":
        bar = (summary["sd"].to_numpy(), summary["sd"].to_numpy())
    else:
        bar = None
    if bar is not None:
        bar = np.nan_to_num(np.vstack(bar), nan=0.0)
    ax.errorbar(x, mean, yerr=bar, marker="o", capsize=4, label=label)
    ax.set_xlabel(setting)
    ax.set_ylabel(metric)
    ax.grid(True, alpha=0.3)
    return summary


def plot_trends(
    data: pd.DataFrame,
    setting: str,
    metrics: Sequence[str],
    labels: Mapping[str, str] | None = None,
    error: str = "ci",
    confidence: float = 0.95,
    setting_label: str | None = None,
) -> Figure:
    """One panel per metric against *setting*, with error bars (the paper's Figures 14–18).

    Parameters
    ----------
    data : pandas.DataFrame
        One row per run.
    setting : str
        Swept variable (x axis), e.g. ``"rake_angle"``.
    metrics : sequence of str
        Metric columns, one panel each.
    labels : mapping, optional
        Axis label of each metric (default: the column name).
    error, confidence
        See :func:`draw_trend`.
    setting_label : str, optional
        x-axis label (default: the column name).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> df = pd.DataFrame({"depth": [0.05, 0.05, 0.25, 0.25], "draft": [95, 97, 880, 882],
    ...                    "ridge": [0.01, 0.012, 0.04, 0.045]})
    >>> len(plot_trends(df, "depth", ["draft", "ridge"]).axes)
    2
    """
    if not metrics:
        raise InputError("metrics", list(metrics), "at least one metric column")
    labels = dict(labels or {})
    fig = Figure(figsize=(4.2 * len(metrics), 3.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(metrics)))
    for ax, metric in zip(axes, metrics, strict=True):
        draw_trend(ax, data, setting, metric, error, confidence)
        ax.set_ylabel(labels.get(metric, metric))
        ax.set_xlabel(setting_label or setting)
    return fig


def find_best_setting(
    data: pd.DataFrame, setting: str, metric: str, goal: str = "max"
) -> BestSetting:
    """The value of *setting* whose mean *metric* is largest (or smallest).

    For example the rake angle that maximises the performance index (paper, Figure 18b). The
    Welch p-value against the runner-up says whether the replicates separate the two.

    Parameters
    ----------
    data : pandas.DataFrame
        One row per run.
    setting, metric : str
        Swept variable and metric columns.
    goal : {"max", "min"}
        Whether a larger or a smaller mean is better.

    Returns
    -------
    BestSetting

    Examples
    --------
    >>> df = pd.DataFrame({"rake_angle": [15, 25, 35, 35, 45, 45],
    ...                    "performance_index": [1.0, 2.0, 3.1, 3.3, 3.0, 3.2]})
    >>> best = find_best_setting(df, "rake_angle", "performance_index")
    >>> best.setting, best.runner_up, round(best.mean, 2)
    (35, 45, 3.2)
    """
    if goal not in ("max", "min"):
        raise InputError("goal", goal, "'max' or 'min'")
    _check_columns(data, [setting, metric])
    finite = data[np.isfinite(data[metric].to_numpy(dtype=float))]
    if finite.empty:
        raise InputError(metric, "no finite values", "at least one finite value")
    means = finite.groupby(setting)[metric].agg(["mean", "size"])
    means = means.sort_values("mean", ascending=(goal == "min"), kind="stable")
    best = _plain(means.index[0])
    best_values = finite.loc[finite[setting] == best, metric].to_numpy(dtype=float)
    if len(means) < 2:
        return BestSetting(
            best, float(means["mean"].iloc[0]), len(best_values), None, np.nan, np.nan
        )
    runner_up = _plain(means.index[1])
    runner_values = finite.loc[finite[setting] == runner_up, metric].to_numpy(dtype=float)
    if best_values.size >= 2 and runner_values.size >= 2:
        p_value = welch_t_test(best_values, runner_values).p_value
    else:
        p_value = float("nan")
    return BestSetting(
        best,
        float(means["mean"].iloc[0]),
        int(best_values.size),
        runner_up,
        float(means["mean"].iloc[1]),
        p_value,
    )
