"""Switchable options of the contact model (the open points of docs/contact_models.md)."""

from __future__ import annotations

from dataclasses import dataclass

from soilbin.engine.laws.cohesion import COHESION_CODES
from soilbin.errors import InputError

#: LLVM fast-math flags of the contact kernels: reciprocal division and fused multiply-add
#: only (no reassociation), so results stay deterministic and within round-off of IEEE.
FASTMATH = {"arcp", "contract"}


@dataclass(frozen=True)
class ContactOptions:
    """Options of the soil contact model, with documented defaults.

    Parameters
    ----------
    cohesion_version : {"V2", "V1", "V2-half", "V2-elastic"}
        Linear cohesion contact area: V2 (default; EDEM 2017.2+, which the paper's EDEM 2020
        used, and closer to the paper's bed density in our prototype), V1, or the readings of
        :mod:`soilbin.engine.laws.cohesion`.
    normal_dashpot : bool
        Add a viscous normal dashpot (damping ratio = the pair's damping factor) on top of the
        HSCM hysteresis. Default False: the restitution is then exactly e, as HSCM intends; with
        it, an impact set to e = 0.208 rebounds near 0.18 (docs/contact_models.md,
        "Damping factor").
    limits_use_net_force : bool
        Coulomb and rolling limits from the net normal force after cohesion (True) or from the
        repulsive part (False, default).
    rolling_model : {"A", "C"}
        Rolling friction: "C" (default; the elastic–plastic spring of Ai et al. 2011,
        k_r = 2.25 K1 μ_r² R_r², |M| ≤ μ_r R_r F_n, R_r = R*; its torque is contact history)
        or "A" (EDEM's constant directional torque, which the paper used, and under which a
        cohesive lifting-cylinder column stands and the draft climbs without levelling);
        docs/contact_models.md, "Rolling friction" and "Calibration evidence".
    rolling_limiter : bool
        Type A only: never let the rolling torque reverse ω within a step (default True: a
        static rolling resistance, no chatter). False applies EDEM's standard torque −τ ω̂ as
        it is, which chatters around ω = 0 and lets a particle under a smaller torque creep.
    rolling_damping : float
        Type C only: the viscous term's damping ratio η_r (default 0.3, Ai et al. 2011's value;
        C_r = 2 η_r √(I_r k_r), applied while the spring is below its cap). Without it (0) a
        contact's rolling spring rocks undamped and a bed never comes to rest.
    tangential_model : {"linear", "mindlin"}
        Tangential spring stiffness: "linear" (default; stiffness factor × K1) or "mindlin"
        (8 G* √(R* δ) from the shear moduli and Poisson ratios, as Hertz–Mindlin), each with a
        dashpot of damping ratio = the damping factor.

    Examples
    --------
    >>> ContactOptions().cohesion_code
    2
    >>> ContactOptions().history_width
    6
    >>> ContactOptions(rolling_model="A").history_width
    3
    """

    cohesion_version: str = "V2"
    normal_dashpot: bool = False
    limits_use_net_force: bool = False
    rolling_model: str = "C"
    tangential_model: str = "linear"
    rolling_limiter: bool = True
    rolling_damping: float = 0.3

    def __post_init__(self):
        if not self.rolling_damping >= 0.0:
            raise InputError("rolling_damping", self.rolling_damping, "a damping ratio >= 0")
        if self.cohesion_version not in COHESION_CODES:
            raise InputError("cohesion_version", self.cohesion_version,
                             f"one of {sorted(COHESION_CODES)}")  # fmt: skip
        if self.rolling_model not in ("A", "C"):
            raise InputError("rolling_model", self.rolling_model, "'A' or 'C'")
        if self.tangential_model not in ("linear", "mindlin"):
            raise InputError("tangential_model", self.tangential_model, "'linear' or 'mindlin'")

    @property
    def tangential_mindlin(self) -> bool:
        """True for the Mindlin tangential spring."""
        return self.tangential_model == "mindlin"

    @property
    def rolling_spring(self) -> bool:
        """True for the type C rolling spring."""
        return self.rolling_model == "C"

    @property
    def history_width(self) -> int:
        """Spring history per contact: the tangential spring ξ (3), and with type C rolling
        the rolling torque M (3 more)."""
        return 6 if self.rolling_spring else 3

    @property
    def cohesion_code(self) -> int:
        """The cohesion area's code, as the kernels take it (1 for V1, 2 for V2, ...)."""
        return COHESION_CODES[self.cohesion_version]
