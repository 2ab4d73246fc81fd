"""Operating speed from timing the tractor over a fixed travel distance (paper: 50 m)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from soilbin.errors import InputError
from soilbin.stats import ReplicateSummary, summarize_replicates


def compute_operating_speed(
    distance: float, times: float | Sequence[float], confidence: float = 0.95
) -> ReplicateSummary:
    """Operating speed ``distance / time`` of each timed run and their statistics (m/s).

    Parameters
    ----------
    distance : float
        Timed travel distance (m), > 0.
    times : float or sequence of float
        Time taken over *distance* in each run (s), each > 0.
    confidence : float
        Confidence level of the interval over runs.

    Returns
    -------
    ReplicateSummary
        Statistics of the per-run speeds (m/s).

    Examples
    --------
    >>> round(compute_operating_speed(50.0, 37.3).mean, 3)
    1.34
    """
    if not np.isfinite(distance) or distance <= 0:
        raise InputError("distance", distance, "> 0 (m)")
    t = np.atleast_1d(np.asarray(times, dtype=float))
    if t.size == 0 or not np.all(np.isfinite(t)) or np.any(t <= 0):
        raise InputError("time", t.tolist(), "one or more times > 0 (s)")
    return summarize_replicates(distance / t, confidence)
