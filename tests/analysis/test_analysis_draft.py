import numpy as np
import pytest

from soilbin.analysis.draft import compute_draft_series, find_steady_state_start, summarize_draft
from soilbin.errors import InputError


def _record(n=2001):
    x = np.linspace(0.0, 2.0, n)
    draft = np.where(x < 0.4, 2000.0 * x, 800.0) + 20.0 * np.sin(2 * np.pi * x / 0.05)
    force = np.zeros((n, 3))
    force[:, 0] = -draft
    force[:, 2] = 100.0
    return x, force


def test_draft_sign_is_against_travel():
    force = np.array([[-500.0, 1.0, 2.0]])
    assert compute_draft_series(force)[0] == 500.0
    assert compute_draft_series(-force, travel_direction=-1)[0] == 500.0
    with pytest.raises(InputError):
        compute_draft_series(force, travel_direction=0)


def test_steady_state_detector_finds_end_of_ramp():
    x, force = _record()
    start = find_steady_state_start(x, -force[:, 0], window=0.1)
    assert start == pytest.approx(0.4, abs=1e-9)


def test_summary_auto_and_override_recover_mean_and_sd():
    x, force = _record()
    auto = summarize_draft(x, force, min_length=0.3)
    assert auto.detected and auto.steady and auto.draft_force == pytest.approx(800.0, abs=1.0)
    assert auto.draft_force_sd == pytest.approx(20.0 / np.sqrt(2), rel=0.02)
    fixed = summarize_draft(x, force, zone=(1.0, 1.5))
    assert not fixed.detected and fixed.x_start == 1.0
    assert fixed.sample_count == 501


def test_draft_bad_inputs():
    x, force = _record(101)
    with pytest.raises(InputError):
        summarize_draft(x, force, zone=(3.0, 4.0))
    with pytest.raises(InputError):
        summarize_draft(x[::-1].copy() * np.r_[1, -np.ones(100)], force)
    with pytest.raises(InputError, match="draft_min_length"):  # still climbing at the end
        find_steady_state_start(x, 1000.0 * x + np.sin(50 * x), window=0.1, min_length=0.3)


def test_a_climbing_draft_is_refused_as_steady_and_flagged_over_its_fallback_zone():
    x = np.linspace(0.0, 1.0, 1001)
    force = np.zeros((len(x), 3))
    force[:, 0] = -(500.0 * x + 10.0 * np.sin(2 * np.pi * x / 0.03))  # 500 N/m, SD ~7 N
    r = summarize_draft(x, force, min_length=0.3, fallback=(0.5, 0.8))
    assert not r.detected and not r.steady
    assert (r.x_start, r.x_end) == (0.5, 0.8) and r.trend == pytest.approx(500.0, rel=0.05)
    assert abs(r.trend) * r.length > r.draft_force_sd


def test_the_detector_stops_at_its_end_before_the_end_wall_rise():
    """Steady at 250 N from 0.5 m, then the bin's end wall pushes the draft up over the last
    0.2 m: over the whole record no tail is steady; up to x_end = 1.15 m the steady state
    starts at the end of the ramp and is reported there."""
    x = np.linspace(0.0, 1.32, 1321)
    draft = np.minimum(500.0 * x, 250.0) + 8.0 * np.sin(2 * np.pi * x / 0.04)
    draft += np.where(x > 1.15, 400.0 * (x - 1.15), 0.0)
    force = np.zeros((len(x), 3))
    force[:, 0] = -draft
    with pytest.raises(InputError):
        find_steady_state_start(x, draft, window=0.1, min_length=0.3)
    r = summarize_draft(x, force, window=0.1, min_length=0.3, x_end=1.15, fallback=(0.85, 1.15))
    assert r.detected and r.steady and (r.x_start, r.x_end) == (pytest.approx(0.5), 1.15)
    assert r.draft_force == pytest.approx(250.0, abs=1.0)


def test_a_detector_end_beyond_the_record_ends_the_window_with_the_record():
    x, force = _record()
    r = summarize_draft(x, force, min_length=0.3, x_end=3.0)
    assert r.detected and r.x_end == pytest.approx(2.0)


def test_a_rise_and_a_fall_that_cancel_in_the_slope_are_not_a_steady_draft():
    # the 3.0 m demo-size bin's shape: a rise over 0.9-1.3 m, a plateau, a fall over the last
    # 0.4 m; from 0.8 m the two cancel in the least-squares slope, but not in the thirds' means
    x = np.linspace(0.0, 2.4, 4801)
    noise = 6.0 * np.sin(2 * np.pi * x / 0.013)
    draft = np.interp(x, [0, 0.1, 0.9, 1.3, 2.0, 2.4], [0, 240, 250, 285, 285, 250]) + noise
    with pytest.raises(InputError, match="hump"):
        find_steady_state_start(x, draft, window=0.1, min_length=0.3)
    assert find_steady_state_start(x, draft, window=0.1, min_length=0.3, x_end=2.0) == (
        pytest.approx(1.2, abs=1e-9)
    )
    force = np.zeros((len(x), 3))
    force[:, 0] = -draft
    hump = summarize_draft(x, force, zone=(0.8, 2.4))
    assert abs(hump.trend) * 1.6 <= hump.draft_force_sd  # the slope alone would pass it
    assert not hump.steady
