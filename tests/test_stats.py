import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from soilbin.errors import InputError
from soilbin.stats import (
    compare_to_baseline,
    relative_difference,
    summarize_groups,
    summarize_replicates,
    welch_t_test,
)


def test_confidence_interval_matches_hand_computation():
    # mean 14, sd sqrt(10), t(0.975, 4) = 2.7764451051977987 (tables)
    s = summarize_replicates([10.0, 12.0, 14.0, 16.0, 18.0])
    half = 2.7764451051977987 * math.sqrt(10.0) / math.sqrt(5.0)
    assert s.n == 5
    assert s.mean == pytest.approx(14.0)
    assert s.sd == pytest.approx(math.sqrt(10.0))
    assert s.sem == pytest.approx(math.sqrt(2.0))
    assert s.ci_low == pytest.approx(14.0 - half, rel=1e-12)
    assert s.ci_high == pytest.approx(14.0 + half, rel=1e-12)
    assert s.cv_percent == pytest.approx(100.0 * math.sqrt(10.0) / 14.0)


def test_confidence_level_changes_interval_width():
    narrow = summarize_replicates([1.0, 2.0, 4.0], confidence=0.90)
    wide = summarize_replicates([1.0, 2.0, 4.0], confidence=0.99)
    assert wide.ci_high - wide.ci_low > narrow.ci_high - narrow.ci_low


def test_paper_draft_cv_from_mean_and_sd():
    # 927 +- 45 N over five passes gives the paper's CV of 4.9 %
    values = 927.0 + 45.0 * np.array([-1.0, -0.5, 0.0, 0.5, 1.0]) / np.std(
        [-1.0, -0.5, 0.0, 0.5, 1.0], ddof=1
    )
    assert round(summarize_replicates(values).cv_percent, 1) == 4.9


def test_single_replicate_has_mean_and_nan_spread_and_nan_dropped():
    s = summarize_replicates([5.0, float("nan")])
    assert s.n == 1 and s.mean == 5.0
    assert math.isnan(s.sd) and math.isnan(s.ci_low) and math.isnan(s.cv_percent)


@pytest.mark.parametrize("confidence", [0.0, 1.0, 1.5])
def test_bad_confidence_is_rejected(confidence):
    with pytest.raises(InputError, match="confidence"):
        summarize_replicates([1.0, 2.0], confidence=confidence)


def test_no_finite_values_is_rejected():
    with pytest.raises(InputError):
        summarize_replicates([float("nan")])


def test_welch_matches_hand_formula_and_scipy():
    a = np.array([1.0, 2.0, 3.0, 4.0])
    b = np.array([2.0, 4.0, 6.0, 8.0, 10.0, 12.0])
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    t = (a.mean() - b.mean()) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    p = 2.0 * sps.t.sf(abs(t), df)
    r = welch_t_test(a, b)
    assert r.t == pytest.approx(t, rel=1e-12)
    assert r.df == pytest.approx(df, rel=1e-12)
    assert r.p_value == pytest.approx(p, rel=1e-10)
    assert r.df != pytest.approx(a.size + b.size - 2)  # not the pooled test


def test_welch_equal_spread_hand_numbers():
    r = welch_t_test([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    assert r.t == pytest.approx(-3.0 / math.sqrt(2.0 / 3.0))
    assert r.df == pytest.approx(4.0)


def test_welch_needs_two_replicates_each():
    with pytest.raises(InputError, match="len"):
        welch_t_test([1.0], [1.0, 2.0])


def test_relative_difference_uses_the_given_baseline():
    # paper 3.4.1: 834 N bioinspired vs 888 N conventional, -6.1 % against the conventional
    assert relative_difference(834.0, baseline=888.0) == pytest.approx(-6.081, abs=1e-3)
    assert relative_difference(888.0, baseline=834.0) == pytest.approx(6.475, abs=1e-3)
    with pytest.raises(InputError, match="baseline"):
        relative_difference(1.0, baseline=0.0)


def _tools():
    return pd.DataFrame(
        {
            "tool": ["conventional"] * 3 + ["bioinspired"] * 3,
            "draft_force": [880.0, 888.0, 896.0, 830.0, 834.0, 838.0],
            "area": [49740.0, 49743.0, 49746.0, 54410.0, 54420.0, 54430.0],
        }
    )


def test_compare_to_baseline_states_baseline_and_reproduces_paper_bases():
    table = compare_to_baseline(_tools(), "tool", "conventional", ["draft_force", "area"])
    assert table.attrs["baseline"] == "conventional"
    assert "conventional" in table.attrs["relative_difference"]
    assert set(table["baseline"]) == {"conventional"}
    draft = table.set_index("metric").loc["draft_force"]
    assert draft["relative_difference_percent"] == pytest.approx(-6.081, abs=1e-3)
    assert draft["welch_p"] == pytest.approx(welch_t_test([830, 834, 838], [880, 888, 896]).p_value)
    # the paper's Table 5 gives +8.6 % for the area: that is against the bioinspired tool;
    # against the conventional baseline it is +9.4 %
    area = table.set_index("metric").loc["area"]
    assert area["relative_difference_percent"] == pytest.approx(9.402, abs=1e-3)


def test_compare_to_baseline_without_replicates_gives_nan_test():
    df = pd.DataFrame({"tool": ["a", "b"], "x": [1.0, 2.0]})
    row = compare_to_baseline(df, "tool", "a", ["x"]).iloc[0]
    assert row["relative_difference_percent"] == pytest.approx(100.0)
    assert math.isnan(row["welch_p"])


def test_compare_to_baseline_rejects_unknown_baseline_and_columns():
    with pytest.raises(InputError, match="baseline"):
        compare_to_baseline(_tools(), "tool", "straight", ["draft_force"])
    with pytest.raises(InputError, match="columns"):
        compare_to_baseline(_tools(), "tool", "conventional", ["ridge_height"])


def test_summarize_groups_long_table():
    df = pd.DataFrame({"angle": [15, 15, 25, 25, 25], "draft": [1.0, 3.0, 4.0, 5.0, 6.0]})
    table = summarize_groups(df, "angle", ["draft"], confidence=0.9)
    assert table["angle"].tolist() == [15, 25]
    assert table["n"].tolist() == [2, 3]
    assert table["mean"].tolist() == pytest.approx([2.0, 5.0])
    assert table.attrs["confidence"] == 0.9
    expected = summarize_replicates([4.0, 5.0, 6.0], 0.9)
    assert table.loc[1, "ci_high"] == pytest.approx(expected.ci_high)


def test_summarize_groups_keeps_groups_whose_runs_all_failed():
    df = pd.DataFrame({"angle": [15, 15, 25], "draft": [1.0, 3.0, float("nan")]})
    table = summarize_groups(df, "angle", ["draft"])
    assert table["n"].tolist() == [2, 0]
    assert math.isnan(table.loc[1, "mean"]) and table.loc[1, "confidence"] == 0.95
