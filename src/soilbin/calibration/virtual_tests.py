"""The calibration's virtual tests, run as a study without beds in ``OUT/tests/``.

A virtual test is a lifting-cylinder pile test (:mod:`soilbin.experiments.repose`) or a packing
test (:mod:`soilbin.experiments.packing`) of one soil. Its scenario is
``{"kind": "repose" | "packing", "test": {...}, "soil": {...}}`` (the test's and the soil's
fields) and its run id the hash of that scenario, so the studies runner
(:func:`~soilbin.studies.runner.run_study`) recognises a test already done in the folder and
reads it back instead of running it again; a test left unfinished is run again. The folder is
a study folder: ``tests/study.sqlite`` (the results store) and ``tests/runs/<id>/``
(``run.json``: name, scenario, timings; ``metrics.json``: the test's result).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from soilbin.config import PackingTestConfig, ReposeTestConfig, SoilConfig
from soilbin.errors import InputError, SoilbinError
from soilbin.studies.runner import SYNCHRONOUS, run_study
from soilbin.studies.spec import scenario_study, short_hash
from soilbin.studies.store import ResultsStore

TESTS_DIR = "tests"
"""The study folder of the virtual tests, inside the calibration's output folder."""
RUNNER = "soilbin.calibration.virtual_tests:run_virtual_test"


def virtual_test(
    name: str, test: PackingTestConfig | ReposeTestConfig, soil: SoilConfig
) -> tuple[str, dict]:
    """A named virtual test of *soil*: ``(name, scenario)`` for :func:`run_virtual_tests`.

    Examples
    --------
    >>> name, scenario = virtual_test("packing_001", PackingTestConfig(), SoilConfig())
    >>> scenario["kind"], scenario["soil"]["yield_strength"]
    ('packing', 46574.0)
    """
    kind = "packing" if isinstance(test, PackingTestConfig) else "repose"
    return name, {"kind": kind, "test": test.model_dump(), "soil": soil.model_dump()}


def run_virtual_test(scenario: dict, bed_dir: Path | None, run_dir: Path) -> dict:
    """Run one virtual test on one engine thread (the study's run function) and return its
    result as plain values; *bed_dir* (None: the test fills its own container) and *run_dir*
    are not used.

    Examples
    --------
    >>> _, scenario = virtual_test("pile", ReposeTestConfig(), SoilConfig())
    >>> run_virtual_test(scenario, None, Path("."))["pile"]["pile_height"]  # doctest: +SKIP
    0.055
    """
    soil = SoilConfig(**scenario["soil"])
    if scenario["kind"] == "packing":
        from soilbin.experiments.packing import run_packing_test

        return run_packing_test(PackingTestConfig(**scenario["test"]), soil, 1, False).to_dict()
    from soilbin.experiments.repose import run_lifting_cylinder

    _, result = run_lifting_cylinder(ReposeTestConfig(**scenario["test"]), soil, 1, False)
    return result.to_dict()


def run_virtual_tests(
    tests: Sequence[tuple[str, dict]], out_dir: Path, workers: int = 1
) -> tuple[list[dict], int]:
    """Run the virtual *tests* not done yet in ``out_dir/tests``; return every test's result
    (in order) and how many ran now.

    With ``workers > 1`` and more than one test, they run on a local Dask cluster of up to
    *workers* processes of one engine thread each; otherwise in this process, one after another.

    Parameters
    ----------
    tests : sequence of (str, dict)
        From :func:`virtual_test`.
    out_dir : Path
        The calibration's output folder.
    workers : int
        Parallel processes.

    Returns
    -------
    (list of dict, int)

    Raises
    ------
    InputError
        When a test refuses its input: the test's own error, naming the test.
    SoilbinError
        When a test fails otherwise (its traceback is in ``tests/runs/<id>.failed/error.txt``).

    Examples
    --------
    >>> tests = [virtual_test(f"packing_{k:03d}", PackingTestConfig(seed=k), SoilConfig())
    ...          for k in (1, 2)]
    >>> results, ran = run_virtual_tests(tests, Path("cal_out"), workers=2)  # doctest: +SKIP
    >>> ran, sorted(results[0])[:2]  # doctest: +SKIP
    (2, ['bulk_density', 'coordination_number'])
    """
    study = scenario_study("calibration virtual tests", tests, RUNNER)
    folder = Path(out_dir) / TESTS_DIR
    parallel = workers > 1 and len(study.runs) > 1
    outcome = run_study(study, folder, workers=min(workers, len(study.runs)) if parallel else None,
                        scheduler=None if parallel else SYNCHRONOUS, progress=False)  # fmt: skip
    names = {run.id: run.name for run in study.runs}
    if outcome.refused:
        run_id, refusal = next(iter(outcome.refused.items()))
        raise InputError(refusal.field, refusal.value,
                         f"{refusal.allowed} (virtual test {names[run_id]})")  # fmt: skip
    with ResultsStore(folder) as store:
        runs = store.runs_frame().set_index("id")
    if not outcome.ok:
        run_id = runs.index[runs["status"] == "failed"][0]
        last_line = runs.at[run_id, "error"].strip().splitlines()[-1]
        raise SoilbinError(f"virtual test {names[run_id]} failed: {last_line} (traceback: "
                           f"{folder / 'runs' / f'{run_id}.failed' / 'error.txt'})")  # fmt: skip
    results = [json.loads(runs.at[short_hash(scenario), "metrics"]) for _, scenario in tests]
    return results, outcome.done


def done_virtual_tests(out_dir: Path) -> list[dict]:
    """Every virtual test done in ``out_dir/tests`` (by this calibration or an earlier one into
    the same folder): its ``name``, result ``file`` and ``wall_time_s`` (s).

    Examples
    --------
    >>> done_virtual_tests(Path("cal_out"))[0]["file"]  # doctest: +SKIP
    'tests/runs/3f9a0c1d2e4b/metrics.json'
    """
    with ResultsStore(Path(out_dir) / TESTS_DIR) as store:
        runs = store.runs_frame(current_only=False)
    tests = []
    for run in runs[runs["status"] == "done"].itertuples():
        result = json.loads(run.metrics)
        wall = result.get("wall_time", result.get("wall_time_s"))
        tests.append({"name": run.name, "file": f"{TESTS_DIR}/runs/{run.id}/metrics.json",
                      "wall_time_s": wall})  # fmt: skip
    return tests
