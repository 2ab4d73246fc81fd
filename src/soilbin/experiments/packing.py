"""The packing-density test: bulk density of a settled bed in a central control volume.

The container is prepared exactly like the soil bin (:func:`~soilbin.experiments.bed.
prepare_bed` with a :class:`~soilbin.config.BedConfig` of the container's size), so a
calibration made here holds in the bin: protocol ``tall-fill`` by default (fill 0.9 m, settle
until the contact count stops increasing, trim to the depth, relax), ``surcharge`` as the cheap
equivalent. Because HSCM keeps the plastic overlap, the density is set by the overburden the
bed settled under against the yield strength (docs/contact_models.md, "Bed density comes from
the fill protocol"), which does not depend on
the particle size: coarse particles at the same fill height give nearly the same density (16 mm
lands ~5 % above 8 mm, a cohesion-to-weight effect: benchmarks/CALIBRATION.md), which is what
makes small, fast packing tests meaningful for trends and response surfaces.

Walls carry no shear by default (``wall_contact = "frictionless"``): a wall with the soil-tool
friction and adhesion holds part of a tall fill's weight up (Janssen), so a 0.2 m container
packed up to 9 % looser than the paper's 2.0 × 0.8 m bin, whose middle is far from its walls;
without wall shear the container packs as the bin (benchmarks/CALIBRATION.md, section 5).
``wall_contact = "tool"`` keeps the walls' soil-tool contact.

The control volume (:func:`~soilbin.experiments.bed.control_volume`) is the middle half
of the container in x and y and stays three diameters clear of floor and surface. Wall-induced
layering decays within 2–3 diameters, so with a container at least
``soilbin.config.MIN_WIDTH_IN_DIAMETERS`` diameters wide the control volume starts ≥ 3
diameters from every side wall; the bias this leaves is measured by comparing two container
sizes (benchmarks/CALIBRATION.md).

Scenario files are TOML with a ``[soil]`` table (:class:`~soilbin.config.SoilConfig`) and a
``[test]`` table (:class:`~soilbin.config.PackingTestConfig`).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

from soilbin.config import PackingTestConfig, SoilConfig

FRICTIONLESS_WALLS = {
    "tool_static_friction": 0.0,
    "tool_rolling_friction": 0.0,
    "adhesion_energy_density": 0.0,
}
"""The soil-tool contact of a container whose walls carry none of the fill's weight
(``wall_contact = "frictionless"``): the container holds no tool, so only its walls (and a
surcharge plate) use it."""


@dataclass
class PackingResult:
    """Packing measured in the control volume, and how the bed got there.

    Attributes
    ----------
    bulk_density : float
        kg/m³.
    solid_fraction, coordination_number, mean_overlap_ratio : float
        Solid volume fraction, contacts per particle, mean overlap / mean radius.
    control_particles, particles_filled, particles_kept : int
    settled : bool
        Whether the contact-count criterion was met before ``settle_max_time``.
    settle_time, settled_height, wall_time : float
        s, m (bed height before trimming), s.
    protocol : str
    stages : list of dict
        The preparation stages (:class:`~soilbin.experiments.bed.BedReport`).
    """

    bulk_density: float
    solid_fraction: float
    coordination_number: float
    mean_overlap_ratio: float
    control_particles: int
    particles_filled: int
    particles_kept: int
    settled: bool
    settle_time: float
    settled_height: float
    wall_time: float
    protocol: str
    stages: list

    def metrics(self) -> tuple[dict, dict]:
        """Scalar metrics and their units, for ``metrics.json``."""
        names = {
            "bulk_density": "kg/m^3", "solid_fraction": "1", "coordination_number": "1",
            "mean_overlap_ratio": "1", "control_particles": "1", "particles_filled": "1",
            "particles_kept": "1", "settled": "1", "settle_time": "s", "settled_height": "m",
            "wall_time": "s",
        }  # fmt: skip
        return {k: getattr(self, k) for k in names}, names

    def to_dict(self) -> dict:
        """Plain values (for JSON)."""
        return asdict(self)


def run_packing_test(
    test: PackingTestConfig,
    soil: SoilConfig,
    threads: int | None = None,
    progress: bool | None = None,
) -> PackingResult:
    """Prepare the container's bed and measure its packing in the central control volume.

    Parameters
    ----------
    test : PackingTestConfig
    soil : SoilConfig
        Contact parameters (the calibration factors among them).
    threads, progress : int or None, bool or None
        Engine threads and progress display, as for :func:`.virtual_test.run_virtual_test`.

    Returns
    -------
    PackingResult

    Examples
    --------
    >>> test = PackingTestConfig(container_length=0.17, container_width=0.17, depth=0.06,
    ...     particle_diameter=0.014, fill_height=0.16, settle_max_time=0.5, relax_time=0.02)
    >>> result = run_packing_test(test, SoilConfig(), threads=1, progress=False)
    >>> 1000.0 < result.bulk_density < 1800.0
    True
    """
    from soilbin.experiments.bed import prepare_bed

    start = time.perf_counter()
    if test.wall_contact == "frictionless":
        soil = SoilConfig(**{**soil.model_dump(), **FRICTIONLESS_WALLS})
    report = prepare_bed(test.bed_config(), soil, threads=threads, progress=progress).report
    m = report["packing"]
    return PackingResult(
        bulk_density=m["bulk_density"], solid_fraction=m["solid_fraction"],
        coordination_number=m["coordination_number"], mean_overlap_ratio=m["mean_overlap_ratio"],
        control_particles=m["particles"], particles_filled=report["particles_filled"],
        particles_kept=report["particles_kept"], settled=bool(report["settle"]["settled"]),
        settle_time=float(report["settle"]["time_s"]), settled_height=report["settled_height"],
        wall_time=time.perf_counter() - start, protocol=report["protocol"],
        stages=report["stages"],
    )  # fmt: skip
