"""Replicate statistics over a study's results: mean, SD, 95 % CI, baseline comparisons.

Replicates are the runs that differ only in their seed (``bed.seed``, the packing). Results
are grouped by the other axes (the settings); the confidence interval of a mean uses Student's
t with n − 1 degrees of freedom. Comparisons are relative differences against an explicit
baseline setting, ``(mean − baseline_mean) / baseline_mean``, with Welch's t-test on the
replicates; every comparison row names its baseline in the ``baseline`` column.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from soilbin.errors import InputError
from soilbin.stats import summarize_groups, welch_t_test
from soilbin.studies.spec import SEED_AXIS
from soilbin.studies.store import ResultsStore

_ID_COLUMNS = ("run_id", "name", "metric", "value")


def load_results(study_dir: str | Path) -> pd.DataFrame:
    """Read the done runs of a study folder as a tidy table, one row per run and metric.

    Parameters
    ----------
    study_dir : str or Path
        The study folder (holding ``study.sqlite``) or the store file itself.

    Returns
    -------
    DataFrame
        Columns ``run_id``, ``name``, one column per axis (``bed.seed`` for the seeds), then
        ``metric`` and ``value`` (the metric in its SI unit).

    Examples
    --------
    >>> import tempfile
    >>> from soilbin.studies.spec import expand_study
    >>> from soilbin.studies.runner import run_study
    >>> study = expand_study({"base": {"tool": {"depth": 0.2}, "bed": {"seed": 0}},
    ...                       "axes": {"tool.depth": [0.1, 0.2], "seeds": [1, 2]}})
    >>> folder = tempfile.mkdtemp()
    >>> _ = run_study(study, folder, lambda s, b, r: {"draft_force": 4000 * s["tool"]["depth"]},
    ...               lambda p, d: None, scheduler="synchronous")
    >>> list(load_results(folder).columns)
    ['run_id', 'name', 'tool.depth', 'bed.seed', 'metric', 'value']
    """
    path = Path(study_dir)
    if path.is_dir() and not (path / "study.sqlite").exists():
        raise InputError("study_dir", str(path), "a study folder holding study.sqlite")
    if not path.exists():
        raise InputError("study_dir", str(path), "an existing study folder")
    with ResultsStore(path) as store:
        axes = store.study_facts()["axes"]
        runs = store.runs_frame()
        metrics = store.metrics_frame()
    runs = runs.loc[runs["status"] == "done", ["id", "name", *axes]]
    table = metrics.merge(runs.rename(columns={"id": "run_id"}), on="run_id", how="inner")
    return table[["run_id", "name", *axes, "metric", "value"]].reset_index(drop=True)


def _setting_axes(results: pd.DataFrame, seed_axis: str) -> list[str]:
    return [c for c in results.columns if c not in _ID_COLUMNS and c != seed_axis]


def summarize_settings(
    results: pd.DataFrame, seed_axis: str = SEED_AXIS, confidence: float = 0.95
) -> pd.DataFrame:
    """Mean, SD and confidence interval of each metric over the replicates of each setting.

    Parameters
    ----------
    results : DataFrame
        Tidy results as :func:`load_results` returns them: every column other than
        ``run_id``, ``name``, ``metric``, ``value`` and *seed_axis* is a setting axis.
    seed_axis : str
        The replicate axis, pooled over.
    confidence : float
        Confidence level of the interval, in (0, 1).

    Returns
    -------
    DataFrame
        One row per setting and metric: the setting axes, ``metric``, ``n``, ``mean``, ``sd``
        (ddof = 1), ``sem``, ``ci_low``, ``ci_high`` (Student t; NaN for n < 2) and
        ``confidence``. Missing values (NaN) are left out of n.

    Examples
    --------
    >>> results = pd.DataFrame({"tool.depth": [0.1, 0.1, 0.1], "bed.seed": [1, 2, 3],
    ...                         "metric": "draft_force", "value": [90.0, 100.0, 110.0]})
    >>> row = summarize_settings(results).iloc[0]
    >>> print(row["mean"], row["sd"], round(row["ci_high"], 2))
    100.0 10.0 124.84
    """
    axes = _setting_axes(results, seed_axis)
    summary = summarize_groups(results, axes, None, confidence, sort=False)
    return summary.drop(columns="cv_percent")


def describe_baseline(baseline: Mapping[str, Any]) -> str:
    """State a baseline setting in words, e.g. ``tool.kind = conventional``.

    Examples
    --------
    >>> describe_baseline({"tool.kind": "conventional", "tool.depth": 0.25})
    'tool.kind = conventional, tool.depth = 0.25'
    """
    return ", ".join(f"{key} = {value}" for key, value in baseline.items())


def compare_to_baseline(
    results: pd.DataFrame,
    baseline: Mapping[str, Any],
    seed_axis: str = SEED_AXIS,
    confidence: float = 0.95,
) -> pd.DataFrame:
    """Compare every setting with a baseline setting: relative difference and Welch's t-test.

    For each setting, the baseline is the setting with the same values on the axes not named
    in *baseline* and the *baseline* values on the axes named there.

    Parameters
    ----------
    results : DataFrame
        Tidy results as :func:`load_results` returns them.
    baseline : mapping
        Axis → value of the baseline setting, e.g. ``{"tool.kind": "conventional"}``.
    seed_axis : str
        The replicate axis.
    confidence : float
        Confidence level of the intervals reported alongside.

    Returns
    -------
    DataFrame
        The columns of :func:`summarize_settings` plus ``baseline`` (the baseline in words),
        ``baseline_n``, ``baseline_mean``, ``difference`` (mean − baseline_mean, metric unit),
        ``relative_difference`` (difference / baseline_mean, a fraction; NaN when the
        baseline mean is 0), ``welch_t`` and ``welch_p`` (two-sided; NaN with fewer than two
        replicates on either side, or with no spread and equal means).

    Raises
    ------
    InputError
        If *baseline* is empty, names an axis the results do not have, or a value no run has.

    Examples
    --------
    >>> results = pd.DataFrame({
    ...     "tool.kind": ["bioinspired"] * 2 + ["conventional"] * 2,
    ...     "bed.seed": [1, 2, 1, 2], "metric": "draft_force",
    ...     "value": [830.0, 838.0, 884.0, 892.0]})
    >>> table = compare_to_baseline(results, {"tool.kind": "conventional"})
    >>> print(round(table.loc[0, "relative_difference"], 4), table.loc[0, "baseline"])
    -0.0608 tool.kind = conventional
    """
    axes = _setting_axes(results, seed_axis)
    if not baseline:
        raise InputError("baseline", dict(baseline), f"at least one of the axes {axes}")
    for key, value in baseline.items():
        if key not in axes:
            raise InputError("baseline", key, f"one of the setting axes {axes}")
        if not (results[key] == value).any():
            raise InputError(f"baseline.{key}", value, f"one of {sorted(results[key].unique())}")
    summary = summarize_settings(results, seed_axis=seed_axis, confidence=confidence)
    others = [a for a in axes if a not in baseline]
    in_baseline = np.logical_and.reduce([results[k] == v for k, v in baseline.items()])
    reference = {
        keys: group["value"].dropna().to_numpy(dtype=float)
        for keys, group in results[in_baseline].groupby(
            [*others, "metric"], sort=False, dropna=False
        )
    }
    rows = []
    for _, row in summary.iterrows():
        key = tuple(row[c] for c in [*others, "metric"])
        base_values = reference.get(key, np.array([]))
        values = (
            results.loc[
                np.logical_and.reduce([_matches(results[c], row[c]) for c in [*axes, "metric"]]),
                "value",
            ]
            .dropna()
            .to_numpy(dtype=float)
        )
        rows.append(_comparison(values, base_values))
    table = pd.concat([summary, pd.DataFrame(rows, index=summary.index)], axis=1)
    table.insert(len(summary.columns), "baseline", describe_baseline(baseline))
    return table


def _matches(column: pd.Series, value: Any) -> pd.Series:
    return column.isna() if pd.isna(value) else column == value


def _comparison(values: np.ndarray, base_values: np.ndarray) -> dict[str, float]:
    base_mean = float(np.mean(base_values)) if len(base_values) else np.nan
    mean = float(np.mean(values)) if len(values) else np.nan
    difference = mean - base_mean
    relative = difference / base_mean if base_mean != 0 else np.nan
    t_value = p_value = np.nan
    if len(values) > 1 and len(base_values) > 1:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            test = welch_t_test(values, base_values)
        t_value, p_value = test.t, test.p_value
    return {
        "baseline_n": len(base_values),
        "baseline_mean": base_mean,
        "difference": difference,
        "relative_difference": relative,
        "welch_t": t_value,
        "welch_p": p_value,
    }


def summarize_study(
    study_dir: str | Path, baseline: Mapping[str, Any] | None = None, confidence: float = 0.95
) -> pd.DataFrame:
    """Summarize a study folder: replicate statistics, compared with a baseline when one is set.

    Parameters
    ----------
    study_dir : str or Path
        The study folder.
    baseline : mapping, optional
        The baseline setting; default: the study file's ``[baseline]`` table. When neither
        is given, only the replicate statistics are returned.
    confidence : float
        Confidence level of the intervals.

    Returns
    -------
    DataFrame
        As :func:`compare_to_baseline`, or :func:`summarize_settings` without a baseline.
    """
    results = load_results(study_dir)
    if baseline is None:
        with ResultsStore(study_dir) as store:
            baseline = store.study_facts()["baseline"]
    if baseline:
        return compare_to_baseline(results, baseline, confidence=confidence)
    return summarize_settings(results, confidence=confidence)
