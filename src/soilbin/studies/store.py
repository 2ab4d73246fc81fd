"""The results store: ``DIR/study.sqlite``, an index of every run of a study.

Tables
------
``runs``
    One row per run: ``id``, ``name``, ``bed_id`` (null in a study without beds),
    ``parameters`` (JSON), ``scenario`` (JSON), one column per axis (named by the axis key,
    e.g. ``"tool.rake_angle_deg"``), ``status`` (``pending``, ``running``, ``done``,
    ``failed``), ``current`` (1 when the run belongs to the study file last run into this
    folder), ``attempts``, ``started`` and ``finished`` (ISO 8601, UTC), ``duration_s`` (s),
    ``error`` (traceback text of a failed run) and ``metrics`` (JSON, as the run function
    returned them).
``metrics``
    The numeric metrics in long form: ``run_id``, ``metric`` (nested keys joined by dots),
    ``value``.
``beds``
    One row per prepared bed: ``id``, ``parameters`` (JSON), ``status``, timings, ``error``.
``study``
    Key/value facts about the study: its name, axes and baseline (JSON).

Only the client process writes to the store; Dask workers return their results to it.
The file can be read with any SQLite client, e.g. ``pandas.read_sql("select * from runs", con)``.
"""

from __future__ import annotations

import json
import math
import sqlite3
from collections.abc import Iterable, Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pandas as pd

from soilbin.studies.spec import Study, canonical_json

STORE_NAME = "study.sqlite"
STATUSES = ("pending", "running", "done", "failed")

_SCHEMA = """
create table if not exists study (key text primary key, value text not null);
create table if not exists runs (
    id text primary key,
    name text not null,
    bed_id text,
    parameters text not null,
    scenario text not null,
    status text not null default 'pending',
    current integer not null default 1,
    attempts integer not null default 0,
    started text,
    finished text,
    duration_s real,
    error text,
    metrics text
);
create table if not exists metrics (
    run_id text not null references runs(id),
    metric text not null,
    value real,
    primary key (run_id, metric)
);
create table if not exists beds (
    id text primary key,
    parameters text not null,
    status text not null default 'pending',
    started text,
    finished text,
    duration_s real,
    error text
);
"""


def format_timestamp(seconds: float | None) -> str | None:
    """Format a POSIX time (s) as an ISO 8601 UTC timestamp.

    Examples
    --------
    >>> format_timestamp(0.0)
    '1970-01-01T00:00:00.000000+00:00'
    """
    if seconds is None:
        return None
    return datetime.fromtimestamp(seconds, tz=UTC).isoformat(timespec="microseconds")


def flatten_metrics(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, float]:
    """Flatten nested metrics to dotted keys, keeping numbers only (booleans and lists dropped).

    Examples
    --------
    >>> flatten_metrics({"draft_force": 834.0, "furrow": {"width": 0.31}, "note": "ok"})
    {'draft_force': 834.0, 'furrow.width': 0.31}
    """
    flat: dict[str, float] = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten_metrics(value, prefix=f"{name}."))
        elif isinstance(value, int | float) and not isinstance(value, bool):
            flat[name] = float(value)
    return flat


def _column_value(value: Any) -> Any:
    if isinstance(value, str | int | float) and not isinstance(value, bool):
        return value
    return canonical_json(value)


def _quote(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


class ResultsStore:
    """The SQLite index of a study's runs, beds and metrics.

    Parameters
    ----------
    path : str or Path
        The database file, or a study folder (then ``folder/study.sqlite``).

    Examples
    --------
    >>> import tempfile
    >>> from soilbin.studies.spec import expand_study
    >>> study = expand_study({"base": {"tool": {"depth": 0.2}}, "axes": {"tool.depth": [0.1]}})
    >>> with ResultsStore(tempfile.mkdtemp()) as store:
    ...     store.register_study(study)
    ...     store.status_counts()
    {'pending': 1, 'running': 0, 'done': 0, 'failed': 0}
    """

    def __init__(self, path: str | Path):
        path = Path(path)
        if path.is_dir():
            path = path / STORE_NAME
        self.path = path
        self._connection = sqlite3.connect(path, timeout=30.0)
        self._connection.row_factory = sqlite3.Row
        self._connection.executescript(_SCHEMA)

    def close(self) -> None:
        """Close the database connection."""
        self._connection.close()

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # -- writing ---------------------------------------------------------------------------

    def register_study(self, study: Study) -> None:
        """Add the study's runs and beds (new ones as pending) and mark them as current.

        Rows of runs that are no longer in the study are kept, with ``current = 0``.
        """
        con = self._connection
        with con:
            facts = {
                "name": study.name,
                "axes": canonical_json(list(study.axes)),
                "baseline": canonical_json(study.baseline),
            }
            con.executemany("insert or replace into study values (?, ?)", facts.items())
            existing = {row[1] for row in con.execute("pragma table_info(runs)")}
            for key in study.axes:
                if key not in existing:
                    con.execute(f"alter table runs add column {_quote(key)}")
            con.execute("update runs set current = 0")
            for run in study.runs:
                con.execute(
                    "insert into runs (id, name, bed_id, parameters, scenario) "
                    "values (?, ?, ?, ?, ?) on conflict(id) do update set "
                    "name = excluded.name, parameters = excluded.parameters, current = 1",
                    (
                        run.id,
                        run.name,
                        run.bed_id,
                        canonical_json(run.parameters),
                        canonical_json(run.scenario),
                    ),
                )
                for key, value in run.parameters.items():
                    con.execute(
                        f"update runs set {_quote(key)} = ? where id = ?",
                        (_column_value(value), run.id),
                    )
            con.executemany(
                "insert or ignore into beds (id, parameters) values (?, ?)",
                [(bed.id, canonical_json(bed.parameters)) for bed in study.beds.values()],
            )

    def mark_pending(self, run_ids: Iterable[str]) -> None:
        """Set the runs back to pending (to be run, or run again)."""
        with self._connection as con:
            con.executemany(
                "update runs set status = 'pending' where id = ?", [(i,) for i in run_ids]
            )

    def mark_running(self, run_id: str, started: float) -> None:
        """Record that a pending run started at POSIX time *started* (s)."""
        with self._connection as con:
            con.execute(
                "update runs set status = 'running', started = ?, attempts = attempts + 1 "
                "where id = ? and status = 'pending'",
                (format_timestamp(started), run_id),
            )

    def record_run(self, run_id: str, result: Mapping[str, Any]) -> None:
        """Record a finished run.

        Parameters
        ----------
        run_id : str
        result : mapping
            ``status`` (``done`` or ``failed``), ``started`` and ``finished`` (POSIX s),
            ``metrics`` (dict, for a done run) and ``error`` (text, for a failed one).
        """
        started, finished = result.get("started"), result.get("finished")
        duration = None if started is None or finished is None else finished - started
        metrics = result.get("metrics")
        with self._connection as con:
            con.execute(
                "update runs set status = ?, started = coalesce(?, started), finished = ?, "
                "duration_s = ?, error = ?, metrics = ?, "
                "attempts = max(attempts, 1) where id = ?",
                (
                    result["status"],
                    format_timestamp(started),
                    format_timestamp(finished),
                    duration,
                    result.get("error"),
                    None if metrics is None else json.dumps(metrics, sort_keys=True),
                    run_id,
                ),
            )
            con.execute("delete from metrics where run_id = ?", (run_id,))
            if metrics is not None:
                con.executemany(
                    "insert into metrics values (?, ?, ?)",
                    [
                        (run_id, name, None if math.isnan(value) else value)
                        for name, value in flatten_metrics(metrics).items()
                    ],
                )

    def record_bed(self, bed_id: str, result: Mapping[str, Any]) -> None:
        """Record a bed preparation result (``status``, ``started``, ``finished``, ``error``)."""
        started, finished = result.get("started"), result.get("finished")
        duration = None if started is None or finished is None else finished - started
        with self._connection as con:
            con.execute(
                "update beds set status = ?, started = ?, finished = ?, duration_s = ?, "
                "error = ? where id = ?",
                (
                    result["status"],
                    format_timestamp(started),
                    format_timestamp(finished),
                    duration,
                    result.get("error"),
                    bed_id,
                ),
            )

    # -- reading ---------------------------------------------------------------------------

    def study_facts(self) -> dict[str, Any]:
        """Return the study's ``name``, ``axes`` (list) and ``baseline`` (dict)."""
        rows = self._connection.execute("select key, value from study").fetchall()
        facts = {row["key"]: row["value"] for row in rows}
        return {
            "name": facts.get("name"),
            "axes": json.loads(facts.get("axes", "[]")),
            "baseline": json.loads(facts.get("baseline", "{}")),
        }

    def run_statuses(self) -> dict[str, str]:
        """Return run id → status for the current runs."""
        rows = self._connection.execute("select id, status from runs where current = 1")
        return {row["id"]: row["status"] for row in rows}

    def status_counts(self) -> dict[str, int]:
        """Count the current runs by status."""
        counts = dict.fromkeys(STATUSES, 0)
        for status in self.run_statuses().values():
            counts[status] += 1
        return counts

    def runs_frame(self, current_only: bool = True) -> pd.DataFrame:
        """Return the ``runs`` table as a DataFrame (one row per run)."""
        query = "select * from runs" + (" where current = 1" if current_only else "")
        return pd.read_sql_query(query + " order by rowid", self._connection)

    def metrics_frame(self, current_only: bool = True) -> pd.DataFrame:
        """Return the numeric metrics of done runs in long form: run_id, metric, value."""
        query = (
            "select m.run_id, m.metric, m.value from metrics m join runs r on r.id = m.run_id "
            "where r.status = 'done'" + (" and r.current = 1" if current_only else "")
        )
        return pd.read_sql_query(query + " order by r.rowid, m.metric", self._connection)

    def beds_frame(self) -> pd.DataFrame:
        """Return the ``beds`` table as a DataFrame."""
        return pd.read_sql_query("select * from beds order by rowid", self._connection)
