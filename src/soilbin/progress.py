"""Progress of long jobs where nobody watches a terminal: one line at a fixed interval.

On a terminal soilbin draws rich progress bars; with its output going to a file, a pipe or a
batch system's log, it writes instead, every ``interval`` seconds of wall time (30 s by
default, or ``SOILBIN_PROGRESS_INTERVAL``), one line to stderr: the stage, how far it is, the
speed and the time left, e.g. ::

    soilbin: tool pass: t = 0.412 of 1.580 s (26 %), 11.8 M particle-steps/s, ETA 0:07:41

``--quiet`` (``progress=False``) silences both.

A study's workers write the lines of the bed or run each is busy with, named by its id
(:func:`study_task`), beside the study's own count of runs done; on a terminal they stay
quiet under the study's bar.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterator

DEFAULT_INTERVAL = 30.0
_TASK: dict = {"name": None, "lines": False}


def progress_interval() -> float:
    """Seconds between progress lines (``SOILBIN_PROGRESS_INTERVAL``, default 30).

    Examples
    --------
    >>> progress_interval() > 0
    True
    """
    try:
        value = float(os.environ.get("SOILBIN_PROGRESS_INTERVAL", DEFAULT_INTERVAL))
    except ValueError:
        value = DEFAULT_INTERVAL
    return value if value > 0 else DEFAULT_INTERVAL


def format_duration(seconds: float) -> str:
    """``H:MM:SS`` of a duration in s (``?`` when unknown).

    Examples
    --------
    >>> format_duration(3725.4)
    '1:02:05'
    """
    if not seconds >= 0 or seconds == float("inf"):
        return "?"
    s = round(seconds)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


@contextlib.contextmanager
def study_task(name: str, lines: bool) -> Iterator[None]:
    """Within the block, one study task (a bed or a run called *name*) runs in this process:
    its progress lines, if *lines*, carry the name (:func:`task_progress`).

    Examples
    --------
    >>> with study_task("bed 0b96f6bd", lines=True):
    ...     task_progress() is None, ProgressLines("settling bed").label
    (True, 'bed 0b96f6bd: settling bed')
    >>> task_progress()
    False
    """
    before = dict(_TASK)
    _TASK.update(name=name, lines=bool(lines))
    try:
        yield
    finally:
        _TASK.update(before)


def task_progress() -> bool | None:
    """The ``progress`` a study's bed or run function passes on: ``None`` (progress lines,
    where stderr is not a terminal) inside a :func:`study_task` that writes them, else
    ``False`` (silent).

    Examples
    --------
    >>> task_progress()
    False
    """
    return None if _TASK["lines"] else False


class ProgressLines:
    """Writes a progress line at most every ``interval`` s of wall time.

    Parameters
    ----------
    label : str
        The stage, e.g. ``"settling bed"`` (after the study task's name, within a
        :func:`study_task`).
    interval : float, optional
        s of wall time between lines (default :func:`progress_interval`).
    stream : file, optional
        Where to write (default ``sys.stderr``).

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> lines = ProgressLines("tool pass", interval=0.0, stream=out)
    >>> lines.update("t = 0.5 of 1 s", 0.5)
    >>> out.getvalue().startswith("soilbin: tool pass: t = 0.5 of 1 s (50 %)")
    True
    """

    def __init__(self, label: str, interval: float | None = None, stream=None):
        self.label = label if _TASK["name"] is None else f"{_TASK['name']}: {label}"
        self.interval = progress_interval() if interval is None else float(interval)
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.perf_counter()
        self.last = self.start

    def update(
        self,
        done: str,
        fraction: float,
        rate: str = "",
        force: bool = False,
        left: float | None = None,
        bound: bool = False,
    ) -> None:
        """Write the line *done* (what is done, in the stage's words) with the *fraction*
        done (0–1), an optional *rate*, and the time left (*left*, s of wall time, or else
        estimated from the fraction done since this object began; with *bound*, an upper
        bound: a stage that ends when a condition holds), if one is due (or *force*)."""
        now = time.perf_counter()
        if not force and now - self.last < self.interval:
            return
        self.last = now
        if left is None:
            elapsed = now - self.start
            left = elapsed * (1.0 - fraction) / fraction if fraction > 0 else float("inf")
        parts = [f"{done} ({100.0 * fraction:.0f} %)"]
        if rate:
            parts.append(rate)
        parts.append(f"ETA {'at most ' if bound else ''}{format_duration(left)}")
        self.stream.write(f"soilbin: {self.label}: " + ", ".join(parts) + "\n")
        self.stream.flush()
