"""Which contact-model choices make the paper's lifting-cylinder pile, packing density and
steady draft: one virtual test per (test, variant), two at a time on one core each.

    python benchmarks/calibration_study.py --out ~/soilbin-runs/calibration_study \
        --tests repose packing pass --variants base V2-half net loose ...

Each result is one JSON file in ``OUT/<test>/<variant>.json`` (a second call skips what is
done). Tests: ``repose`` (examples/calibration/repose_paper.toml, 8 mm), ``packing`` (the
packing test at the bin's 8 mm size, 0.2 × 0.2 m, tall fill 0.9 m trimmed to 0.25 m), ``pass``
(the demo's bed and the bioinspired pass, draft per 0.1 m of travel). The table of
benchmarks/CALIBRATION.md is made from these files with ``--table``. Every variant is relative
to ``STUDY_BASE`` (type A rolling friction, the default when the study was made).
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
        "soil": {"rolling_model": "C", "normal_dashpot": True},
        "test": {"fill_mode": "loose"},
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
        "soil": {
            "cohesion_energy_density": 0.0,
            "adhesion_energy_density": 0.0,
            "rolling_limiter": False,
        },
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
    "loose-net-C-half-dashpot": {
        "soil": {
            "friction_limit": "net",
            "rolling_model": "C",
            "cohesion_version": "V2-half",
            "normal_dashpot": True,
        },
        "test": {"fill_mode": "loose"},
    },
    "net-C-half-dashpot": {
        "soil": {
            "friction_limit": "net",
            "rolling_model": "C",
            "cohesion_version": "V2-half",
            "normal_dashpot": True,
        },
    },
    "C-damped": {"soil": {"rolling_model": "C", "rolling_damping": 0.3}},
    "loose-C-damped": {
        "soil": {"rolling_model": "C", "rolling_damping": 0.3},
        "test": {"fill_mode": "loose"},
    },
    "loose-C-half-damped": {
        "soil": {"rolling_model": "C", "rolling_damping": 0.3, "cohesion_version": "V2-half"},
        "test": {"fill_mode": "loose"},
    },
    "C-damped-deep": {
        "soil": {"rolling_model": "C", "rolling_damping": 0.3},
        "bed": {"depth": 0.2, "fill_height": 0.72},
    },
    "C-damped-wide": {
        "soil": {"rolling_model": "C", "rolling_damping": 0.3},
        "bed": {"width": 0.8},
    },
    "C-damped-long": {
        "soil": {"rolling_model": "C", "rolling_damping": 0.3},
        "bed": {"length": 1.6},
    },
    "C-damped-elastic": {
        "soil": {"rolling_model": "C", "rolling_damping": 0.3, "cohesion_version": "V2-elastic"}
    },
    "loose-C-damped-elastic": {
        "soil": {"rolling_model": "C", "rolling_damping": 0.3, "cohesion_version": "V2-elastic"},
        "test": {"fill_mode": "loose"},
    },
    "C-damped-elastic-dashpot": {
        "soil": {
            "rolling_model": "C",
            "rolling_damping": 0.3,
            "cohesion_version": "V2-elastic",
            "normal_dashpot": True,
        },
    },
    "loose-C-damped-elastic-dashpot": {
        "soil": {
            "rolling_model": "C",
            "rolling_damping": 0.3,
            "cohesion_version": "V2-elastic",
            "normal_dashpot": True,
        },
        "test": {"fill_mode": "loose"},
    },
    **{
        f"loose-C-damped-elastic{extra}-seed{seed}": {
            "soil": {
                "rolling_model": "C",
                "rolling_damping": 0.3,
                "cohesion_version": "V2-elastic",
                "normal_dashpot": extra == "-dashpot",
            },
            "test": {"fill_mode": "loose", "seed": seed},
        }
        for extra in ("", "-dashpot")
        for seed in (2, 3)
    },
    "loose-C-damped-cohesionless": {
        "soil": {
            "rolling_model": "C",
            "rolling_damping": 0.3,
            "cohesion_energy_density": 0.0,
            "adhesion_energy_density": 0.0,
        },
        "test": {"fill_mode": "loose"},
    },
    "loose-C-half": {
        "soil": {"rolling_model": "C", "cohesion_version": "V2-half"},
        "test": {"fill_mode": "loose"},
    },
}


#: The contact model every variant starts from: the study was made when type A, an undamped
#: type C and the trimmed pile fill were the defaults (``base``); the variants name what they
#: change (``C-damped``: today's default contact model).
STUDY_BASE = {"rolling_model": "A", "rolling_damping": 0.0}


def _soil(overrides: dict) -> dict:
    return {**STUDY_BASE, **overrides.get("soil", {})}


def run_repose(variant: dict) -> dict:
    from soilbin.config import ReposeScenario, parse_model
    from soilbin.experiments.repose import run_lifting_cylinder

    data = tomllib.loads((ROOT / "examples/calibration/repose_paper.toml").read_text())
    data["soil"].update(_soil(variant))
    data["test"].update({"fill_mode": "trimmed", **variant.get("test", {})})
    scenario = parse_model(ReposeScenario, data)
    _, result = run_lifting_cylinder(scenario.test, scenario.soil, threads=1, progress=False)
    values, _ = result.metrics()
    values["profile_radius"] = result.pile.profile_radius
    values["profile_height"] = result.pile.profile_height
    return values


def run_packing(variant: dict) -> dict:
    from soilbin.config import PackingScenario, parse_model
    from soilbin.experiments.packing import run_packing_test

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
    """A markdown table, one row per variant, of every result found under *out*."""

    def load(test: str, variant: str) -> dict | None:
        path = out / test / f"{variant}.json"
        return json.loads(path.read_text()) if path.is_file() else None

    def repose(r: dict) -> str:
        standing = r["pile_height"] >= 0.8 * r["column_height"]
        shape = "cone" if r["cone_formed"] else ("column stands" if standing else "dome")
        return f"{1e3 * r['pile_height']:.1f} ({shape}, R² {r['profile_fit_r2']:.2f})"

    def packing(r: dict) -> str:
        return f"{r['bulk_density']:.0f} (Z {r['coordination_number']:.1f})"

    def draft(r: dict) -> str:
        m = r["metrics"]
        trace = " ".join(f"{v[0]:.0f}" for v in r["draft_by_travel"].values())
        return (f"{m['draft_trend_N_per_m']:.0f} N/m; {trace}; "
                f"bed {r['bed']['packing']['bulk_density']:.0f}")  # fmt: skip

    cells = {"repose": repose, "packing": packing, "pass": draft}
    lines = ["| variant | pile (mm, shape) | packing (kg/m³) | draft trend; per 0.1 m (N); "
             "bed (kg/m³) | wall (s) |", "| --- | --- | --- | --- | --- |"]  # fmt: skip
    for variant in VARIANTS:
        row, walls = [], []
        for test, cell in cells.items():
            r = load(test, variant)
            if r is None:
                row.append("")
            elif "error" in r:
                row.append("refused: " + r["error"].split(":")[1].strip()[:40])
            else:
                row.append(cell(r))
                walls.append(f"{r['wall_time_s']:.0f}")
        if any(row):
            lines.append(f"| {variant} | " + " | ".join(row) + f" | {' / '.join(walls)} |")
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
