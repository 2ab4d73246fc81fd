import numpy as np
import pytest

from soilbin.materials import Interaction, Material, MaterialTable


def two_material_table(
    e=0.5, mu=0.0, mu_r=0.0, k=0.0, e_wall=None, mu_wall=None, mu_r_wall=None, k_wall=0.0,
    damping=0.05, yield_strength=46574.0,
):  # fmt: skip
    soil = Material("soil", 2000.0, 1.0e6, 0.4, yield_strength)
    steel = Material("steel", 7865.0, 7.9e10, 0.3, 3.8e8)
    return MaterialTable(
        [soil, steel],
        {
            ("soil", "soil"): Interaction(e, mu, mu_r, k, damping_factor=damping),
            ("soil", "steel"): Interaction(
                e if e_wall is None else e_wall,
                mu if mu_wall is None else mu_wall,
                mu_r if mu_r_wall is None else mu_r_wall,
                k_wall,
                damping_factor=damping,
            ),
        },
    )


@pytest.fixture
def table_factory():
    return two_material_table


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
