"""One executor for the virtual tests: a validated scenario in, a run folder out.

The lifting cylinder (:class:`~soilbin.config.ReposeScenario`) and the packing test
(:class:`~soilbin.config.PackingScenario`) run through :func:`run_virtual_test` into a folder
that appears only when complete (:func:`soilbin.io.runfolder.run_test_in_folder`): the
scenario (``scenario.toml``), ``metrics.json`` (values and units) and the test's document
(``pile.json`` or ``packing.json``), plus what the test itself writes (the pile's particles
and figure).
"""

from __future__ import annotations

from pathlib import Path

from soilbin.config import PackingScenario, ReposeScenario
from soilbin.errors import InputError
from soilbin.io.runfolder import run_test_in_folder

#: The JSON document each test's folder holds, by scenario type.
DOCUMENT_FILES = {ReposeScenario: "pile.json", PackingScenario: "packing.json"}


def run_virtual_test(
    scenario: ReposeScenario | PackingScenario,
    out_dir: str | Path,
    source: str | Path | None = None,
    threads: int | None = None,
    progress: bool | None = None,
    overwrite: bool = False,
):
    """Run a lifting-cylinder or packing scenario into the run folder *out_dir*.

    Parameters
    ----------
    scenario : ReposeScenario or PackingScenario
        The validated test.
    out_dir : path
        The run folder; it appears only when the test is complete.
    source : path, optional
        The scenario file, copied as ``scenario.toml`` (else the scenario is written out).
    threads : int, optional
        Engine threads (default: every core).
    progress : bool, optional
        Progress bars (default: on a terminal; lines at an interval elsewhere).
    overwrite : bool
        Replace an existing folder.

    Returns
    -------
    (pathlib.Path, ReposeResult or PackingResult)
        The run folder and the test's result (``metrics()`` gives values and units).

    Examples
    --------
    >>> run_virtual_test("pile", "out")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: scenario = 'str' is not allowed: must be a ReposeScenario or ...
    """
    if isinstance(scenario, ReposeScenario):
        from soilbin.experiments.repose import write_pile_test

        def run(folder: Path):
            return write_pile_test(scenario, folder, threads, progress)

    elif isinstance(scenario, PackingScenario):
        from soilbin.experiments.packing import run_packing_test

        def run(folder: Path):
            return run_packing_test(scenario.test, scenario.soil, threads, progress)

    else:
        raise InputError("scenario", type(scenario).__name__, "a ReposeScenario or PackingScenario")
    document = DOCUMENT_FILES[type(scenario)]
    return run_test_in_folder(scenario, run, document, out_dir, source, overwrite)
