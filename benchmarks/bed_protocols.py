"""Tall fill against its cheap equivalent, the surcharge: bed density and draft, same tool.

Prepares the demo's bed (examples/demo.toml: 2.4 × 0.4 × 0.15 m, 12 mm particles) twice —
``tall-fill`` (filled 0.54 m, the paper's 0.9 m / 0.25 m ratio, settled, trimmed) and
``surcharge`` (the demo's own protocol: filled 0.42 m, pressed with ``--surcharge-stress``,
default 3 kPa, lifted, trimmed) — then pulls the conventional shank through each (0.12 m,
1.34 m/s, 35°) and prints one JSON object. A protocol's bed or pass already in ``OUT`` (a
``bed.h5``, a finished ``pass/`` folder) is read instead of run again, so the demo's own bed
and conventional pass can stand in for the surcharge side.

    python benchmarks/bed_protocols.py --out runs/bed_protocols [--surcharge-bed demo/bed.h5]
        [--surcharge-stress 3000]
"""

from __future__ import annotations

import argparse
import json
import time
import tomllib
from pathlib import Path

from soilbin.config import parse_scenario
from soilbin.experiments.bed import load_bed, prepare_bed, save_bed
from soilbin.experiments.subsoiling import run_subsoiling
from soilbin.io.runfolder import is_complete, read_metrics


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--surcharge-bed", type=Path, help="reuse the demo's bed.h5")
    parser.add_argument("--surcharge-stress", type=float, default=3000.0, help="Pa")
    args = parser.parse_args()
    base = tomllib.loads((Path(__file__).parents[1] / "examples" / "demo.toml").read_text())
    base["tool"]["kind"] = "conventional"
    result = {}
    for protocol, overrides in (
        ("tall-fill", {"protocol": "tall-fill", "fill_height": 0.54}),
        ("surcharge", {"surcharge_stress": args.surcharge_stress}),
    ):
        data = json.loads(json.dumps(base))
        data["bed"].update(overrides)
        scenario = parse_scenario(data)
        folder = args.out / protocol
        folder.mkdir(parents=True, exist_ok=True)
        bed_file = args.surcharge_bed if protocol == "surcharge" and args.surcharge_bed else None
        bed_file = bed_file or folder / "bed.h5"
        start = time.perf_counter()
        if bed_file.is_file():
            bed = load_bed(bed_file)
        else:
            bed = prepare_bed(scenario.bed, progress=False, work_dir=folder)
            save_bed(bed_file, bed)
        report = bed.report
        if not is_complete(folder / "pass"):
            run_subsoiling(scenario, bed, folder / "pass", progress=False)
        metrics, _ = read_metrics(folder / "pass")
        result[protocol] = {
            "particles_filled": report["particles_filled"],
            "bed_bulk_density": report["packing"]["bulk_density"],
            "solid_fraction": report["packing"]["solid_fraction"],
            "coordination_number": report["packing"]["coordination_number"],
            "analysis_zone_density_before": metrics["bulk_density_before"],
            "draft_force": metrics["draft_force"],
            "draft_force_sd": metrics["draft_force_sd"],
            "wall_time_s": time.perf_counter() - start,
        }
    tall, cheap = result["tall-fill"], result["surcharge"]
    result["surcharge_vs_tall_fill_percent"] = {
        key: 100.0 * (cheap[key] - tall[key]) / tall[key]
        for key in ("bed_bulk_density", "analysis_zone_density_before", "draft_force")
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
