"""Small real run and bed functions for the study infrastructure tests.

They stand in for the DEM bed preparation and subsoiling run: the bed function writes its
parameters into the bed folder and logs each preparation; the run function reads the bed,
writes a file and returns metrics computed from the scenario, so every expected value is known.
"""

import json
from pathlib import Path

from soilbin.errors import InputError

PREPARED_LOG = "prepared.log"
CALLS_LOG = "calls.log"


def study_dir_of(folder: Path) -> Path:
    """The study folder above a ``beds/<partial>`` or ``runs/<partial>`` folder."""
    return folder.parent.parent


def prepare_bed(bed: dict, bed_dir: Path) -> None:
    """Write the bed parameters; fail for a bed whose seed is negative."""
    if bed["seed"] < 0:
        raise ValueError("negative seed cannot pack")
    (bed_dir / "bed_parameters.json").write_text(json.dumps(bed))
    with (study_dir_of(bed_dir) / PREPARED_LOG).open("a") as log:
        log.write(f"{bed['seed']}\n")


def draft_force_of(scenario: dict) -> float:
    """The toy draft force (N): 4000 N/m of depth plus the seed, doubled for the straight shank."""
    factor = 2.0 if scenario["tool"]["kind"] == "conventional" else 1.0
    return factor * 4000.0 * scenario["tool"]["depth"] + scenario["bed"]["seed"]


def run_scenario(scenario: dict, bed_dir: Path, run_dir: Path) -> dict:
    """Check the bed is the run's own, write forces.csv and return metrics; a ``broken``
    tool fails, a ``refused`` one refuses its input."""
    bed = json.loads((bed_dir / "bed_parameters.json").read_text())
    assert bed == scenario["bed"]
    if scenario["tool"]["kind"] == "broken":
        raise RuntimeError("share snapped")
    if scenario["tool"]["kind"] == "refused":
        raise InputError("tool.kind", "refused", "a tool the run knows")
    with (study_dir_of(run_dir) / CALLS_LOG).open("a") as log:
        log.write(f"{scenario['tool']['kind']} {scenario['tool']['depth']}\n")
    draft_force = draft_force_of(scenario)
    (run_dir / "forces.csv").write_text(f"time,draft_force\n0.0,{draft_force}\n")
    return {
        "draft_force": draft_force,
        "furrow": {"width": 2 * scenario["tool"]["depth"]},
        "label": "toy",
    }


def log_lines(study_dir: Path, name: str) -> list[str]:
    """The lines of a log file in the study folder (empty when it does not exist)."""
    path = Path(study_dir) / name
    return path.read_text().splitlines() if path.exists() else []


def run_interrupted(scenario: dict, bed_dir: Path, run_dir: Path) -> dict:
    """Stand for a user pressing Ctrl-C during a run."""
    raise KeyboardInterrupt
