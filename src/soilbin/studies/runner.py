"""Running a study: beds and runs as Dask tasks, results into the store, resumable.

Layout of a study folder ``DIR``::

    DIR/study.sqlite          the results store (see soilbin.studies.store)
    DIR/beds/<bed id>/        one prepared bed per distinct ``bed`` table, shared by its runs
                              (none in a study without beds)
    DIR/runs/<run id>/        one folder per run: run.json, metrics.json and what the run wrote
    DIR/runs/<run id>.failed/ the folder of a failed run's last attempt, with error.txt

A bed or run is written into a hidden ``.<id>.partial`` folder and renamed when complete
(:class:`soilbin.io.runfolder.RunFolder`, the one atomic run folder of soilbin), so a folder
under its final name is always complete. Running the same study into the same folder
again skips the done runs, recovers runs whose folder is complete but whose result the store
missed (the study was killed between the two), and runs the rest again, including those left
``running`` or ``failed`` by an earlier invocation — an interrupted bed preparation or pass
continues from the checkpoint it left in its ``.<id>.partial`` folder (on a Dask cluster such
beds and runs go first), so the study ends as an uninterrupted one would. A run whose function
refuses its input (raises
:class:`~soilbin.errors.InputError`) fails like any other and is also handed back to the
caller, in :attr:`StudyOutcome.refused`.

Where the runs execute
----------------------
``scheduler=None``
    A Dask distributed ``LocalCluster`` of *workers* processes, one thread each; every worker
    gets ``NUMBA_NUM_THREADS=1`` so that parallel kernels do not oversubscribe the cores.
``scheduler="synchronous"``
    Every task runs in the calling process, one after another (tests, debugging).
``scheduler="tcp://host:8786"``
    An existing Dask cluster. The study folder must be on a file system that every worker sees,
    and the worker environment should set ``NUMBA_NUM_THREADS`` to the threads given to each
    worker. On a batch system, start the cluster with dask-jobqueue, e.g. for SLURM::

        from dask_jobqueue import SLURMCluster     # or PBSCluster for PBS/Torque
        cluster = SLURMCluster(
            cores=1, processes=1, memory="8GB", walltime="04:00:00",
            job_script_prologue=["export NUMBA_NUM_THREADS=1"],
        )
        cluster.scale(jobs=32)                     # 32 batch jobs, one worker each
        run_study(study, "DIR", scheduler=cluster.scheduler_address)

    or from the command line, with the cluster kept alive in another session:
    ``soilbin study STUDY.toml --out DIR --scheduler tcp://host:8786``.

The store is written only by the calling (client) process; workers return their results.
"""

from __future__ import annotations

import contextlib
import copy
import importlib
import json
import logging
import os
import queue
import sys
import time
import traceback
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from soilbin.errors import InputError
from soilbin.io.runfolder import RunFolder, is_complete, partial_dir, plain_json
from soilbin.progress import study_task
from soilbin.studies.spec import Study, StudyRun
from soilbin.studies.store import ResultsStore

RunFunction = Callable[[dict, Path | None, Path], dict]
"""``run_function(scenario, bed_dir, run_dir) -> metrics`` (a JSON-serialisable dict);
``bed_dir`` is None in a study without beds."""
BedFunction = Callable[[dict, Path], None]
"""``prepare_bed_function(bed_params, bed_dir) -> None``: writes the prepared bed into bed_dir."""

SYNCHRONOUS = "synchronous"
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
_STARTED_TOPIC = "soilbin-study-run-started"
_POLL_S = 0.1


@dataclass(frozen=True)
class StudyOutcome:
    """What one invocation of :func:`run_study` did.

    Attributes
    ----------
    total : int
        Runs in the study.
    skipped : int
        Runs already done before this invocation (their folders complete).
    recovered : int
        Runs whose folder was complete but whose result the store had missed.
    done : int
        Runs completed by this invocation.
    failed : int
        Runs that failed in this invocation.
    refused : dict
        Run id → the :class:`~soilbin.errors.InputError` of each failed run whose function
        refused its input (it runs again next time, like every failed run).
    """

    total: int
    skipped: int
    recovered: int
    done: int
    failed: int
    refused: dict[str, InputError] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when no run failed."""
        return self.failed == 0


def resolve_function(dotted: str, field: str) -> Callable[..., Any]:
    """Import a function from a dotted name ``package.module:function`` (or ``...module.function``).

    Raises
    ------
    InputError
        If the module cannot be imported or has no such callable.

    Examples
    --------
    >>> resolve_function("json:dumps", "runner") is json.dumps
    True
    """
    module_name, sep, attribute = dotted.partition(":")
    if not sep:
        module_name, _, attribute = dotted.rpartition(".")
    try:
        function = getattr(importlib.import_module(module_name), attribute)
    except (ImportError, AttributeError, ValueError) as exc:
        raise InputError(
            field, dotted, f"an importable 'package.module:function' ({exc})"
        ) from None
    if not callable(function):
        raise InputError(field, dotted, "a callable")
    return function


def run_study(
    study: Study,
    out_dir: str | Path,
    run_function: RunFunction | str | None = None,
    prepare_bed_function: BedFunction | str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    threads: int = 1,
) -> StudyOutcome:
    """Run every run of *study* that is not done yet, into *out_dir*.

    Parameters
    ----------
    study : Study
        From :func:`soilbin.studies.spec.load_study`.
    out_dir : str or Path
        The study folder (created if missing); see the module docstring for its layout.
    run_function, prepare_bed_function : callable or str, optional
        The functions, or their dotted names; default: the study's ``runner`` and
        ``bed_preparer`` (None in a study without beds: its runs get no bed folder).
        Resolved here, before anything runs.
    workers : int, optional
        Worker processes of the local cluster (default: the number of CPUs).
    scheduler : str, optional
        ``None`` for a local cluster, ``"synchronous"`` to run in this process, or the
        address of an existing Dask scheduler.
    progress : bool
        Show the runs done, running and failed: a bar on a terminal; elsewhere a line every
        30 s, beside which each worker writes the progress lines of the bed or run it is busy
        with, named by its id (:func:`soilbin.progress.study_task`).
    threads : int
        Engine threads of each worker of the local cluster (default 1: one per core with as
        many workers as cores; a paper-size study may rather take one worker of all cores).

    Returns
    -------
    StudyOutcome

    Raises
    ------
    InputError
        For unresolvable functions or conflicting *workers*/*scheduler*.

    Examples
    --------
    >>> import tempfile
    >>> from soilbin.studies.spec import expand_study
    >>> study = expand_study({"base": {"tool": {"depth": 0.2}, "bed": {"seed": 0}},
    ...                       "axes": {"tool.depth": [0.1, 0.2], "seeds": [1]}})
    >>> def prepare(bed, bed_dir): pass
    >>> def run(scenario, bed_dir, run_dir):
    ...     return {"draft_force": 4000 * scenario["tool"]["depth"]}
    >>> outcome = run_study(study, tempfile.mkdtemp(), run, prepare, scheduler="synchronous")
    >>> outcome.done, outcome.failed
    (2, 0)
    """
    if workers is not None and scheduler is not None:
        raise InputError("workers", workers, "left out when a scheduler is given")
    if workers is not None and workers < 1:
        raise InputError("workers", workers, "a positive number of worker processes")
    if threads < 1:
        raise InputError("threads", threads, "a positive number of engine threads per worker")
    run_function = _as_function(run_function or study.runner, "runner")
    prepare_bed_function = _as_function(prepare_bed_function or study.bed_preparer, "bed_preparer")
    out_dir = Path(out_dir)
    runs_root, beds_root = out_dir / "runs", out_dir / "beds"
    runs_root.mkdir(parents=True, exist_ok=True)
    if study.beds:
        beds_root.mkdir(exist_ok=True)

    with ResultsStore(out_dir) as store:
        store.register_study(study)
        statuses = store.run_statuses()
        skipped = recovered = 0
        to_run: list[StudyRun] = []
        for run in study.runs:
            folder = runs_root / run.id
            if is_complete(folder, "metrics.json"):
                if statuses[run.id] == "done":
                    skipped += 1
                else:
                    store.record_run(run.id, _read_folder_result(folder))
                    recovered += 1
            else:
                to_run.append(run)
        store.mark_pending(run.id for run in to_run)
        tracker = _Tracker(store, total=len(study.runs), already=skipped + recovered)
        lines = bool(progress) and not sys.stderr.isatty()
        work = _Work(study, to_run, runs_root, beds_root, run_function, prepare_bed_function,
                     tracker, lines)  # fmt: skip
        with _progress_display(tracker, progress):
            if scheduler == SYNCHRONOUS:
                _run_in_process(work)
            else:
                _run_on_dask(work, workers, scheduler, threads)
    return StudyOutcome(
        total=len(study.runs),
        skipped=skipped,
        recovered=recovered,
        done=tracker.done,
        failed=tracker.failed,
        refused=tracker.refused,
    )


# -- tasks (they run on workers: no store access here) ------------------------------------


def prepare_bed_task(
    prepare_bed_function: BedFunction,
    bed_id: str,
    parameters: dict,
    beds_root: Path,
    progress_lines: bool = False,
) -> dict[str, Any]:
    """Prepare one bed into ``beds_root/bed_id`` unless it is already complete (with
    *progress_lines*, the preparation's progress lines named ``bed <id>``). Its ``bed.json``
    holds the bed's id and parameters, and under ``report`` the report the preparer wrote
    there (:func:`soilbin.experiments.bed.prepare_bed_from_params` writes one).

    Returns a result mapping: ``status`` (``done``/``failed``), ``started``, ``finished``
    (POSIX s), ``error`` and ``bed_dir``.
    """
    final = beds_root / bed_id
    started = time.time()
    result: dict[str, Any] = {"bed_id": bed_id, "bed_dir": str(final), "started": started}
    if is_complete(final, "bed.json"):
        return {**result, "status": "done", "finished": time.time(), "reused": True}
    try:
        with _task_folder(final) as partial:
            with study_task(f"bed {bed_id}", progress_lines):
                prepare_bed_function(copy.deepcopy(parameters), partial)
            record = {"id": bed_id, "parameters": parameters}
            written = partial / "bed.json"  # the preparer's own report, if it wrote one, is kept
            if written.is_file():
                record["report"] = json.loads(written.read_text())
            written.write_text(json.dumps(record, indent=2))
    except Exception:
        return {
            **result,
            "status": "failed",
            "finished": time.time(),
            "error": traceback.format_exc(),
        }
    return {**result, "status": "done", "finished": time.time(), "reused": False}


def execute_run_task(
    run_function: RunFunction,
    run_id: str,
    name: str,
    parameters: dict,
    scenario: dict,
    bed_result: dict[str, Any] | None,
    runs_root: Path,
    progress_lines: bool = False,
) -> dict[str, Any]:
    """Execute one run into ``runs_root/run_id`` on its bed (*bed_result* None: a run without
    a bed); a failure is returned, not raised (with *progress_lines*, the pass's progress
    lines named ``run <id>``).

    Returns a result mapping: ``status``, ``started``, ``finished`` (POSIX s), ``metrics``
    (done) or ``error`` (failed), and ``refusal``: the :class:`~soilbin.errors.InputError` of
    a run function that refused its input.
    """
    started = time.time()
    if bed_result is not None and bed_result["status"] != "done":
        error = f"bed {bed_result['bed_id']} could not be prepared:\n{bed_result['error']}"
        return {"status": "failed", "started": started, "finished": started, "error": error}
    _announce_start(run_id, started)
    final = runs_root / run_id
    try:
        with _task_folder(final) as partial:
            with study_task(f"run {run_id}", progress_lines):
                bed_dir = None if bed_result is None else Path(bed_result["bed_dir"])
                metrics = run_function(copy.deepcopy(scenario), bed_dir, partial)
            if not isinstance(metrics, dict):
                raise TypeError(f"the run function returned {type(metrics).__name__}, not a dict")
            metrics = plain_json(metrics)
            finished = time.time()
            record = {
                "id": run_id,
                "name": name,
                "parameters": parameters,
                "scenario": scenario,
                "started": started,
                "finished": finished,
            }
            (partial / "run.json").write_text(json.dumps(record, indent=2))
            (partial / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True))
    except Exception as exc:
        error = traceback.format_exc()
        kept = partial_dir(final)  # the folder stays, for a retry to resume
        if kept.is_dir():
            (kept / "error.txt").write_text(error)
        failed = runs_root / f"{run_id}.failed"
        failed.mkdir(exist_ok=True)
        (failed / "error.txt").write_text(error)
        result = {"status": "failed", "started": started, "finished": time.time(), "error": error}
        if isinstance(exc, InputError):
            result["refusal"] = exc
        return result
    return {"status": "done", "started": started, "finished": finished, "metrics": metrics}


def _announce_start(run_id: str, started: float) -> None:
    """Tell the client that a run started, when running on a Dask worker."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return
    worker.log_event(_STARTED_TOPIC, {"run_id": run_id, "started": started})


def _legacy_partial_dir(final: Path) -> Path:
    """Where soilbin before the :class:`RunFolder` kept an unfinished bed or run of a study."""
    return final.parent / f".partial-{final.name}"


def _task_folder(final: Path) -> RunFolder:
    """The run folder a bed or run of a study is written in: kept as ``.<id>.partial`` on an
    error or interruption, for a retry to resume in, and locked while in use. A folder an
    earlier soilbin kept as ``.partial-<id>`` is renamed to that first, so its checkpoint is
    resumed too."""
    legacy = _legacy_partial_dir(final)
    if legacy.is_dir() and not partial_dir(final).exists():
        os.rename(legacy, partial_dir(final))
    return RunFolder(final, overwrite=True, keep_partial_on_error=True)


def _read_folder_result(folder: Path) -> dict[str, Any]:
    metrics = json.loads((folder / "metrics.json").read_text())
    try:
        record = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        record = {}
    return {
        "status": "done",
        "metrics": metrics,
        "started": record.get("started"),
        "finished": record.get("finished"),
    }


def _as_function(function: Callable[..., Any] | str, field: str) -> Callable[..., Any]:
    return resolve_function(function, field) if isinstance(function, str) else function


# -- execution ----------------------------------------------------------------------------


class _Tracker:
    """Client-side bookkeeping: writes results into the store and counts them."""

    def __init__(self, store: ResultsStore, total: int, already: int):
        self.store = store
        self.total = total
        self.already = already
        self.done = 0
        self.failed = 0
        self.refused: dict[str, InputError] = {}
        self.running: set[str] = set()
        self.finished_ids: set[str] = set()
        self.listeners: list[Callable[[], None]] = []

    def started(self, run_id: str, started: float) -> None:
        if run_id in self.finished_ids:  # a late start notice
            return
        self.store.mark_running(run_id, started)
        self.running.add(run_id)
        self._notify()

    def finished(self, run_id: str, result: dict[str, Any]) -> None:
        self.store.record_run(run_id, result)
        self.running.discard(run_id)
        self.finished_ids.add(run_id)
        if result["status"] == "done":
            self.done += 1
        else:
            self.failed += 1
        if "refusal" in result:
            self.refused[run_id] = result["refusal"]
        self._notify()

    def bed_finished(self, bed_id: str, result: dict[str, Any]) -> None:
        self.store.record_bed(bed_id, result)

    def _notify(self) -> None:
        for listener in self.listeners:
            listener()


@dataclass(frozen=True)
class _Work:
    """The runs one invocation of :func:`run_study` has left to do, and what they need."""

    study: Study
    runs: list[StudyRun]
    runs_root: Path
    beds_root: Path
    run_function: RunFunction
    prepare_bed_function: BedFunction | None  # None in a study without beds
    tracker: _Tracker
    lines: bool = False  # workers write their tasks' progress lines

    def beds_needed(self) -> dict[str, dict]:
        return {run.bed_id: self.study.beds[run.bed_id].parameters
                for run in self.runs if run.bed_id is not None}  # fmt: skip


def _run_in_process(work: _Work) -> None:
    bed_results = {}
    for bed_id, parameters in work.beds_needed().items():
        bed_results[bed_id] = prepare_bed_task(
            work.prepare_bed_function, bed_id, parameters, work.beds_root, work.lines
        )
        work.tracker.bed_finished(bed_id, bed_results[bed_id])
    for run in work.runs:
        work.tracker.started(run.id, time.time())
        result = execute_run_task(
            work.run_function,
            run.id,
            run.name,
            run.parameters,
            run.scenario,
            bed_results.get(run.bed_id),
            work.runs_root,
            work.lines,
        )
        work.tracker.finished(run.id, result)


def _run_on_dask(work: _Work, workers: int | None, scheduler: str | None, threads: int = 1) -> None:
    if not work.runs:
        return
    tracker = work.tracker
    token = uuid.uuid4().hex[:8]
    with _dask_client(workers, scheduler, threads) as client:
        started: queue.Queue = queue.Queue()
        client.subscribe_topic(_STARTED_TOPIC, lambda event: started.put(event[1]))
        pending = {}
        bed_futures = {}
        beds = work.beds_needed()
        for k, (bed_id, parameters) in enumerate(beds.items()):
            future = client.submit(
                prepare_bed_task,
                work.prepare_bed_function,
                bed_id,
                parameters,
                work.beds_root,
                work.lines,
                key=f"bed-{bed_id}-{token}",
                pure=False,
                priority=_priority(work.beds_root, bed_id, k, len(beds)),
            )
            bed_futures[bed_id] = future
            pending[future] = ("bed", bed_id)
        for k, run in enumerate(work.runs):
            future = client.submit(
                execute_run_task,
                work.run_function,
                run.id,
                run.name,
                run.parameters,
                run.scenario,
                bed_futures.get(run.bed_id),
                work.runs_root,
                work.lines,
                key=f"run-{run.id}-{token}",
                pure=False,
                priority=_priority(work.runs_root, run.id, k, len(work.runs)),
            )
            pending[future] = ("run", run.id)
        while pending:
            finished = [future for future in pending if future.done()]
            for future in finished:
                kind, item_id = pending.pop(future)
                result = _future_result(future)
                if kind == "bed":
                    tracker.bed_finished(item_id, result)
                else:
                    tracker.finished(item_id, result)
            # after the results, so that a worker's next start follows its last finish
            _drain_started(started, tracker)
            if not finished:
                time.sleep(_POLL_S)
        client.unsubscribe_topic(_STARTED_TOPIC)


def _priority(root: Path, item_id: str, order: int, count: int) -> int:
    """Dask priority (higher first) of the *order*-th of *count* beds or runs: one that an
    interrupted attempt left a checkpoint for (in ``root/.<id>.partial``) comes before every
    one that starts afresh, so a resumed study finishes its half-done work first instead of
    spreading it further; otherwise the study's order.

    Examples
    --------
    >>> import tempfile
    >>> root = Path(tempfile.mkdtemp())
    >>> (root / ".b.partial" / ".run.partial").mkdir(parents=True)
    >>> (root / ".b.partial" / ".run.partial" / "checkpoint.h5").touch()
    >>> [_priority(root, i, k, 3) for k, i in enumerate("abc")]
    [3, 5, 1]
    """
    resumes = any(
        any(folder.rglob("checkpoint.h5"))
        for folder in (partial_dir(root / item_id), _legacy_partial_dir(root / item_id))
    )
    return count * int(resumes) + count - order


def _drain_started(started: queue.Queue, tracker: _Tracker) -> None:
    while True:
        try:
            message = started.get_nowait()
        except queue.Empty:
            return
        tracker.started(message["run_id"], message["started"])


def _future_result(future: Any) -> dict[str, Any]:
    """The task's result mapping, or a failed one when the task itself errored (worker lost)."""
    if future.status == "finished":
        return future.result()
    now = time.time()
    try:
        error = repr(future.exception())
    except Exception as exc:  # a cancelled future raises instead of returning its error
        error = repr(exc)
    return {
        "status": "failed",
        "started": None,
        "finished": now,
        "error": f"the Dask task did not complete: {error}",
    }


@contextlib.contextmanager
def _dask_client(workers: int | None, scheduler: str | None, threads: int = 1) -> Iterator[Any]:
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    with (
        LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
            env={**WORKER_ENV, "NUMBA_NUM_THREADS": str(threads)},
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


@contextlib.contextmanager
def _progress_display(tracker: _Tracker, enabled: bool) -> Iterator[None]:
    from rich.console import Console

    console = Console(stderr=True)
    if not enabled:
        yield
        return
    if not console.is_terminal:  # a log file: a progress line every 30 s
        import threading

        from soilbin.progress import ProgressLines

        lines = ProgressLines("study")
        stop = threading.Event()

        def write() -> None:
            finished = tracker.already + tracker.done + tracker.failed
            lines.update(f"{finished} of {tracker.total} runs done (running "
                         f"{len(tracker.running)}, failed {tracker.failed})",
                         finished / max(tracker.total, 1), force=True)  # fmt: skip

        def beat() -> None:
            while not stop.wait(lines.interval):
                write()

        thread = threading.Thread(target=beat, daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join()
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(
        TextColumn("[bold]runs"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[state]}"),
        TimeElapsedColumn(),
        console=console,
    ) as display:
        task = display.add_task("runs", total=tracker.total, state="")

        def refresh() -> None:
            display.update(
                task,
                completed=tracker.already + tracker.done + tracker.failed,
                state=(
                    f"done {tracker.already + tracker.done} · running {len(tracker.running)}"
                    f" · failed {tracker.failed}"
                ),
            )

        tracker.listeners.append(refresh)
        refresh()
        yield
