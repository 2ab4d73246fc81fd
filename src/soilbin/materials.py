"""Materials, their pair interactions, and named presets (the paper's Table 3).

A :class:`MaterialTable` holds the materials of one simulation (soil particles and tool or
container geometry alike) and the interaction of every pair that can touch. It compiles them
into the dense pair tables the engine's kernels read.

Units: density kg/m³, shear modulus and yield strength Pa, cohesion energy density J/m³.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from soilbin.errors import InputError


@dataclass(frozen=True)
class Material:
    """One material.

    Parameters
    ----------
    name : str
        Unique name used in interaction tables.
    density : float
        Solid density, kg/m³ (> 0).
    shear_modulus : float
        Shear modulus G, Pa (> 0); used for the Rayleigh time step.
    poisson_ratio : float
        Poisson ratio ν in [0, 0.5).
    yield_strength : float
        HSCM yield strength Y, Pa (> 0): loading stiffness K1 = 5 R* min(Y_i, Y_j).

    Examples
    --------
    >>> Material("soil", 2000.0, 1e6, 0.4, 46574.0).density
    2000.0
    """

    name: str
    density: float
    shear_modulus: float
    poisson_ratio: float
    yield_strength: float

    def __post_init__(self):
        _positive(f"material[{self.name}].density", self.density)
        _positive(f"material[{self.name}].shear_modulus", self.shear_modulus)
        _positive(f"material[{self.name}].yield_strength", self.yield_strength)
        if not 0.0 <= self.poisson_ratio < 0.5:
            raise InputError(
                f"material[{self.name}].poisson_ratio", self.poisson_ratio, "in [0, 0.5)"
            )


@dataclass(frozen=True)
class Interaction:
    """Contact parameters of one material pair.

    Parameters
    ----------
    restitution : float
        Coefficient of restitution e in (0, 1]; HSCM unloading stiffness K2 = K1 / e².
    static_friction : float
        Coulomb coefficient μ_s ≥ 0.
    rolling_friction : float
        Rolling friction coefficient μ_r ≥ 0 (constant directional torque).
    cohesion_energy_density : float
        Linear cohesion (particle–particle) or adhesion (particle–geometry) energy density
        k, J/m³ ≥ 0; attractive force k · A while in contact.
    stiffness_factor : float
        Tangential stiffness k_t = stiffness_factor · K1 (> 0).
    damping_factor : float
        Damping ratio of the tangential (and optional normal) dashpot, ≥ 0.

    Examples
    --------
    >>> Interaction(0.208, 0.6, 0.29, 11862.0).restitution
    0.208
    """

    restitution: float
    static_friction: float
    rolling_friction: float
    cohesion_energy_density: float = 0.0
    stiffness_factor: float = 0.95
    damping_factor: float = 0.05

    def check(self, pair: str) -> None:
        """Raise :class:`InputError` naming the field if a value is out of range."""
        if not 0.0 < self.restitution <= 1.0:
            raise InputError(f"interaction[{pair}].restitution", self.restitution, "in (0, 1]")
        for name in ("static_friction", "rolling_friction", "cohesion_energy_density"):
            value = getattr(self, name)
            if not value >= 0.0:
                raise InputError(f"interaction[{pair}].{name}", value, ">= 0")
        _positive(f"interaction[{pair}].stiffness_factor", self.stiffness_factor)
        if not self.damping_factor >= 0.0:
            raise InputError(f"interaction[{pair}].damping_factor", self.damping_factor, ">= 0")


@dataclass
class MaterialTable:
    """The materials of a simulation and the interaction of each pair.

    Examples
    --------
    >>> table = paper_loam()
    >>> table.index("soil"), table.index("steel")
    (0, 1)
    >>> round(table.pair_arrays()["k1_per_radius"][0, 0])
    232870
    """

    materials: list[Material] = field(default_factory=list)
    interactions: dict[tuple[str, str], Interaction] = field(default_factory=dict)

    def __post_init__(self):
        names = [m.name for m in self.materials]
        if len(set(names)) != len(names):
            raise InputError("materials", names, "unique names")
        for (a, b), inter in self.interactions.items():
            for name in (a, b):
                if name not in names:
                    raise InputError(
                        "interactions", f"{a}-{b}", f"pairs of known materials {names}"
                    )
            inter.check(f"{a}-{b}")

    def index(self, name: str) -> int:
        """Index of the material called *name*."""
        for i, m in enumerate(self.materials):
            if m.name == name:
                return i
        raise InputError("material", name, f"one of {[m.name for m in self.materials]}")

    def interaction(self, a: str, b: str) -> Interaction:
        """The interaction of materials *a* and *b* (either order)."""
        if (a, b) in self.interactions:
            return self.interactions[(a, b)]
        if (b, a) in self.interactions:
            return self.interactions[(b, a)]
        raise InputError("interactions", f"{a}-{b}", "defined for every pair that can touch")

    def pair_arrays(self) -> dict[str, np.ndarray]:
        """Dense symmetric pair tables for the kernels, shape (M, M).

        Keys: ``k1_per_radius`` (5·min(Y_i, Y_j), so K1 = k1_per_radius · R*, N/m²),
        ``inv_e2`` (1/e²), ``mu_s``, ``mu_r``, ``cohesion`` (J/m³), ``kt_factor``,
        ``damping``, ``g_star`` (the equivalent shear modulus of Hertz–Mindlin,
        1/G* = (2 − ν_i)/G_i + (2 − ν_j)/G_j, Pa), ``defined`` (1 where an interaction exists).
        Undefined pairs are zero.
        """
        m = len(self.materials)
        out = {
            k: np.zeros((m, m))
            for k in (
                "k1_per_radius",
                "inv_e2",
                "mu_s",
                "mu_r",
                "cohesion",
                "kt_factor",
                "damping",
                "g_star",
                "defined",
            )
        }
        for i, mi in enumerate(self.materials):
            for j, mj in enumerate(self.materials):
                try:
                    inter = self.interaction(mi.name, mj.name)
                except InputError:
                    continue
                out["k1_per_radius"][i, j] = 5.0 * min(mi.yield_strength, mj.yield_strength)
                out["inv_e2"][i, j] = 1.0 / inter.restitution**2
                out["mu_s"][i, j] = inter.static_friction
                out["mu_r"][i, j] = inter.rolling_friction
                out["cohesion"][i, j] = inter.cohesion_energy_density
                out["kt_factor"][i, j] = inter.stiffness_factor
                out["damping"][i, j] = inter.damping_factor
                compliance_i = (2.0 - mi.poisson_ratio) / mi.shear_modulus
                compliance_j = (2.0 - mj.poisson_ratio) / mj.shear_modulus
                out["g_star"][i, j] = 1.0 / (compliance_i + compliance_j)
                out["defined"][i, j] = 1.0
        return out


def _positive(name: str, value: float) -> None:
    if not value > 0.0:
        raise InputError(name, value, "> 0")


SOIL = "soil"  #: the name of the soil particles' material in the tables soilbin builds
STEEL = "steel"  #: the name of the tools', walls' and containers' material
#: Tool steel (Table 3): 7 865 kg/m³, shear modulus 79 GPa, Poisson ratio 0.3, yield 380 MPa.
TOOL_STEEL = Material(STEEL, 7865.0, 7.9e10, 0.3, 3.8e8)


def paper_loam(
    yield_strength: float = 46574.0,
    cohesion_energy_density: float = 11862.0,
    restitution: float = 0.208,
    static_friction: float = 0.6,
    rolling_friction: float = 0.29,
) -> MaterialTable:
    """The paper's calibrated loam against steel (Table 3), with overridable soil values.

    Materials ``soil`` (index 0) and ``steel`` (index 1); soil–steel adhesion 11 489 J/m³,
    friction 0.71, rolling friction 0.216, restitution 0.3; damping factor 0.05 and stiffness
    factor 0.95 for both pairs.

    Examples
    --------
    >>> paper_loam().interaction("soil", "steel").static_friction
    0.71
    """
    soil = Material(SOIL, 2000.0, 1.0e6, 0.4, yield_strength)
    return MaterialTable(
        [soil, TOOL_STEEL],
        {
            (SOIL, SOIL): Interaction(
                restitution, static_friction, rolling_friction, cohesion_energy_density
            ),
            (SOIL, STEEL): Interaction(0.3, 0.71, 0.216, 11489.0),
        },
    )
