"""Load-cell channels → net horizontal draft force, its steady state and replicate statistics.

The paper (section 2.7) hitched the shank through three S-shaped load cells and took the net
draft as the sum of the horizontal components of the three cell forces. Here each channel ``i``
reads an axial force ``F_i`` (N) along a cell axis inclined ``θ_i`` degrees from the horizontal
travel direction (x), so the net draft is ``F_d = Σ F_i cos θ_i``.

File layout (CSV, SI units)::

    # SYNTHETIC EXAMPLE: not measured data
    # angles_deg = 0, 20, 45
    replicate,time,cell_1,cell_2,cell_3
    1,0.00,12.1,10.3,8.0
    ...

``time`` is in s, every other column except ``replicate`` (or ``pass``) is a load-cell channel
in N, in the order of ``angles_deg``. The replicate column is optional.

Automatic steady-state window (per pass), used when no explicit time range is given:

1. the *central portion* is the middle half of the pass duration,
   ``[t0 + T/4, t0 + 3T/4]``; the reference level is the median draft there and the reference
   spread ``σ`` is ``1.4826 × MAD`` there (a robust standard deviation);
2. the draft is smoothed by a centred running median over ``smoothing_fraction`` of the pass
   samples (an odd count, at least one);
3. the window runs from the first to the last sample whose smoothed draft lies within
   ``tolerance_sd × σ`` of the reference level.

This trims the entry ramp (tool entering the soil) and the exit ramp (tool lifted) while keeping
every fluctuation between them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import ndimage

from soilbin.errors import InputError
from soilbin.field.files import parse_number_list, read_field_csv
from soilbin.stats import ReplicateSummary, summarize_replicates

TIME_COLUMN = "time"
REPLICATE_COLUMNS = ("replicate", "pass")


@dataclass(frozen=True)
class DraftAnalysis:
    """Net draft of one load-cell file.

    Attributes
    ----------
    series : pandas.DataFrame
        ``replicate``, ``time`` (s), ``draft_force`` (N) and ``steady`` (bool: inside the window).
    passes : pandas.DataFrame
        One row per pass: ``replicate``, ``start``, ``end`` (s), ``n_samples``, ``draft_mean``,
        ``draft_sd`` (N, over the steady samples) and ``draft_cv_percent``.
    summary : ReplicateSummary
        Statistics of the per-pass steady means (N); ``n`` is the number of passes.
    angles_deg : tuple of float
        Mounting angle of each channel from the horizontal travel direction (degrees).
    window_rule : str
        ``"explicit"`` or ``"automatic"``.
    """

    series: pd.DataFrame
    passes: pd.DataFrame
    summary: ReplicateSummary
    angles_deg: tuple[float, ...]
    window_rule: str


def compute_net_draft(forces: np.ndarray, angles_deg: Sequence[float]) -> np.ndarray:
    """Net horizontal draft: the sum of the horizontal components of the load-cell forces.

    Parameters
    ----------
    forces : (n_samples, n_cells) array_like
        Axial force of each load cell (N).
    angles_deg : sequence of float, length n_cells
        Angle of each cell axis from the horizontal travel direction (degrees).

    Returns
    -------
    (n_samples,) ndarray
        ``Σ_i F_i cos θ_i`` (N).

    Examples
    --------
    >>> compute_net_draft([[100.0, 200.0, 300.0]], [0.0, 60.0, 90.0]).round(6).tolist()
    [200.0]
    """
    forces = np.atleast_2d(np.asarray(forces, dtype=float))
    angles = np.asarray(angles_deg, dtype=float).ravel()
    if angles.size != forces.shape[1]:
        raise InputError("angles_deg", list(angles), f"{forces.shape[1]} angles, one per channel")
    if not np.all(np.isfinite(angles)) or np.any(np.abs(angles) > 180.0):
        raise InputError("angles_deg", list(angles), "finite angles in [-180, 180] degrees")
    return forces @ np.cos(np.radians(angles))


def find_steady_window(
    time: np.ndarray,
    draft_force: np.ndarray,
    tolerance_sd: float = 2.0,
    smoothing_fraction: float = 0.05,
) -> tuple[float, float]:
    """Find the steady-state time window of one pass by trimming start and end transients.

    The rule is described in the module docstring: reference level and robust spread from the
    middle half of the pass, a running-median smoothing, and the first and last smoothed samples
    within ``tolerance_sd`` robust SDs of the reference.

    Parameters
    ----------
    time : (n,) array_like
        Sample times (s), increasing.
    draft_force : (n,) array_like
        Net draft (N).
    tolerance_sd : float
        Half-width of the acceptance band in robust SDs (> 0).
    smoothing_fraction : float
        Running-median length as a fraction of the samples, in [0, 0.5].

    Returns
    -------
    (start, end) : tuple of float
        Window limits (s), inclusive.

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> f = np.clip(np.minimum(t, 10.0 - t) * 500.0, 0.0, 1000.0)  # 2 s ramps, 1000 N plateau
    >>> find_steady_window(t, f)
    (2.0, 8.0)
    """
    time = np.asarray(time, dtype=float)
    draft = np.asarray(draft_force, dtype=float)
    if tolerance_sd <= 0:
        raise InputError("tolerance_sd", tolerance_sd, "> 0")
    if not 0.0 <= smoothing_fraction <= 0.5:
        raise InputError("smoothing_fraction", smoothing_fraction, "in [0, 0.5]")
    if time.size < 4 or time.shape != draft.shape:
        raise InputError("samples", int(time.size), "at least 4 (time, draft) samples per pass")
    if np.any(np.diff(time) <= 0):
        raise InputError("time", "not increasing", "strictly increasing within each pass")
    t0, duration = time[0], time[-1] - time[0]
    central = (time >= t0 + 0.25 * duration) & (time <= t0 + 0.75 * duration)
    reference = float(np.median(draft[central]))
    spread = 1.4826 * float(np.median(np.abs(draft[central] - reference)))
    band = tolerance_sd * spread if spread > 0 else 1e-9 * max(abs(reference), 1.0)
    size = max(1, round(smoothing_fraction * time.size) // 2 * 2 + 1)
    smoothed = ndimage.median_filter(draft, size=size, mode="nearest")
    inside = np.flatnonzero(np.abs(smoothed - reference) <= band)
    return float(time[inside[0]]), float(time[inside[-1]])


def analyze_draft(
    table: pd.DataFrame,
    angles_deg: Sequence[float],
    window: tuple[float, float] | None = None,
    tolerance_sd: float = 2.0,
    confidence: float = 0.95,
) -> DraftAnalysis:
    """Net draft time series, steady-state statistics per pass and across passes.

    Parameters
    ----------
    table : pandas.DataFrame
        Columns ``time`` (s), optional ``replicate`` or ``pass``, and one column per load cell
        (N) in the order of ``angles_deg``.
    angles_deg : sequence of float
        Mounting angle of each channel from the horizontal travel direction (degrees).
    window : (start, end) or None
        Explicit steady-state time range (s) applied to every pass; ``None`` for the automatic
        rule of :func:`find_steady_window`.
    tolerance_sd : float
        Band of the automatic rule, in robust SDs.
    confidence : float
        Confidence level of the across-pass interval.

    Returns
    -------
    DraftAnalysis

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> df = pd.DataFrame({"time": t, "a": 100.0, "b": 100.0, "c": 100.0})
    >>> result = analyze_draft(df, [0.0, 60.0, 60.0], window=(0.0, 1.0))
    >>> float(result.passes.loc[0, "draft_mean"])
    200.0
    """
    if TIME_COLUMN not in table.columns:
        raise InputError("columns", list(table.columns), f"a '{TIME_COLUMN}' column (s)")
    replicate_column = next((c for c in REPLICATE_COLUMNS if c in table.columns), None)
    channels = [c for c in table.columns if c not in (TIME_COLUMN, *REPLICATE_COLUMNS)]
    if not channels:
        raise InputError("columns", list(table.columns), "at least one load-cell channel")
    data = table[[*channels, TIME_COLUMN]]
    if not all(pd.api.types.is_numeric_dtype(data[c]) for c in data.columns):
        raise InputError("channels", channels, "numeric columns (N, and time in s)")
    if data.isna().to_numpy().any() or (replicate_column and table[replicate_column].isna().any()):
        raise InputError("samples", "missing values", "complete rows (no empty cells)")
    if window is not None and not window[0] < window[1]:
        raise InputError("window", window, "start < end (s)")
    draft = compute_net_draft(data[channels].to_numpy(), angles_deg)
    replicate = table[replicate_column].to_numpy() if replicate_column else np.ones(len(table))
    series = pd.DataFrame(
        {"replicate": replicate, "time": data[TIME_COLUMN].to_numpy(), "draft_force": draft}
    )
    steady = np.zeros(len(series), dtype=bool)
    rows = []
    for name, part in series.groupby("replicate", sort=False):
        t, f = part["time"].to_numpy(), part["draft_force"].to_numpy()
        start, end = window if window is not None else find_steady_window(t, f, tolerance_sd)
        mask = (t >= start) & (t <= end)
        if mask.sum() < 2:
            raise InputError("window", (start, end), f"a range holding >= 2 samples of pass {name}")
        steady[part.index.to_numpy()[mask]] = True
        pass_stats = summarize_replicates(f[mask], confidence)
        rows.append(
            {
                "replicate": name,
                "start": float(t[mask][0]),
                "end": float(t[mask][-1]),
                "n_samples": int(mask.sum()),
                "draft_mean": pass_stats.mean,
                "draft_sd": pass_stats.sd,
                "draft_cv_percent": pass_stats.cv_percent,
            }
        )
    series["steady"] = steady
    passes = pd.DataFrame(rows)
    summary = summarize_replicates(passes["draft_mean"].to_numpy(), confidence)
    rule = "explicit" if window is not None else "automatic"
    return DraftAnalysis(series, passes, summary, tuple(float(a) for a in angles_deg), rule)


def analyze_draft_file(
    path: str | Path,
    angles_deg: Sequence[float] | None = None,
    window: tuple[float, float] | None = None,
    tolerance_sd: float = 2.0,
    confidence: float = 0.95,
) -> DraftAnalysis:
    """Read a load-cell CSV file and run :func:`analyze_draft` on it.

    The mounting angles come from *angles_deg* or, if ``None``, from the file's
    ``# angles_deg = ...`` header line.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "d.csv")
    >>> _ = open(p, "w").write("# angles_deg = 0, 0, 0\\ntime,a,b,c\\n0,1,2,3\\n1,1,2,3\\n")
    >>> float(analyze_draft_file(p, window=(0, 1)).summary.mean)
    6.0
    """
    loaded = read_field_csv(path)
    if angles_deg is None:
        if "angles_deg" not in loaded.metadata:
            raise InputError("angles_deg", None, "given as an option or a '# angles_deg =' line")
        angles_deg = parse_number_list(loaded.metadata["angles_deg"], "angles_deg")
    return analyze_draft(loaded.table, angles_deg, window, tolerance_sd, confidence)
