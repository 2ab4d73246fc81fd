"""Which contact-model choices make the paper's lifting-cylinder pile, packing density and
steady draft: one virtual test per (test, variant), two at a time on one core each.

    python benchmarks/calibration_study.py --out ~/soilbin-runs/calibration_study \
        --tests repose packing pass --variants base V2-half net loose ...

Each result is one JSON file in ``OUT/<test>/<variant>.json`` (a second call skips what is
done). Tests: ``repose`` (examples/calibration/repose_paper.toml, 8 mm), ``packing`` (the
packing test at the bin's 8 mm size, 0.2 × 0.2 m, tall fill 0.9 m trimmed to 0.25 m), ``pass``
(the demo's bed and the bioinspired pass, draft per 0.1 m of travel). The table of
benchmarks/CALIBRATION.md is made from these files with ``--table``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Variants: overrides of [soil] (the contact model) and of the test.
VARIANTS = {
    "base": {},
    "V2-half": {"soil": {"cohesion_version": "V2-half"}},
    "V2-elastic": {"soil": {"cohesion_version": "V2-elastic"}},
    "V1": {"soil": {"cohesion_version": "V1"}},
    "mindlin": {"soil": {"tangential_model": "mindlin"}},
    "dashpot": {"soil": {"normal_dashpot": True}},
    "net": {"soil": {"friction_limit": "net"}},
    "rolling-C": {"soil": {"rolling_model": "C"}},
    "loose": {"test": {"fill_mode": "loose"}},
    "loose-net": {"soil": {"friction_limit": "net"}, "test": {"fill_mode": "loose"}},
    "net-C": {"soil": {"friction_limit": "net", "rolling_model": "C"}},
    "net-elastic": {"soil": {"friction_limit": "net", "cohesion_version": "V2-elastic"}},
    "loose-net-C": {
        "soil": {"friction_limit": "net", "rolling_model": "C"},
        "test": {"fill_mode": "loose"},
    },
    "loose-C": {"soil": {"rolling_model": "C"}, "test": {"fill_mode": "loose"}},
    "cohesionless": {"soil": {"cohesion_energy_density": 0.0, "adhesion_energy_density": 0.0}},
    "loose-net-C-rolling-0.15": {
        "soil": {"friction_limit": "net", "rolling_model": "C", "rolling_friction": 0.15},
        "test": {"fill_mode": "loose"},
    },
    "net-half": {"soil": {"friction_limit": "net", "cohesion_version": "V2-half"}},
    "C-half": {"soil": {"rolling_model": "C", "cohesion_version": "V2-half"}},
    "net-C-half": {
        "soil": {"friction_limit": "net", "rolling_model": "C", "cohesion_version": "V2-half"}
    },
    "loose-net-C-half": {
        "soil": {"friction_limit": "net", "rolling_model": "C", "cohesion_version": "V2-half"},
        "test": {"fill_mode": "loose"},
    },
    "deep": {"bed": {"depth": 0.2, "fill_height": 0.72}},
    "long": {"bed": {"length": 1.6}},
    "net-C-deep": {
        "soil": {"friction_limit": "net", "rolling_model": "C"},
        "bed": {"depth": 0.2, "fill_height": 0.72},
    },
    "net-C-long": {"soil": {"friction_limit": "net", "rolling_model": "C"}, "bed": {"length": 1.6}},
    "C-dashpot": {"soil": {"rolling_model": "C", "normal_dashpot": True}},
    "net-C-dashpot": {
        "soil": {"friction_limit": "net", "rolling_model": "C", "normal_dashpot": True}
    },
    "chatter-dashpot": {"soil": {"rolling_limiter": False, "normal_dashpot": True}},
    "net-chatter-dashpot": {
        "soil": {"friction_limit": "net", "rolling_limiter": False, "normal_dashpot": True}
    },
    "loose-C-dashpot": {
        "soil": {"rolling_model": "C", "normal_dashpot": True}, "test": {"fill_mode": "loose"}
    },
    "loose-net-C-dashpot": {
        "soil": {"friction_limit": "net", "rolling_model": "C", "normal_dashpot": True},
        "test": {"fill_mode": "loose"},
    },
    "chatter": {"soil": {"rolling_limiter": False}},
    "loose-chatter": {"soil": {"rolling_limiter": False}, "test": {"fill_mode": "loose"}},
    "net-chatter": {"soil": {"friction_limit": "net", "rolling_limiter": False}},
    "loose-net-chatter": {
        "soil": {"friction_limit": "net", "rolling_limiter": False},
        "test": {"fill_mode": "loose"},
    },
    "cohesionless-chatter": {
        "soil": {"cohesion_energy_density": 0.0, "adhesion_energy_density": 0.0,
                 "rolling_limiter": False},
    },
    "loose-net-half": {
        "soil": {"friction_limit": "net", "cohesion_version": "V2-half"},
        "test": {"fill_mode": "loose"},
    },
    "C-fill-0.2": {"soil": {"rolling_model": "C"}, "test": {"fill_solid_fraction": 0.2}},
    "net-C-fill-0.2": {
        "soil": {"friction_limit": "net", "rolling_model": "C"},
        "test": {"fill_solid_fraction": 0.2},
    },
    "net-C-half-fill-0.2": {
        "soil": {"friction_limit": "net", "rolling_model": "C", "cohesion_version": "V2-half"},
        "test": {"fill_solid_fraction": 0.2},
    },
    "loose-C-half": {
        "soil": {"rolling_model": "C", "cohesion_version": "V2-half"},
        "test": {"fill_mode": "loose"},
    },
}


def _soil(overrides: dict) -> dict:
    return dict(overrides.get("soil", {}))


def run_repose(variant: dict) -> dict:
    from soilbin.experiments.repose import ReposeScenario, parse_model, run_lifting_cylinder

    data = tomllib.loads((ROOT / "examples/calibration/repose_paper.toml").read_text())
    data["soil"].update(_soil(variant))
    data["test"].update(variant.get("test", {}))
    scenario = parse_model(ReposeScenario, data)
    _, result = run_lifting_cylinder(scenario.test, scenario.soil, threads=1, progress=False)
    values, _ = result.metrics()
    values["profile_radius"] = result.pile.profile_radius
    values["profile_height"] = result.pile.profile_height
    return values


def run_packing(variant: dict) -> dict:
    from soilbin.experiments.packing import PackingScenario, run_packing_test
    from soilbin.experiments.repose import parse_model

    data = tomllib.loads((ROOT / "examples/calibration/packing_paper.toml").read_text())
    data["soil"].update(_soil(variant))
    data["test"]["particle_diameter"] = 0.008
    known = PackingScenario.model_fields["test"].annotation.model_fields
    data["test"].update({k: v for k, v in variant.get("test", {}).items() if k in known})
    scenario = parse_model(PackingScenario, data)
    result = run_packing_test(scenario.test, scenario.soil, threads=1, progress=False)
    return result.to_dict()


def run_pass(variant: dict) -> dict:
    import numpy as np

    from soilbin.config import parse_scenario
    from soilbin.experiments.bed import prepare_bed
    from soilbin.experiments.subsoiling import measure_pass, simulate_pass

    data = tomllib.loads((ROOT / "src/soilbin/data/demo.toml").read_text())
    # the paper's protocol (a tall fill, 0.9 m / 0.25 m of the bed's depth) rather than the
    # demo's surcharge, which is calibrated for the current contact model only
    data["bed"].update(protocol="tall-fill", fill_height=0.54)
    data["bed"].update(variant.get("bed", {}))
    data["bed"].setdefault("soil", {}).update(_soil(variant))
    data["run"]["threads"] = 1
    data["run"]["paraview"] = False
    scenario = parse_scenario(data)
    bed = prepare_bed(scenario.bed, threads=1, progress=False)
    record = simulate_pass(scenario, bed, None, progress=False)
    result = measure_pass(scenario, record.before, record.end, record.after, record.peak_speed,
                          record.tool_x, record.force)  # fmt: skip
    travel = record.tool_x - record.tool_x[0]
    bins = {}
    for k in range(int(travel.max() / 0.1) + 1):
        inside = (travel >= 0.1 * k) & (travel < 0.1 * (k + 1))
        if inside.any():
            bins[f"{0.1 * k:.1f}"] = [float(-record.force[inside, 0].mean()),
                                      float(record.contacts[inside].mean())]  # fmt: skip
    metrics = result.metrics()
    metrics.pop("units")
    return {"bed": bed.report, "metrics": metrics, "draft_by_travel": bins,
            "model_range": record.model_range,
            "contacts_end": float(np.mean(record.contacts[-20:]))}  # fmt: skip


RUNNERS = {"repose": run_repose, "packing": run_packing, "pass": run_pass}


def _one(test: str, name: str, out: Path) -> str:
    start = time.perf_counter()
    try:
        result = RUNNERS[test](VARIANTS[name])
        result["wall_time_s"] = time.perf_counter() - start
        result["variant"] = VARIANTS[name]
    except Exception as exc:  # a failed variant is a result too
        result = {"error": f"{type(exc).__name__}: {exc}", "variant": VARIANTS[name]}
    path = out / test / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1, default=float))
    return f"{test}/{name}: {time.perf_counter() - start:.0f} s"


def table(out: Path) -> str:
    """A markdown table of every result found under *out*."""
    lines = []
    for test in ("repose", "packing", "pass"):
        folder = out / test
        if not folder.is_dir():
            continue
        for path in sorted(folder.glob("*.json")):
            r = json.loads(path.read_text())
            if "error" in r:
                lines.append(f"| {test} | {path.stem} | error: {r['error'][:80]} |")
                continue
            if test == "repose":
                cell = (f"pile {1e3 * r['pile_height']:.1f} mm (rim +"
                        f"{1e3 * r['pile_height_above_cap_rim']:.1f}), column "
                        f"{1e3 * r['column_height']:.0f} mm, cone {r['cone_formed']}, "
                        f"R² {r['profile_fit_r2']:.2f}")  # fmt: skip
            elif test == "packing":
                cell = (f"{r['bulk_density']:.0f} kg/m³, φ {r['solid_fraction']:.3f}, "
                        f"Z {r['coordination_number']:.2f}, δ/R {r['mean_overlap_ratio']:.3f}")
            else:
                m = r["metrics"]
                trace = " ".join(f"{v[0]:.0f}" for v in r["draft_by_travel"].values())
                cell = (f"draft {m['draft_force']:.0f} ± {m['draft_force_sd']:.0f} N, trend "
                        f"{m['draft_trend_N_per_m']:.0f} N/m, steady {m['steady_state_found']}"
                        f"; per 0.1 m: {trace}; bed {r['bed']['packing']['bulk_density']:.0f}")
            lines.append(f"| {test} | {path.stem} | {cell} | {r['wall_time_s']:.0f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--tests", nargs="+", default=["repose"], choices=sorted(RUNNERS))
    parser.add_argument("--variants", nargs="+", default=["base"], choices=sorted(VARIANTS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--table", action="store_true", help="print the table of results")
    args = parser.parse_args()
    if args.table:
        print(table(args.out))
        return
    jobs = [(t, v) for t in args.tests for v in args.variants
            if not (args.out / t / f"{v}.json").is_file()]  # fmt: skip
    if not jobs:
        return
    os.environ["NUMBA_NUM_THREADS"] = "1"  # one core per virtual test
    with ProcessPoolExecutor(args.workers) as pool:
        for line in pool.map(_one, *zip(*jobs, strict=True), [args.out] * len(jobs)):
            print(line, flush=True)


if __name__ == "__main__":
    main()
