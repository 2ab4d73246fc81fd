"""Draft force: sign convention, steady-state detection and the mean ± SD in the collection zone.

Sign convention: ``force`` is the force the soil exerts on the tool, N, in the bin axes. The tool
travels along +x (``travel_direction=+1``) or −x (−1); the draft is the component of that force
against the travel direction, ``draft = −travel_direction · F_x``, positive when the soil resists.

The paper reports the mean draft "during the stable fluctuation phase" (its section 3.4.1), so a
draft is only called steady when its collection window has no trend and no hump
(:func:`is_steady`): the least-squares slope of the draft against travel over the window, times
the window's length, must stay below the draft's standard deviation there (a trend smaller than
the fluctuation), **and** the means of the window's three thirds (by travel) must lie within one
standard deviation of each other (a rise followed by a fall has no slope but fails this), and
the window must be at least ``min_length`` long. The detector takes the longest such window
that ends with the record (:func:`find_steady_state_start`). A record that keeps climbing has
none: its draft is then reported over a fallback zone with ``steady = False`` and its trend,
never as a steady draft.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from soilbin.analysis.frames import check_array
from soilbin.errors import InputError


@dataclass(frozen=True)
class DraftResult:
    """Steady-state draft.

    Attributes
    ----------
    draft_force : float, N — mean draft over the collection zone.
    draft_force_sd : float, N — sample standard deviation (ddof = 1) over the same samples.
    x_start, x_end : float, m — the collection zone (tool x positions) actually used.
    sample_count : int — samples inside the zone.
    detected : bool — True when ``x_start`` came from the steady-state detector.
    trend : float, N/m — least-squares slope of the draft against travel over the zone.
    steady : bool — no significant trend (``|trend| × length < SD``) over a zone at least the
        required length (see the module notes).
    """

    draft_force: float
    draft_force_sd: float
    x_start: float
    x_end: float
    sample_count: int
    detected: bool
    trend: float = 0.0
    steady: bool = True

    @property
    def length(self) -> float:
        """Length of the collection zone, m."""
        return abs(self.x_end - self.x_start)


def compute_draft_series(force, travel_direction: int = 1) -> np.ndarray:
    """Draft at every sample from the soil's force on the tool.

    Parameters
    ----------
    force : (T, 3) array, N — force of the soil on the tool.
    travel_direction : {+1, −1} — the sign of the tool's x velocity.

    Returns
    -------
    (T,) array, N — positive where the soil resists the motion.

    Examples
    --------
    >>> compute_draft_series([[-800.0, 5.0, 120.0]])
    array([800.])
    """
    f = check_array("force", force, (-1, 3))
    if travel_direction not in (1, -1):
        raise InputError("travel_direction", travel_direction, "+1 or -1")
    return -travel_direction * f[:, 0]


def find_steady_state_start(
    tool_x, draft, window: float, min_length: float = 0.0, x_end: float | None = None
) -> float:
    """Tool position from which the draft is steady: the start of the longest tail of the
    record without a significant trend.

    Rule: the record (up to ``x_end``) is cut at every ``window`` metres of tool travel; the
    steady state starts at the first cut from which the rest of the record, at least
    ``min_length`` long and at least two windows, is steady by :func:`is_steady` (no trend, no
    hump).

    Parameters
    ----------
    tool_x : (T,) array, m — tool position, increasing or decreasing monotonically.
    draft : (T,) array, N.
    window : float, m — spacing of the candidate starts (e.g. 0.1 m).
    min_length : float, m — shortest steady tail.
    x_end : float, optional, m — ignore samples beyond this tool position.

    Returns
    -------
    float, m — where the steady tail begins.

    Raises
    ------
    InputError
        When no tail is steady (the draft climbs or falls to the end, or the record is short).

    Examples
    --------
    >>> x = np.linspace(0.0, 1.0, 1001)
    >>> draft = np.where(x < 0.3, 2000 * x, 600.0) + 5.0 * np.sin(2 * np.pi * x / 0.02)
    >>> round(find_steady_state_start(x, draft, window=0.1), 3)
    0.3
    """
    x, d = _check_series(tool_x, draft)
    if not window > 0:
        raise InputError("analysis.draft_window", window, "a positive length in m")
    travel = np.abs(x - x[0])
    if x_end is not None:
        keep = travel <= abs(x_end - x[0]) + 1e-12
        travel, d, x = travel[keep], d[keep], x[keep]
    total = travel[-1]
    k = 0
    while total - k * window >= max(min_length, 2 * window) - 1e-12:
        tail = travel >= k * window - 1e-12
        if tail.sum() >= 3 and is_steady(travel[tail], d[tail]):
            return float(x[np.argmax(tail)])
        k += 1
    raise InputError(
        "analysis.draft_min_length", min_length,
        "a length over which the draft has no trend or hump (none found: the draft climbs "
        "or falls to the end of the record)",
    )  # fmt: skip


def summarize_draft(
    tool_x,
    force,
    *,
    zone: tuple[float, float] | None = None,
    window: float = 0.1,
    x_end: float | None = None,
    travel_direction: int = 1,
    min_length: float = 0.0,
    fallback: tuple[float, float] | None = None,
) -> DraftResult:
    """Mean and SD of the draft over the steady-state collection zone, with its trend.

    Parameters
    ----------
    tool_x : (T,) array, m — tool position per sample.
    force : (T, 3) array, N — soil force on the tool (see the module's sign convention).
    zone : (x_start, x_end), optional, m — explicit collection zone; overrides the detector.
    window : see :func:`find_steady_state_start` (used only when ``zone`` is None).
    x_end : float, optional, m — end of the automatic zone (default: end of the record).
    travel_direction : {+1, −1}.
    min_length : float, m — shortest zone a steady draft may be collected over.
    fallback : (x_start, x_end), optional, m — zone used when the detector finds no steady
        start (``detected`` is then False); without it that case raises.

    Returns
    -------
    DraftResult

    Examples
    --------
    >>> x = np.linspace(0.0, 1.0, 101)
    >>> force = np.zeros((101, 3)); force[:, 0] = -np.where(x < 0.5, 0.0, 800.0)
    >>> r = summarize_draft(x, force, zone=(0.5, 1.0))
    >>> r.draft_force, r.steady
    (800.0, True)
    >>> force[:, 0] = -1000.0 * x                       # climbing all the way
    >>> r = summarize_draft(x, force, zone=(0.5, 1.0))
    >>> round(r.trend), r.steady
    (1000, False)
    """
    draft = compute_draft_series(force, travel_direction)
    x, draft = _check_series(tool_x, draft)
    detected = zone is None
    if detected:
        try:
            start = find_steady_state_start(x, draft, window, min_length, x_end)
            beyond = x_end is None or abs(x_end - x[0]) >= abs(x[-1] - x[0])
            end = float(x[-1]) if beyond else float(x_end)  # never past the record's end
        except InputError:
            if fallback is None:
                raise
            detected = False
            start, end = float(fallback[0]), float(fallback[1])
    else:
        if len(zone) != 2:
            raise InputError("zone", zone, "a pair (x_start, x_end) in m")
        start, end = float(zone[0]), float(zone[1])
    lo, hi = min(start, end), max(start, end)
    inside = (x >= lo - 1e-12) & (x <= hi + 1e-12)
    if inside.sum() < 2:
        raise InputError("zone", (start, end), "a range holding at least two force samples")
    sample = draft[inside]
    sd = float(np.std(sample, ddof=1))
    trend = measure_draft_trend(x[inside], sample)
    steady = is_steady(x[inside], sample) and hi - lo >= min_length - 1e-12
    return DraftResult(
        draft_force=float(np.mean(sample)),
        draft_force_sd=sd,
        x_start=start,
        x_end=end,
        sample_count=int(inside.sum()),
        detected=detected,
        trend=trend,
        steady=steady,
    )


def is_steady(tool_x, draft) -> bool:
    """Whether a stretch of draft has neither a trend nor a hump (see the module notes).

    Steady: ``|trend| × length ≤ SD`` (least-squares slope against travel, the stretch's
    length, the sample standard deviation) and the means of the stretch's three thirds by
    travel span at most one SD.

    Parameters
    ----------
    tool_x : (T,) array, m — tool position, monotonic.
    draft : (T,) array, N.

    Returns
    -------
    bool

    Examples
    --------
    Noise about a level, a ramp, and a rise-and-fall without a net slope:

    >>> x = np.linspace(0.0, 0.6, 601)
    >>> noise = 8.0 * np.sin(2 * np.pi * x / 0.013)
    >>> is_steady(x, 280.0 + noise), is_steady(x, 250.0 + 100.0 * x + noise)
    (True, False)
    >>> is_steady(x, 280.0 - 120.0 * np.abs(x - 0.3) + noise)
    False
    """
    x = np.asarray(tool_x, float)
    d = np.asarray(draft, float)
    if len(d) < 3:
        return False
    sd = float(np.std(d, ddof=1))
    length = abs(float(x[-1] - x[0]))
    if abs(measure_draft_trend(x, d)) * length > sd:
        return False
    third = np.minimum((3.0 * np.abs(x - x[0]) / max(length, 1e-300)).astype(int), 2)
    means = [d[third == k].mean() for k in range(3) if np.any(third == k)]
    return bool(np.ptp(means) <= sd)


def measure_draft_trend(tool_x, draft) -> float:
    """Least-squares slope of the draft against the tool position, N/m.

    Examples
    --------
    >>> round(measure_draft_trend([0.0, 0.1, 0.2], [100.0, 150.0, 200.0]), 6)
    500.0
    """
    x = np.asarray(tool_x, float)
    d = np.asarray(draft, float)
    if len(x) < 2 or np.ptp(x) == 0:
        return 0.0
    xc = x - x.mean()
    return float(np.dot(xc, d - d.mean()) / np.dot(xc, xc))


def _check_series(tool_x, draft) -> tuple[np.ndarray, np.ndarray]:
    x = check_array("tool_x", tool_x, (-1,))
    d = check_array("draft", draft, (len(x),))
    if len(x) < 2:
        raise InputError("tool_x", f"{len(x)} samples", "at least two samples")
    step = np.diff(x)
    if not (np.all(step >= 0) or np.all(step <= 0)):
        raise InputError("tool_x", "non-monotonic positions", "monotonic tool positions in m")
    return x, d
