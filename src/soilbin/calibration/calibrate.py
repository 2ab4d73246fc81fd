"""The whole calibration by virtual tests (the paper, §2.3 and §3.1), resumable.

Order, as in the paper:

1. **Friction from the pile height.** The lifting-cylinder test
   (:mod:`soilbin.experiments.repose`) is run while *one* friction coefficient (``search``:
   ``rolling_friction`` by default, or ``static_friction``) varies in ``[low, high]`` and the
   other stays at its ``[soil]`` value. The pile height rises with either coefficient, so the
   search is a bracketing root search on ``height − target``: both ends first (in parallel),
   then Illinois regula falsi until the height is within ``tolerance`` or
   ``max_evaluations`` runs are spent. A target outside the bracket returns the nearer end
   with ``target_met`` false. One coefficient is searched because the pile height alone cannot
   separate the two: a grid over both finds a line of equally good pairs, not a point.
2. **Yield strength, cohesion and restitution from the bulk density.** A face-centred CCD
   (:func:`~soilbin.calibration.doe.face_centred_ccd`) of packing tests
   (:mod:`soilbin.experiments.packing`) over the configured factor ranges, run in parallel
   (a local Dask cluster of the studies runner, one engine thread per worker); every run gets
   its own fill seed (``seed + std_order``) so the centre replicates measure the packing
   scatter (the pure error). The quadratic response surface is fitted and reduced
   hierarchically at ``reduce_alpha`` (:func:`~soilbin.calibration.rsm.fit_response_surface`),
   optimised to the measured bulk density (:func:`~soilbin.calibration.rsm.optimize_to_target`,
   nearest the design centre), and a confirmation packing test at the optimum gives the error.
   The lab measures its density in the soil bin, and a test container's walls carry part of
   the fill's weight (Janssen), so a small container packs looser than the bin:
   ``bin_density_ratio`` (the bin's density over the confirmation test's, measured on one soil)
   turns the confirmation into the bin's density before it is set against the target
   (``benchmarks/CALIBRATION.md``, section 3).

Resume: the virtual tests are the runs of a study without beds in ``tests/`` of the output
folder (:mod:`soilbin.calibration.virtual_tests`): the results store ``tests/study.sqlite``
and one folder per test, ``tests/runs/<id>/``, whose id is the hash of the test's parameters
and soil. A later calibration into the same folder reads a test already done there instead of
running it again, and runs again a test left unfinished, so it follows the same path. The
outputs are ``design.csv``, ``calibration.json``, ``soil.toml`` (the calibrated
``[bed.soil]``), ``report.html`` and ``figures/``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Literal

import pandas as pd
from pydantic import Field, field_validator, model_validator

from soilbin.calibration.doe import face_centred_ccd
from soilbin.calibration.rsm import fit_response_surface, optimize_to_target
from soilbin.calibration.virtual_tests import done_virtual_tests, run_virtual_tests, virtual_test
from soilbin.config import (
    PackingTestConfig,
    ReposeTestConfig,
    SoilConfig,
    _Model,
    load_model_file,
)
from soilbin.errors import InputError
from soilbin.io.runfolder import plain_json, write_json, write_text_atomically

RESPONSE = "bulk_density"


class PackingCalibration(_Model):
    """The CCD of packing tests and its target.

    ``factors`` maps :class:`~soilbin.config.SoilConfig` field names to ``[low, high]``.
    """

    target_bulk_density: float = Field(1516.0, gt=0, description="kg/m³, measured")
    factors: dict[str, tuple[float, float]] = Field(
        default_factory=lambda: {
            "yield_strength": (30000.0, 60000.0),
            "cohesion_energy_density": (6000.0, 12000.0),
            "restitution": (0.2, 0.6),
        }
    )
    center_points: int = Field(5, ge=1)
    reduce_alpha: float = Field(0.05, gt=0, lt=1)
    tolerance_percent: float = Field(1.0, gt=0, description="% of the target density")
    bin_density_ratio: float = Field(
        1.0, gt=0, description="the soil bin's bulk density over the confirmation test's, "
        "measured on one soil (the test's walls carry part of the fill's weight); the "
        "confirmation's density times this is what meets the target",
    )  # fmt: skip
    test: PackingTestConfig = PackingTestConfig()
    confirm_test: PackingTestConfig | None = Field(
        None, description="the test that confirms the optimum (the bin's particle size); "
        "default: test",
    )  # fmt: skip

    @field_validator("factors")
    @classmethod
    def _known_factors(cls, factors):
        if len(factors) < 2:
            raise InputError("packing.factors", list(factors), "at least two factors")
        numeric = [n for n, f in SoilConfig.model_fields.items() if f.annotation is float]
        for name, (low, high) in factors.items():
            if name not in numeric:
                raise InputError("packing.factors", name, f"a numeric [soil] field: {numeric}")
            if not low < high:
                raise InputError(f"packing.factors.{name}", [low, high], "[LOW, HIGH], LOW < HIGH")
        return factors


class ReposeCalibration(_Model):
    """The friction search on the lifting-cylinder pile height."""

    target_pile_height: float = Field(0.055, gt=0, description="m, measured")
    search: Literal["rolling_friction", "static_friction"] = "rolling_friction"
    low: float = Field(0.05, ge=0)
    high: float = Field(0.6, gt=0)
    tolerance: float = Field(0.003, gt=0, description="m")
    max_evaluations: int = Field(6, ge=2)
    test: ReposeTestConfig = ReposeTestConfig()

    @model_validator(mode="after")
    def _check(self):
        if not self.low < self.high:
            raise InputError("repose.low", self.low, f"< repose.high ({self.high})")
        return self


class CalibrationConfig(_Model):
    """A calibration: the base soil, the friction search (optional) and the packing CCD."""

    name: str = "calibration"
    workers: int | None = Field(None, ge=1, description="processes; default: all cores")
    max_iterations: int = Field(4, ge=1, description="rounds of pile search and density correction")
    soil: SoilConfig = SoilConfig()
    repose: ReposeCalibration | None = ReposeCalibration()
    packing: PackingCalibration = PackingCalibration()

    @model_validator(mode="after")
    def _check(self):
        for name, (low, high) in self.packing.factors.items():
            for value in (low, high):
                _soil_with(self.soil, {name: value}, f"packing.factors.{name}")
        return self


def load_calibration_config(path: str | Path, overrides=()) -> CalibrationConfig:
    """Read a calibration TOML file, set its ``KEY=VALUE`` *overrides* (``--set``) and
    validate it.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "c.toml"
    >>> text = "[packing.factors]\\nrestitution = [0.2, 0.6]\\nyield_strength = [3e4, 6e4]\\n"
    >>> _ = path.write_text(text)
    >>> sorted(load_calibration_config(path).packing.factors)
    ['restitution', 'yield_strength']
    """
    return load_model_file(CalibrationConfig, path, overrides)


def _soil_with(soil: SoilConfig, update: dict, field: str = "soil") -> SoilConfig:
    try:
        return SoilConfig.model_validate({**soil.model_dump(), **update})
    except Exception as exc:  # pydantic's ValidationError: name the factor that broke it
        raise InputError(field, update, f"valid [soil] values ({exc.errors()[0]['msg']})") from None


# --------------------------------------------------------------------------- friction
def search_friction(
    config: ReposeCalibration, soil: SoilConfig, out_dir: Path, workers: int = 1
) -> dict:
    """Find the friction coefficient ``config.search`` whose pile height hits the target.

    Returns
    -------
    dict
        ``parameter``, ``value``, ``pile_height``, ``target``, ``error`` (m), ``target_met``,
        ``evaluations`` (value, height per run, in the order run), ``runs`` (virtual tests
        actually run now, not read back), ``method``.
    """
    name = config.search

    def tests_at(values):
        return [virtual_test(f"repose_{name}={v:.6g}", config.test,
                             _soil_with(soil, {name: float(v)}, f"repose.{name}"))
                for v in values]  # fmt: skip

    evaluations: list[tuple[float, float]] = []
    runs = 0

    def evaluate(values):
        nonlocal runs
        results, ran = run_virtual_tests(tests_at(values), out_dir, workers)
        runs += ran
        heights = [r["pile"]["pile_height"] for r in results]
        evaluations.extend(zip(map(float, values), heights, strict=True))
        return heights

    a, b = config.low, config.high
    fa, fb = (h - config.target_pile_height for h in evaluate([a, b]))
    side = 0
    while len(evaluations) < config.max_evaluations and fa * fb < 0:
        if min(abs(fa), abs(fb)) <= config.tolerance:
            break
        c = b - fb * (b - a) / (fb - fa)
        (fc,) = (h - config.target_pile_height for h in evaluate([c]))
        if fc * fb > 0:  # Illinois: halve the stale end's weight when an end repeats
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    best_value, best_height = min(evaluations, key=lambda e: abs(e[1] - config.target_pile_height))
    error = best_height - config.target_pile_height
    other = "static_friction" if name == "rolling_friction" else "rolling_friction"
    return {
        "parameter": name,
        "fixed": {other: getattr(soil, other)},
        "value": best_value,
        "pile_height": best_height,
        "target": config.target_pile_height,
        "error": error,
        "target_met": bool(abs(error) <= config.tolerance),
        "evaluations": [{"value": v, "pile_height": h} for v, h in evaluations],
        "runs": runs,
        "method": (
            f"Illinois regula falsi on {name} in [{config.low}, {config.high}] with "
            f"{other} fixed; stop at |error| <= {config.tolerance} m or "
            f"{config.max_evaluations} runs"
        ),
    }


# --------------------------------------------------------------------------- packing
def run_packing_design(
    config: PackingCalibration, soil: SoilConfig, out_dir: Path, workers: int = 1
) -> tuple[pd.DataFrame, int]:
    """Run (or read back) every packing test of the face-centred CCD; return the design with
    the measured ``bulk_density``, ``solid_fraction``, ``coordination_number``,
    ``mean_overlap_ratio``, ``settled`` and ``wall_time`` columns, and how many tests ran."""
    design = face_centred_ccd(dict(config.factors), center_points=config.center_points)
    tests = []
    for _, row in design.iterrows():
        update = {name: float(row[name]) for name in config.factors}
        test = config.test.model_copy(update={"seed": config.test.seed + int(row["std_order"])})
        tests.append(virtual_test(f"packing_{int(row['std_order']):03d}", test,
                                  _soil_with(soil, update, "packing.factors")))  # fmt: skip
    results, ran = run_virtual_tests(tests, out_dir, workers)
    for column in ("bulk_density", "solid_fraction", "coordination_number",
                   "mean_overlap_ratio", "settled", "wall_time"):  # fmt: skip
        design[column] = [r[column] for r in results]
    return design, ran


def _confirm(test: PackingTestConfig, soil: SoilConfig, out: Path) -> tuple[dict, int]:
    """The confirmation packing test of *soil*."""
    (result,), ran = run_virtual_tests([virtual_test("confirmation", test, soil)], out)
    return result, ran


def _pile(config: ReposeCalibration, soil: SoilConfig, out: Path) -> tuple[float, int]:
    """The pile height of *soil* as it is (one lifting-cylinder test), m."""
    name = f"repose_{config.search}={getattr(soil, config.search):.6g}"
    (result,), ran = run_virtual_tests([virtual_test(name, config.test, soil)], out)
    return float(result["pile"]["pile_height"]), ran


def calibrate(config: CalibrationConfig, out_dir: str | Path, workers: int | None = None) -> dict:
    """Run the whole calibration into *out_dir* (resuming what is stored there), until the
    pile height and the bulk density both meet their targets or ``max_iterations`` rounds
    are spent.

    A round: the friction search on the pile height with the current soil (step 1 of the
    module notes; the pile depends on cohesion too, so it is searched again when the density
    step changed the soil); then the density: the CCD and its response surface (first round
    only: the surface's shape does not depend on friction much, its level does), the optimum for
    the target, and a confirmation packing test (``packing.confirm_test``: the bin's particle
    size); while the confirmation misses the target by more than ``tolerance_percent``, the
    target on the surface is shifted by the miss and the optimum confirmed again (this also
    corrects a CCD made with coarser particles, by measurement); finally the pile height of the
    soil so found. Every step is recorded in ``path``.

    Parameters
    ----------
    config : CalibrationConfig
    out_dir : str or Path
        Output folder (created; existing virtual-test results with the same parameters are
        reused).
    workers : int, optional
        Parallel processes (default: ``config.workers``, else all cores).

    Returns
    -------
    dict
        The content of ``calibration.json``: ``friction`` (the last search, or None),
        ``packing`` (design, surface, optimum, confirmation), ``targets`` (each with its
        ``target_met``), ``path``, ``calibrated_soil``, ``runs`` (virtual tests run now),
        ``virtual_tests`` (every one, with its wall time) and ``wall_time_s``. The calibrated
        soil is also written as ``soil.toml``, a ``[bed.soil]`` table a scenario includes with
        ``bed.soil_file``.

    Examples
    --------
    >>> cfg = load_calibration_config("examples/calibration/ci_small.toml")  # doctest: +SKIP
    >>> calibrate(cfg, "cal_out")["targets"]["bulk_density"]["target_met"]  # doctest: +SKIP
    """
    start = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    workers = int(workers or config.workers or os.cpu_count() or 1)
    packing = config.packing
    confirm_test = packing.confirm_test or packing.test
    target = packing.target_bulk_density
    ratio = packing.bin_density_ratio
    factors = list(packing.factors)
    soil, runs, path = config.soil, 0, []
    friction = design = surface = optimum = confirmed = None
    pile_height = rho = None
    on_surface = target / ratio
    tolerance = packing.tolerance_percent / 100.0 * target  # kg/m³
    for round_ in range(config.max_iterations):
        if config.repose is not None:
            friction = search_friction(config.repose, soil, out, workers)
            runs += friction["runs"]
            soil = _soil_with(soil, {friction["parameter"]: friction["value"]})
            pile_height = friction["pile_height"]
            path.append({"round": round_, "step": "pile search", friction["parameter"]:
                         friction["value"], "pile_height": pile_height})  # fmt: skip
        if surface is None:
            design, ran = run_packing_design(packing, soil, out, workers)
            runs += ran
            design.to_csv(out / "design.csv", index=False)
            surface = fit_response_surface(design, RESPONSE, factors,
                                           reduce_alpha=packing.reduce_alpha)  # fmt: skip
        for attempt in range(config.max_iterations):
            optimum = optimize_to_target(surface, on_surface)
            soil = _soil_with(soil, optimum["factors"])
            confirmed, ran = _confirm(confirm_test, soil, out)
            runs += ran
            rho = ratio * confirmed["bulk_density"]  # in the bin
            miss = rho - target
            path.append({"round": round_, "step": "density", "attempt": attempt,
                         "target_on_surface": on_surface, **optimum["factors"],
                         "bulk_density": confirmed["bulk_density"],
                         "bin_bulk_density": rho})  # fmt: skip
            if abs(miss) <= tolerance:
                break
            on_surface -= miss / ratio  # the surface's level is off by the miss: aim that much off
        if config.repose is None:
            break
        pile_height, ran = _pile(config.repose, soil, out)
        runs += ran
        path.append({"round": round_, "step": "pile check", "pile_height": pile_height})
        density_ok = abs(rho - target) <= tolerance
        pile_ok = abs(pile_height - config.repose.target_pile_height) <= config.repose.tolerance
        if pile_ok and density_ok:
            break
    measured, predicted = confirmed["bulk_density"], optimum["predicted"]
    confirmation = {
        "bulk_density": measured,
        "bin_density_ratio": ratio,
        "bin_bulk_density": rho,
        "predicted": predicted,
        "target": target,
        "error_percent": 100.0 * (rho - target) / target,
        "prediction_error_percent": 100.0 * (measured - predicted) / predicted,
        "solid_fraction": confirmed["solid_fraction"],
        "coordination_number": confirmed["coordination_number"],
        "mean_overlap_ratio": confirmed["mean_overlap_ratio"],
        "particle_diameter": confirm_test.particle_diameter,
    }
    targets = {"bulk_density": {
        "target": target, "value": rho, "tolerance": tolerance,
        "target_met": bool(abs(rho - target) <= tolerance),
    }}  # fmt: skip
    if config.repose is not None:
        goal = config.repose.target_pile_height
        targets["pile_height"] = {
            "target": goal, "value": pile_height, "tolerance": config.repose.tolerance,
            "target_met": bool(abs(pile_height - goal) <= config.repose.tolerance),
        }  # fmt: skip
    document = {
        "name": config.name,
        "config": config.model_dump(),
        "friction": friction,
        "packing": {
            "design": design.to_dict(orient="records"),
            "surface": surface.to_dict(),
            "optimum": optimum,
            "confirmation": confirmation,
            "protocol": packing.test.protocol,
        },
        "targets": targets,
        "target_met": all(t["target_met"] for t in targets.values()),
        "path": path,
        "calibrated_soil": soil.model_dump(),
        "virtual_tests": done_virtual_tests(out),
        "runs": runs,
        "workers": workers,
        "wall_time_s": time.perf_counter() - start,
    }
    write_json(out / "calibration.json", document)
    write_soil_file(out / "soil.toml", soil, f"calibrated by soilbin calibrate: {config.name}")
    write_calibration_report(document, surface, design, out)
    return plain_json(document)


def write_soil_file(path: Path, soil: SoilConfig, note: str) -> Path:
    """Write *soil* as a ``[bed.soil]`` TOML table that a scenario includes with
    ``bed.soil_file = "PATH"``.

    Examples
    --------
    >>> import tempfile, pathlib, tomllib
    >>> p = write_soil_file(pathlib.Path(tempfile.mkdtemp()) / "soil.toml", SoilConfig(), "x")
    >>> tomllib.loads(p.read_text())["bed"]["soil"]["yield_strength"]
    46574.0
    """
    from soilbin.config import dump_toml

    text = f"# {note}\n" + dump_toml({"bed": {"soil": soil.model_dump()}})
    return write_text_atomically(path, text)


def write_calibration_report(document: dict, surface, design: pd.DataFrame, out: Path) -> Path:
    """Write ``report.html`` (and ``figures/contours.png``): the friction search, the design
    with results, the ANOVA, the response-surface contours, the optimum and the confirmation."""
    from soilbin.calibration.rsm_figures import plot_response_contours
    from soilbin.report.html import HtmlReport

    packing = document["packing"]
    optimum, confirmation = packing["optimum"], packing["confirmation"]
    (out / "figures").mkdir(parents=True, exist_ok=True)
    report = HtmlReport(f"Calibration: {document['name']}")
    report.add_paragraph(
        f"Virtual tests run now: {document['runs']} (the others were read back from this "
        f"folder); {document['workers']} workers; wall time {document['wall_time_s']:.1f} s. "
        f"Bed protocol of the packing tests: {packing['protocol']} — the soil bin must prepare "
        "its bed the same way for this calibration to hold."
    )
    friction = document["friction"]
    if friction is not None:
        report.add_heading("Friction from the lifting-cylinder pile height")
        report.add_paragraph(
            f"{friction['method']}. Best: {friction['parameter']} = {friction['value']:.4g}, "
            f"pile height {1e3 * friction['pile_height']:.1f} mm against "
            f"{1e3 * friction['target']:.1f} mm (error {1e3 * friction['error']:+.1f} mm; "
            f"target met: {friction['target_met']})."
        )
        report.add_table(pd.DataFrame(friction["evaluations"]), "Evaluations, in run order.")
    report.add_heading("Packing-density design (face-centred CCD)")
    report.add_table(design, "Design with the measured packing in the control volume.")
    report.add_heading("ANOVA of the reduced quadratic model")
    anova = surface.anova.reset_index()
    report.add_table(anova, f"Type II sums of squares; removed terms: "
                     f"{', '.join(surface.removed_terms) or 'none'}.")  # fmt: skip
    coefficients = pd.DataFrame({"term": list(surface.coefficients_coded),
                                 "coded": list(surface.coefficients_coded.values()),
                                 "actual": list(surface.coefficients_actual.values())})  # fmt: skip
    report.add_table(coefficients, f"Coefficients. R² {surface.r2:.4f}, adjusted "
                     f"{surface.adj_r2:.4f}, predicted {surface.pred_r2:.4f}, adequate "
                     f"precision {surface.adeq_precision:.2f}, CV {surface.cv_percent:.2f} %.",
                     float_format="{:.6g}")  # fmt: skip
    figure = plot_response_contours(surface, out / "figures" / "contours.png",
                                    hold=optimum["factors"], target=optimum["target"])  # fmt: skip
    report.add_figure(figure, "Predicted bulk density (kg/m³); other factors held at the "
                      "optimum; red: the target level.")  # fmt: skip
    report.add_heading("Optimum and confirmation")
    report.add_paragraph(f"Tie-break rule: {optimum['rule']}. Target met: "
                         f"{optimum['target_met']}.")  # fmt: skip
    rows = [{"quantity": k, "value": v} for k, v in optimum["factors"].items()]
    rows += [{"quantity": f"confirmation {k}", "value": v} for k, v in confirmation.items()]
    report.add_table(pd.DataFrame(rows), "Optimum (actual units) and the confirmation run.",
                     float_format="{:.6g}")  # fmt: skip
    return report.write(out / "report.html")
