"""Does far-field freezing change what a pass measures? The demo's bin, several seeds, the
bioinspired pass with freezing on and off on the same bed; the change each metric sees beside
its seed-to-seed scatter.

    python benchmarks/freezing_check.py --out ~/soilbin-runs/freezing_check --seeds 1 2 3
    python benchmarks/freezing_check.py --out ~/soilbin-runs/freezing_check --wake-distance 0.3
    python benchmarks/freezing_check.py --out ~/soilbin-runs/freezing_check --no-refreeze

Each (seed, setting) is one run folder under OUT (a second call reuses finished ones); the table
goes to stdout and OUT/freezing_check.json.
"""

from __future__ import annotations

import argparse
import json
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np

METRICS = ("draft_force", "furrow_cross_section_area", "lateral_soil_throw", "ridge_height",
           "furrow_width", "disturbed_particles", "dislodged_particles",
           "bulk_density_reduction_percent")  # fmt: skip


def main() -> None:
    from soilbin.config import parse_scenario
    from soilbin.experiments.bed import BED_FILE, load_bed, prepare_bed, save_bed
    from soilbin.experiments.subsoiling import run_subsoiling
    from soilbin.io.runfolder import is_complete, read_metrics

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--wake-distance", type=float, default=None,
                        help="m, run.freeze_wake_distance of the frozen runs (default: the "
                        "run's default); its runs go to frozen-<distance>")  # fmt: skip
    parser.add_argument("--no-refreeze", action="store_true",
                        help="frozen runs never freeze soil again once it woke "
                        "(run.freeze_sleep_speed unset): only soil the tool has not yet "
                        "reached stays frozen; its runs go to frozen-ahead")  # fmt: skip
    args = parser.parse_args()
    base = tomllib.loads(resources.files("soilbin").joinpath("data/demo.toml").read_text())
    base["run"]["paraview"] = False
    if args.threads:
        base["run"]["threads"] = args.threads
    results: dict = {}
    for seed in args.seeds:
        data = json.loads(json.dumps(base))
        data["bed"]["seed"] = seed
        folder = args.out / f"seed{seed}"
        folder.mkdir(parents=True, exist_ok=True)
        scenario = parse_scenario(data)
        bed_file = folder / BED_FILE
        if bed_file.is_file():
            bed = load_bed(bed_file)
        else:
            bed = prepare_bed(scenario.bed, threads=scenario.run.threads, work_dir=folder,
                              progress=False)  # fmt: skip
            save_bed(bed_file, bed)
        for freeze in (True, False):
            settings = {"freeze": freeze}
            name = "frozen" if freeze else "unfrozen"
            if freeze and args.wake_distance is not None:
                settings["freeze_wake_distance"] = args.wake_distance
                name = f"frozen-{args.wake_distance:g}"
            if freeze and args.no_refreeze:
                settings["freeze_sleep_speed"] = None
                name = "frozen-ahead" if name == "frozen" else f"{name}-ahead"
            run = scenario.model_copy(update={"run": scenario.run.model_copy(update=settings)})
            if not is_complete(folder / name):
                run_subsoiling(run, bed, folder / name, progress=False)
            values, _ = read_metrics(folder / name)
            record = {k: values[k] for k in METRICS}
            record["layers"] = values["disturbed_fraction_by_layer"]
            record["wall_time_s"] = values["wall_time_s"]
            results.setdefault("frozen" if freeze else "unfrozen", []).append(record)
    rows = []
    columns = {key: (key, lambda r, k=key: r[k]) for key in (*METRICS, "wall_time_s")}
    for layer in range(len(results["frozen"][0]["layers"])):
        label = f"disturbed share, layer {layer + 1}"
        columns[label] = (label, lambda r, i=layer: r["layers"][i])
    for label, get in columns.values():
        on = np.array([get(r) for r in results["frozen"]], float)
        off = np.array([get(r) for r in results["unfrozen"]], float)
        rows.append(
            {
                "metric": label,
                "frozen_mean": on.mean(),
                "unfrozen_mean": off.mean(),
                "mean_change": float(np.mean(on - off)),
                "largest_change": float(np.max(np.abs(on - off))),
                "seed_sd": float(off.std(ddof=1)) if len(off) > 1 else float("nan"),
            }
        )
    suffix = "" if args.wake_distance is None else f"-{args.wake_distance:g}"
    suffix += "-ahead" if args.no_refreeze else ""
    (args.out / f"freezing_check{suffix}.json").write_text(json.dumps(rows, indent=1))
    print("| metric | frozen | unfrozen | mean change | largest change | seed-to-seed SD |")
    print("| --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['metric']} | {r['frozen_mean']:.4g} | {r['unfrozen_mean']:.4g} | "
            f"{r['mean_change']:.3g} | {r['largest_change']:.3g} | {r['seed_sd']:.3g} |"
        )


if __name__ == "__main__":
    main()
