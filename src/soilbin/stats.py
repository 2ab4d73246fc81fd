"""Replicate statistics: mean, SD, Student-t confidence intervals, baseline comparisons.

Every comparison names its baseline: the paper mixes bases between its tables (Table 4 divides
by the field value, Table 5 by the bioinspired tool, the draft comparison in section 3.4.1 by the
conventional tool), so :func:`relative_difference` and :func:`compare_to_baseline` always take
the baseline explicitly and carry it into their output.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields

import numpy as np
import pandas as pd
from scipy import stats as _sps

from soilbin.errors import InputError


@dataclass(frozen=True)
class ReplicateSummary:
    """Summary of replicate values of one quantity (same unit as the values).

    Attributes
    ----------
    n : int
        Number of finite replicate values.
    mean, sd, sem : float
        Mean, sample standard deviation (ddof = 1) and standard error of the mean; ``sd`` and
        ``sem`` are NaN when ``n == 1``.
    ci_low, ci_high : float
        Two-sided Student-t confidence interval of the mean (NaN when ``n == 1``).
    cv_percent : float
        Coefficient of variation, ``100 * sd / |mean|`` (NaN when ``n == 1`` or mean is 0).
    confidence : float
        Confidence level of the interval, e.g. 0.95.
    """

    n: int
    mean: float
    sd: float
    sem: float
    ci_low: float
    ci_high: float
    cv_percent: float
    confidence: float

    def to_dict(self) -> dict:
        """Return the summary as a plain ``dict`` (for JSON and tables)."""
        return asdict(self)


@dataclass(frozen=True)
class WelchResult:
    """Welch's unequal-variance t-test of ``mean(a) - mean(b)``.

    Attributes
    ----------
    t : float
        t statistic.
    df : float
        Welch–Satterthwaite degrees of freedom.
    p_value : float
        Two-sided p-value.
    """

    t: float
    df: float
    p_value: float


_SUMMARY_FIELDS = tuple(f.name for f in fields(ReplicateSummary))


def _as_values(values: Sequence[float] | np.ndarray, field: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float).ravel()
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        raise InputError(field, list(np.asarray(values).ravel()), "at least one finite value")
    return arr


def _check_confidence(confidence: float) -> None:
    if not 0.0 < confidence < 1.0:
        raise InputError("confidence", confidence, "in (0, 1)")


def summarize_replicates(
    values: Sequence[float] | np.ndarray, confidence: float = 0.95
) -> ReplicateSummary:
    """Mean, SD, SEM, Student-t confidence interval and CV of replicate values.

    Non-finite values (NaN from failed runs) are dropped before summarising.

    Parameters
    ----------
    values : array_like
        Replicate values of one quantity, any unit.
    confidence : float
        Two-sided confidence level in (0, 1).

    Returns
    -------
    ReplicateSummary
        The interval is ``mean ± t(1 - (1 - confidence)/2, n - 1) * sd / sqrt(n)``.

    Examples
    --------
    >>> s = summarize_replicates([1.0, 2.0, 3.0])
    >>> s.mean, s.sd
    (2.0, 1.0)
    >>> round(s.ci_low, 4), round(s.ci_high, 4)
    (-0.4841, 4.4841)
    """
    _check_confidence(confidence)
    arr = _as_values(values, "values")
    n = int(arr.size)
    mean = float(arr.mean())
    if n < 2:
        nan = float("nan")
        return ReplicateSummary(n, mean, nan, nan, nan, nan, nan, confidence)
    sd = float(arr.std(ddof=1))
    sem = float(sd / np.sqrt(n))
    half = float(_sps.t.ppf(0.5 + confidence / 2.0, n - 1)) * sem
    cv = 100.0 * sd / abs(mean) if mean != 0.0 else float("nan")
    return ReplicateSummary(n, mean, sd, sem, mean - half, mean + half, cv, confidence)


def summarize_groups(
    data: pd.DataFrame,
    by: str | Sequence[str],
    metrics: Sequence[str] | None,
    confidence: float = 0.95,
    *,
    sort: bool = True,
) -> pd.DataFrame:
    """Replicate summary of each metric within each group, as a long table.

    Parameters
    ----------
    data : pandas.DataFrame
        One row per replicate run with a column per metric or, with ``metrics=None``, one row
        per run and metric: the metric's name in a ``metric`` column, its value in ``value``.
    by : str or sequence of str
        Column(s) defining the groups (e.g. ``"rake_angle"``); a missing (NaN) key is a group
        of its own.
    metrics : sequence of str or None
        Metric columns to summarise; None for data with ``metric`` and ``value`` columns.
    confidence : float
        Confidence level of the intervals.
    sort : bool
        Groups in the order of their keys (default) or in the order they first appear.

    Returns
    -------
    pandas.DataFrame
        Columns: the ``by`` columns, ``metric`` and the fields of :class:`ReplicateSummary`;
        ``attrs["confidence"]`` holds the level. A group without any finite value of a metric
        (all its runs failed) gets ``n = 0`` and NaN statistics.

    Examples
    --------
    >>> df = pd.DataFrame({"angle": [15, 15, 25, 25], "draft": [1.0, 3.0, 4.0, 6.0]})
    >>> summarize_groups(df, "angle", ["draft"])[["angle", "mean", "sd"]].values.tolist()
    [[15.0, 2.0, 1.4142135623730951], [25.0, 5.0, 1.4142135623730951]]
    >>> tidy = pd.DataFrame({"angle": 15, "metric": ["draft", "draft", "ridge", "ridge"],
    ...                      "value": [1.0, 3.0, 0.02, 0.04]})
    >>> summarize_groups(tidy, "angle", None)[["metric", "mean"]].values.tolist()
    [['draft', 2.0], ['ridge', 0.03]]
    """
    _check_confidence(confidence)
    keys = [by] if isinstance(by, str) else list(by)
    tidy = metrics is None
    if tidy:  # the metric's name is one more key; its values are in one column
        keys, metrics = [*keys, "metric"], ["value"]
    missing = [c for c in [*keys, *metrics] if c not in data.columns]
    if missing:
        raise InputError("columns", missing, f"among {list(data.columns)}")
    rows = []
    for group, part in data.groupby(keys, sort=sort, dropna=False):
        row = dict(zip(keys, group if isinstance(group, tuple) else (group,), strict=True))
        for metric in metrics:
            label = {} if tidy else {"metric": metric}
            rows.append({**row, **label, **_group_summary(part[metric], confidence)})
    columns = [*keys, *([] if tidy else ["metric"]), *_SUMMARY_FIELDS]
    table = pd.DataFrame(rows, columns=columns)
    table.attrs["confidence"] = confidence
    return table


def _group_summary(values: pd.Series, confidence: float) -> dict:
    values = values.to_numpy(dtype=float)
    if np.isfinite(values).any():
        return summarize_replicates(values, confidence).to_dict()
    # every run of the group failed: keep the row, with n = 0
    return {**dict.fromkeys(_SUMMARY_FIELDS, float("nan")), "n": 0, "confidence": confidence}


def relative_difference(value: float, baseline: float) -> float:
    """Relative difference of *value* against an explicit *baseline*, in percent.

    ``(value - baseline) / baseline * 100``.

    Examples
    --------
    >>> round(relative_difference(834.0, baseline=888.0), 2)
    -6.08
    """
    if baseline == 0 or not np.isfinite(baseline):
        raise InputError("baseline", baseline, "finite and non-zero")
    return float((value - baseline) / baseline * 100.0)


def welch_t_test(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> WelchResult:
    """Welch's two-sample t-test (unequal variances) of ``mean(a) - mean(b)``.

    Parameters
    ----------
    a, b : array_like
        Replicate values of the two groups, at least two finite values each.

    Returns
    -------
    WelchResult

    Examples
    --------
    >>> r = welch_t_test([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    >>> round(r.t, 4), round(r.df, 1), round(r.p_value, 4)
    (-3.6742, 4.0, 0.0213)
    """
    xa, xb = _as_values(a, "a"), _as_values(b, "b")
    for name, arr in (("a", xa), ("b", xb)):
        if arr.size < 2:
            raise InputError(f"len({name})", int(arr.size), "at least 2 finite replicates")
    res = _sps.ttest_ind(xa, xb, equal_var=False)
    return WelchResult(float(res.statistic), float(res.df), float(res.pvalue))


def compare_to_baseline(
    data: pd.DataFrame,
    group: str,
    baseline: object,
    metrics: Sequence[str],
) -> pd.DataFrame:
    """Compare every group's mean of each metric with an explicit baseline group.

    Parameters
    ----------
    data : pandas.DataFrame
        One row per replicate run.
    group : str
        Column naming the groups (e.g. ``"tool"``).
    baseline : object
        The group value used as the denominator (e.g. ``"conventional"``).
    metrics : sequence of str
        Metric columns to compare.

    Returns
    -------
    pandas.DataFrame
        Columns ``metric``, ``group``, ``baseline``, ``n``, ``mean``, ``baseline_n``,
        ``baseline_mean``, ``relative_difference_percent`` (``(mean - baseline_mean) /
        baseline_mean * 100``), ``welch_t``, ``welch_df``, ``welch_p`` (NaN when a group has fewer
        than two replicates). ``attrs["baseline"]`` and ``attrs["relative_difference"]`` state
        the basis.

    Examples
    --------
    >>> df = pd.DataFrame({"tool": ["conv", "conv", "bio", "bio"],
    ...                    "draft": [880.0, 896.0, 830.0, 838.0]})
    >>> t = compare_to_baseline(df, "tool", "conv", ["draft"])
    >>> t[["group", "baseline", "relative_difference_percent"]].round(2).values.tolist()
    [['bio', 'conv', -6.08]]
    """
    missing = [c for c in [group, *metrics] if c not in data.columns]
    if missing:
        raise InputError("columns", missing, f"among {list(data.columns)}")
    groups = list(pd.unique(data[group]))
    if baseline not in groups:
        raise InputError("baseline", baseline, f"one of the groups {groups}")
    base = data[data[group] == baseline]
    rows = []
    for metric in metrics:
        base_values = _as_values(base[metric].to_numpy(), f"{metric} of baseline")
        base_mean = float(base_values.mean())
        for name in groups:
            if name == baseline:
                continue
            values = _as_values(data.loc[data[group] == name, metric].to_numpy(), metric)
            if values.size >= 2 and base_values.size >= 2:
                welch = welch_t_test(values, base_values)
            else:
                welch = WelchResult(float("nan"), float("nan"), float("nan"))
            rows.append(
                {
                    "metric": metric,
                    "group": name,
                    "baseline": baseline,
                    "n": int(values.size),
                    "mean": float(values.mean()),
                    "baseline_n": int(base_values.size),
                    "baseline_mean": base_mean,
                    "relative_difference_percent": relative_difference(values.mean(), base_mean),
                    "welch_t": welch.t,
                    "welch_df": welch.df,
                    "welch_p": welch.p_value,
                }
            )
    table = pd.DataFrame(rows)
    table.attrs["baseline"] = baseline
    table.attrs["relative_difference"] = (
        f"(mean - mean[{group} = {baseline}]) / mean[{group} = {baseline}] * 100"
    )
    return table
