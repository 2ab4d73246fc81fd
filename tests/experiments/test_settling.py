"""The settling criterion (soilbin.experiments.settling.has_settled) on sampled series."""

from itertools import pairwise

import numpy as np

from soilbin.experiments.settling import has_settled

# the paper-scale bed of the calibrated soil, sampled every 0.05 s (benchmarks/RESULTS.md, "The
# calibrated cohesive soil at paper scale"): contact counts and kinetic energies (J)
PAPER_BED_COUNTS = [0, 46516, 369025, 976206, 1844144, 2977297, 4383182, 5330060, 4806041,
                    4353013, 4691619, 4887803, 4846545, 4830746, 4891964, 4878135, 4856985,
                    4913998, 4874314, 4881944, 4910631, 4874910, 4890989]  # fmt: skip
PAPER_BED_ENERGIES = [0.0, 97.86, 360.45, 700.54, 984.71, 1041.08, 662.14, 32.28, 35.14, 5.50,
                      11.16, 2.87, 1.91, 0.48, 0.29, 0.68, 0.31, 0.09, 0.41, 0.39, 0.09, 0.19,
                      0.35]  # fmt: skip


def rises_test(counts, tolerance=0.002, patience=3):
    """The paper's test alone: every one of the last *patience* rises below *tolerance*."""
    recent = counts[-patience - 1 :]
    return len(counts) > patience and all(
        b - a <= tolerance * max(a, 1) for a, b in pairwise(recent)
    )


def test_a_count_that_rises_ever_more_slowly_settles_exactly_when_the_paper_s_test_says():
    rng = np.random.default_rng(1)
    for _ in range(200):
        rises = np.sort(rng.exponential(rng.uniform(0.001, 0.05), 30))[::-1]
        counts = [int(v) for v in 1e6 * np.cumprod(1.0 + rises)]
        energies = [float(v) for v in 1e3 * np.exp(-np.arange(30) / rng.uniform(1, 10))]
        for k in range(1, 31):
            assert has_settled(counts[:k], energies[:k]) == rises_test(counts[:k])


def test_a_bed_that_breathes_settles_once_it_is_nearly_still_not_while_it_rebounds():
    first = next(
        k for k in range(5, len(PAPER_BED_COUNTS) + 1)
        if has_settled(PAPER_BED_COUNTS[:k], PAPER_BED_ENERGIES[:k])
    )  # fmt: skip
    assert first - 1 == 17  # 0.85 s: seven samples since the energy fell below 1 % of its peak
    assert not any(rises_test(PAPER_BED_COUNTS[:k]) for k in range(5, len(PAPER_BED_COUNTS) + 1))
