"""Tool comparison on one shared bed: the bed is prepared (or loaded) once, every tool runs on
a copy of it, and the metrics are tabulated with relative differences against a baseline tool
(the conventional shank in the demo, as the paper's draft comparison; the paper's Table 5 gives
the other rows' differences relative to the bioinspired shank)."""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from soilbin.config import Scenario, parent_table, parse_scenario
from soilbin.errors import InputError
from soilbin.experiments.bed import BED_FILE, PREPARATION_FILE, load_bed, prepare_bed, save_bed
from soilbin.experiments.subsoiling import run_subsoiling
from soilbin.io.runfolder import is_complete, read_metrics
from soilbin.stats import relative_difference

TABLE_METRICS = (
    ("draft_force", "Draft force", "N", 1.0),
    ("furrow_cross_section_area", "Furrow cross-section area", "mm²", 1e6),
    ("failure_zone_area", "Failure zone area (displacement)", "mm²", 1e6),
    ("furrow_width", "Furrow width", "mm", 1e3),
    ("lateral_soil_throw", "Lateral soil throw", "mm", 1e3),
    ("ridge_height", "Ridge height", "mm", 1e3),
    ("dislodged_particles", "Dislodged particles", "count", 1.0),
    ("disturbed_particles", "Disturbed particles", "count", 1.0),
    ("bulk_density_reduction_percent", "Bulk density reduction", "%", 1.0),
    ("performance_index", "Performance index", "%/N", 1.0),
)


@dataclass
class Comparison:
    """Metrics of each tool (SI) and where its run folder is."""

    baseline: str
    metrics: dict[str, dict]
    run_dirs: dict[str, Path]
    bed_report: dict

    def table(self) -> pd.DataFrame:
        """The comparison table in the paper's units, with relative differences (%) against
        the baseline tool: (tool − baseline) / baseline · 100."""
        rows = []
        for key, label, unit, factor in TABLE_METRICS:
            row = {"parameter": label, "unit": unit}
            base = self.metrics[self.baseline].get(key)
            for tool, values in self.metrics.items():
                value = values.get(key)
                row[tool] = None if value is None else value * factor
            for tool, values in self.metrics.items():
                if tool == self.baseline:
                    continue
                value = values.get(key)
                ok = value is not None and base not in (None, 0)
                diff = relative_difference(value, base) if ok else None
                row[f"{tool} vs {self.baseline} (%)"] = diff
            rows.append(row)
        return pd.DataFrame(rows)


def tool_scenarios(scenario: Scenario, tools: dict[str, dict]) -> dict[str, Scenario]:
    """The scenario of each tool of *tools* (name → ``tool`` keys to change, dotted for nested
    tables, e.g. ``"share.width"``): *scenario* with those keys set and named after the tool,
    validated again as a whole, as a study's axes and ``--set`` are.

    Raises
    ------
    soilbin.errors.InputError
        Naming ``tools.NAME.KEY`` for a value the tool table does not allow.

    Examples
    --------
    >>> from soilbin.config import parse_scenario
    >>> base = parse_scenario({})
    >>> tool_scenarios(base, {"conventional": {"kind": "conventional"}})["conventional"].tool.kind
    'conventional'
    >>> tool_scenarios(base, {"claw": {"shank_chord": 0.07}})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    soilbin.errors.InputError: tools.claw.shank_chord = 0.07 is not allowed: must be unset ...
    """
    out = {}
    for name, overrides in tools.items():
        data = scenario.model_dump()
        data["name"] = name
        for key, value in overrides.items():
            path = ["tool", *str(key).split(".")]
            parent_table(data, path, f"tools.{name}", key)[path[-1]] = copy.deepcopy(value)
        try:
            out[name] = parse_scenario(data)
        except InputError as error:
            field = error.field
            if field.startswith("tool."):
                field = f"tools.{name}.{field.removeprefix('tool.')}"
            raise InputError(field, error.value, error.allowed) from None
    return out


def compare_tools(
    scenario: Scenario,
    tools: dict[str, dict],
    out_dir: str | Path,
    baseline: str,
    bed_file: str | Path | None = None,
    progress: bool | None = None,
) -> Comparison:
    """Run every tool of *tools* (name → ``tool`` table overrides) on one bed into *out_dir*.

    The bed is read from *bed_file*, else from ``out_dir/bed.h5`` if an earlier call left it,
    else prepared and saved there. Finished tool runs are reused, so an interrupted comparison
    resumes where it stopped.
    """
    scenarios = tool_scenarios(scenario, tools)  # every tool checked before the bed is made
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    bed_path = Path(bed_file) if bed_file else out_dir / BED_FILE
    if bed_path.is_file():
        bed = load_bed(bed_path)
    else:
        bed = prepare_bed(scenario.bed, threads=scenario.run.threads, progress=progress,
                          work_dir=out_dir, engine=scenario.run.engine_settings())  # fmt: skip
        save_bed(bed_path, bed)
        (out_dir / "bed.json").write_text(json.dumps(bed.report, indent=2))
        (out_dir / PREPARATION_FILE).unlink(missing_ok=True)
    bed_report = bed.report
    metrics, run_dirs = {}, {}
    for name, tool_scenario in scenarios.items():
        run_dir = out_dir / name
        if not is_complete(run_dir):
            run_subsoiling(tool_scenario, bed, run_dir, progress=progress,
                           label=f"{name} shank")  # fmt: skip
        values, _ = read_metrics(run_dir)
        metrics[name] = values
        run_dirs[name] = run_dir
    return Comparison(baseline, metrics, run_dirs, bed_report)
