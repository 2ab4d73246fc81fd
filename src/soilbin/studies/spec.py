"""Study files: a base scenario plus axes, expanded into runs.

A study file (TOML) names a base scenario and the axes to vary::

    name = "rake_sweep"
    base = "../scenarios/demo.toml"      # or an inline [base] table
    mode = "product"                     # full factorial; "zip" pairs the axes
    runner = "soilbin.experiments.subsoiling:run_scenario"
    bed_preparer = "soilbin.experiments.bed:prepare_bed_from_params"

    [axes]
    "tool.rake_angle_deg" = [15, 25, 35, 45]
    seeds = [1, 2, 3]                    # replicate packings: sets bed.seed

    [baseline]                           # the setting comparisons are made against
    "tool.rake_angle_deg" = 35

Axis keys are dotted paths into the scenario and must name a key of the base scenario
(``bed.seed`` excepted). The scenario is otherwise opaque nested tables; only its ``bed`` table
is read here: runs whose ``bed`` tables are identical (seed included) share one prepared bed.
In ``zip`` mode the non-seed axes are paired element by element and the seeds are still
crossed with every pair.

A study without beds (``bed_preparer`` None, given from Python) has runs whose run function
gets no bed folder: the calibration's virtual tests, which fill their own containers, are such
a study, made from a list of scenarios by :func:`scenario_study`.

Each run has a stable id, a short hash of its full scenario, so that a study run again with
the same file recognises the runs it already finished.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from soilbin.config import apply_overrides, include_soil_file, parent_table, read_toml
from soilbin.errors import InputError

DEFAULT_RUNNER = "soilbin.experiments.subsoiling:run_scenario"
DEFAULT_BED_PREPARER = "soilbin.experiments.bed:prepare_bed_from_params"
SEED_AXIS = "bed.seed"
"""The scenario key that the ``seeds`` axis sets: the replicate packing's random seed."""

RESERVED_KEYS = frozenset(
    {
        "id",
        "name",
        "bed_id",
        "status",
        "current",
        "attempts",
        "parameters",
        "scenario",
        "metrics",
        "started",
        "finished",
        "duration_s",
        "error",
        "metric",
        "value",
        "run_id",
    }
)
"""Names used by the results store's own columns; an axis may not take them."""


class _StudyFile(BaseModel):
    """The study file as written, before expansion."""

    model_config = ConfigDict(extra="forbid")

    name: str | None = None
    description: str = ""
    base: dict[str, Any] | str
    axes: dict[str, list[Any]]
    mode: Literal["product", "zip"] = "product"
    runner: str = DEFAULT_RUNNER
    bed_preparer: str | None = DEFAULT_BED_PREPARER
    baseline: dict[str, Any] = {}

    @field_validator("axes")
    @classmethod
    def _axes_not_empty(cls, axes: dict[str, list[Any]]) -> dict[str, list[Any]]:
        if not axes:
            raise ValueError("a table of at least one axis")
        return axes


@dataclass(frozen=True)
class StudyBed:
    """One prepared bed shared by the runs whose ``bed`` tables equal *parameters*.

    Attributes
    ----------
    id : str
        Short hash of the canonical ``bed`` table.
    parameters : dict
        The scenario's ``bed`` table (lengths in m).
    """

    id: str
    parameters: dict[str, Any]


@dataclass(frozen=True)
class StudyRun:
    """One run of a study.

    Attributes
    ----------
    id : str
        Short hash of the full scenario: stable across invocations.
    name : str
        Readable label built from the axis values, e.g. ``rake_angle_deg=15_seed=1``.
    parameters : dict
        Axis key → value of this run (the seeds axis appears as ``bed.seed``).
    scenario : dict
        The base scenario with the axis values substituted.
    bed_id : str or None
        Id of the :class:`StudyBed` this run uses; None in a study without beds.
    """

    id: str
    name: str
    parameters: dict[str, Any]
    scenario: dict[str, Any]
    bed_id: str | None


@dataclass(frozen=True)
class Study:
    """An expanded study: its axes, runs and distinct beds.

    Attributes
    ----------
    name : str
        Study name (from the file, else the file's stem).
    axes : dict
        Axis key → list of values, in file order; the seeds axis as ``bed.seed``.
    mode : str
        ``"product"`` or ``"zip"``.
    runner : str
        Dotted name (``package.module:function``) of the run function.
    bed_preparer : str or None
        Dotted name of the bed function; None for a study without beds.
    baseline : dict
        Axis key → value of the setting that comparisons are made against (may be empty).
    runs : list of StudyRun
    beds : dict
        Bed id → :class:`StudyBed`.
    """

    name: str
    description: str
    axes: dict[str, list[Any]]
    mode: str
    runner: str
    bed_preparer: str | None
    baseline: dict[str, Any]
    runs: list[StudyRun]
    beds: dict[str, StudyBed]

    @property
    def setting_axes(self) -> list[str]:
        """The axes other than the seed: the settings replicates are grouped by."""
        return [key for key in self.axes if key != SEED_AXIS]


def canonical_json(value: Any) -> str:
    """Serialise *value* as canonical JSON (sorted keys, no spaces) for hashing.

    Examples
    --------
    >>> canonical_json({"b": 1, "a": [1.5, "x"]})
    '{"a":[1.5,"x"],"b":1}'
    """
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def short_hash(value: Any) -> str:
    """Return a 12-hex-digit SHA-256 digest of ``canonical_json(value)``.

    Examples
    --------
    >>> short_hash({"a": 1}) == short_hash({"a": 1})
    True
    >>> len(short_hash({"a": 1}))
    12
    """
    return hashlib.sha256(canonical_json(value).encode()).hexdigest()[:12]


def load_study(path: str | Path, overrides=()) -> Study:
    """Read, validate and expand a study file.

    Parameters
    ----------
    path : str or Path
        The study TOML file; a ``base = "file.toml"`` path is relative to it.
    overrides : sequence of str
        ``KEY=VALUE`` settings of the base scenario (``soilbin study run --set``), applied
        before its soil file is included and its runs are expanded and validated.

    Returns
    -------
    Study

    Raises
    ------
    InputError
        If the file is missing, is not TOML, or a field is invalid; the message names the field.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "s.toml").write_text('''
    ... [base]
    ... tool = {depth = 0.25}
    ... bed = {length = 0.6}
    ... [axes]
    ... "tool.depth" = [0.1, 0.2]
    ... seeds = [1, 2]
    ... ''')
    >>> study = load_study(d / "s.toml")
    >>> len(study.runs), len(study.beds)
    (4, 2)
    >>> load_study(d / "s.toml", ["bed.length=0.8"]).runs[0].scenario["bed"]["length"]
    0.8
    """
    path = Path(path)
    data = read_toml(path, "study")
    return expand_study(data, base_dir=path.parent, default_name=path.stem, overrides=overrides)


def expand_study(
    data: Mapping[str, Any],
    base_dir: str | Path = ".",
    default_name: str = "study",
    overrides=(),
) -> Study:
    """Validate a study given as a mapping (the parsed TOML) and expand it into runs.

    Parameters
    ----------
    data : mapping
        The study's tables, as :func:`tomllib.load` returns them.
    base_dir : str or Path
        Folder that a ``base = "file.toml"`` path is relative to.
    default_name : str
        Name used when *data* has none.
    overrides : sequence of str
        ``KEY=VALUE`` settings of the base scenario (see :func:`load_study`).

    Returns
    -------
    Study

    Examples
    --------
    >>> study = expand_study({
    ...     "base": {"tool": {"kind": "bioinspired", "depth": 0.25}, "bed": {"seed": 0}},
    ...     "axes": {"tool.kind": ["bioinspired", "conventional"], "seeds": [1, 2, 3]},
    ... })
    >>> len(study.runs), len(study.beds)
    (6, 3)
    >>> study.runs[0].name
    'kind=bioinspired_seed=1'
    """
    try:
        spec = _StudyFile.model_validate(dict(data))
    except ValidationError as exc:
        raise _input_error(exc) from None
    base = _load_base(spec.base, Path(base_dir), overrides)
    axes = _normalise_axes(spec.axes, base)
    baseline = _check_baseline(spec.baseline, axes)
    _check_identifier("runner", spec.runner)
    if spec.bed_preparer is not None:
        _check_identifier("bed_preparer", spec.bed_preparer)
    labels = _axis_labels(list(axes))
    runs: list[StudyRun] = []
    beds: dict[str, StudyBed] = {}
    with_beds = spec.bed_preparer is not None
    for parameters in _combinations(axes, spec.mode):
        scenario = copy.deepcopy(base)
        for key, value in parameters.items():
            path = key.split(".")
            parent_table(scenario, path, "axes", key)[path[-1]] = copy.deepcopy(value)
        name = "_".join(f"{labels[k]}={_format_value(v)}" for k, v in parameters.items())
        runs.append(_study_run(name, parameters, scenario, beds if with_beds else None))
    return Study(
        name=spec.name or default_name,
        description=spec.description,
        axes=axes,
        mode=spec.mode,
        runner=spec.runner,
        bed_preparer=spec.bed_preparer,
        baseline=baseline,
        runs=runs,
        beds=beds,
    )


def scenario_study(
    name: str,
    scenarios: Sequence[tuple[str, dict[str, Any]]],
    runner: str,
    description: str = "",
) -> Study:
    """A study without axes or beds: one run per named scenario.

    The runs keep their ids (the hash of the scenario), so the same scenario run again into
    the same folder is recognised as done; a scenario given twice is one run (the first name).
    The run function gets no bed folder (``bed_dir`` None).

    Parameters
    ----------
    name : str
        Study name.
    scenarios : sequence of (str, dict)
        Each run's name and scenario (tables of numbers, strings and booleans).
    runner : str
        Dotted name ``package.module:function`` of the run function.
    description : str
        Free text.

    Returns
    -------
    Study

    Examples
    --------
    >>> study = scenario_study("tests", [("a", {"x": 1.0}), ("b", {"x": 2.0}), ("c", {"x": 1.0})],
    ...                        "json:dumps")
    >>> [run.name for run in study.runs], study.beds, study.bed_preparer
    (['a', 'b'], {}, None)
    """
    _check_identifier("runner", runner)
    runs: dict[str, StudyRun] = {}
    for run_name, scenario in scenarios:
        try:
            run = _study_run(run_name, {}, copy.deepcopy(scenario), None)
        except (TypeError, ValueError):
            raise InputError(
                "scenarios", run_name, "tables of numbers, strings, booleans"
            ) from None
        runs.setdefault(run.id, run)
    return Study(
        name=name,
        description=description,
        axes={},
        mode="product",
        runner=runner,
        bed_preparer=None,
        baseline={},
        runs=list(runs.values()),
        beds={},
    )


def _study_run(
    name: str,
    parameters: dict[str, Any],
    scenario: dict[str, Any],
    beds: dict[str, StudyBed] | None,
) -> StudyRun:
    """The run of *scenario*; its bed is added to *beds* (None: a study without beds)."""
    bed_id = None
    if beds is not None:
        bed = scenario.get("bed", {})
        bed_id = short_hash(bed)
        beds.setdefault(bed_id, StudyBed(id=bed_id, parameters=copy.deepcopy(bed)))
    return StudyRun(
        id=short_hash(scenario), name=name, parameters=parameters, scenario=scenario, bed_id=bed_id
    )


def _input_error(exc: ValidationError) -> InputError:
    error = exc.errors()[0]
    # pydantic names the member of a union in the location, e.g. ("base", "dict[str,any]")
    parts = [str(part) for part in error["loc"] if not str(part).endswith("]")]
    field = ".".join(parts) or "study"
    if error["type"] == "missing":
        return InputError(field, None, "given: the field is required")
    if field == "base":
        return InputError(field, error.get("input"), "a table or the path of a scenario file")
    allowed = re.sub(r"^(input should be|value error,) ", "", error["msg"], flags=re.IGNORECASE)
    return InputError(field, error.get("input"), allowed)


def _load_base(base: dict[str, Any] | str, base_dir: Path, overrides=()) -> dict[str, Any]:
    if isinstance(base, dict):
        scenario = include_soil_file(apply_overrides(base, overrides), base_dir)
    else:
        file = base_dir / base
        scenario = apply_overrides(read_toml(file, "base"), overrides)
        scenario = include_soil_file(scenario, file.parent)
    try:
        canonical_json(scenario)
    except (TypeError, ValueError):
        raise InputError("base", base, "tables of numbers, strings and booleans") from None
    return scenario


def _normalise_axes(axes: dict[str, list[Any]], base: dict[str, Any]) -> dict[str, list[Any]]:
    if "seeds" in axes and SEED_AXIS in axes:
        raise InputError("axes.seeds", axes["seeds"], f"given once, as seeds or as {SEED_AXIS}")
    normalised: dict[str, list[Any]] = {}
    for key, values in axes.items():
        target = SEED_AXIS if key == "seeds" else key
        field = f"axes.{key}"
        if not values:
            raise InputError(field, values, "a non-empty list of values")
        if target.split(".")[0] in RESERVED_KEYS:
            raise InputError(field, key, f"a key other than {sorted(RESERVED_KEYS)}")
        if target != SEED_AXIS and not _has_dotted(base, target):
            raise InputError("axes", key, "a dotted path to a key of the base scenario")
        if target == SEED_AXIS and not all(
            isinstance(v, int) and not isinstance(v, bool) for v in values
        ):
            raise InputError(field, values, "a list of integer seeds")
        texts = [canonical_json(v) for v in values]
        if len(set(texts)) != len(texts):
            raise InputError(field, values, "a list of distinct values")
        normalised[target] = list(values)
    return normalised


def _check_baseline(baseline: dict[str, Any], axes: dict[str, list[Any]]) -> dict[str, Any]:
    for key, value in baseline.items():
        if key not in axes or key == SEED_AXIS:
            allowed = [k for k in axes if k != SEED_AXIS]
            raise InputError("baseline", key, f"one of the setting axes {allowed}")
        if value not in axes[key]:
            raise InputError(f"baseline.{key}", value, f"one of the axis values {axes[key]}")
    return dict(baseline)


def _check_identifier(field: str, dotted: str) -> None:
    if not re.fullmatch(r"[A-Za-z_][\w.]*[:.][A-Za-z_]\w*", dotted):
        raise InputError(field, dotted, "a dotted name 'package.module:function'")


def _combinations(axes: dict[str, list[Any]], mode: str) -> list[dict[str, Any]]:
    settings = {k: v for k, v in axes.items() if k != SEED_AXIS}
    keys = list(settings)
    if mode == "zip":
        lengths = {k: len(v) for k, v in settings.items()}
        if len(set(lengths.values())) > 1:
            raise InputError("axes", lengths, "lists of equal length in zip mode")
        points = list(zip(*settings.values(), strict=True))
    else:
        points = list(itertools.product(*settings.values()))
    seeds = axes.get(SEED_AXIS)
    combinations = []
    for point in points:
        values = dict(zip(keys, point, strict=True))
        if seeds is None:
            combinations.append(values)
        else:
            combinations.extend({**values, SEED_AXIS: seed} for seed in seeds)
    # Keep the file's axis order in every run's parameters.
    return [{k: c[k] for k in axes} for c in combinations]


def _has_dotted(table: dict[str, Any], key: str) -> bool:
    node: Any = table
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def _axis_labels(keys: list[str]) -> dict[str, str]:
    leaves = [key.rsplit(".", 1)[-1] for key in keys]
    return {
        key: leaf if leaves.count(leaf) == 1 else key
        for key, leaf in zip(keys, leaves, strict=True)
    }


def _format_value(value: Any) -> str:
    text = value if isinstance(value, str) else canonical_json(value)
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", text).strip("-")
